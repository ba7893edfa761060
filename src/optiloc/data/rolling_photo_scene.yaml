# A rolling-shutter photo of paper 000's nine beacons (beyond the papers: what smartphone systems do).
#
# A phone-like camera reads its 1080 rows in 1/30 s, so a beacon modulated at f draws stripes across
# its focal spot, one period every 32400 / f rows. Each beacon gets its own frequency (planned from the
# camera: the lowest draws four stripes across a spot, the others one more each); the spots are
# defocused (a 10 px sigma) so that a few stripes fit in each. One photo, tilted and turned, is enough for the
# beacons' ids and the camera's 6-DoF pose: `optiloc render rolling-photo -o photo.png` then
# `optiloc locate-image photo.png --scene rolling-photo`.
name: rolling-photo
description: One rolling-shutter photo of the nine beacons, identified by their stripes.
fps: 30
seed: 7

beacons:
  - {id: B1, x_m: 0.0, y_m: 0.0, z_m: 1.25}
  - {id: B2, x_m: 0.5, y_m: 0.0, z_m: 1.25}
  - {id: B3, x_m: 1.0, y_m: 0.0, z_m: 1.25}
  - {id: B4, x_m: 0.0, y_m: 0.5, z_m: 1.25}
  - {id: B5, x_m: 0.5, y_m: 0.5, z_m: 1.25}
  - {id: B6, x_m: 1.0, y_m: 0.5, z_m: 1.25}
  - {id: B7, x_m: 0.0, y_m: 1.0, z_m: 1.25}
  - {id: B8, x_m: 0.5, y_m: 1.0, z_m: 1.25}
  - {id: B9, x_m: 1.0, y_m: 1.0, z_m: 1.25}

identification:
  method: stripes        # one frequency per beacon, read from the stripes of one photo
  min_stripes: 4
  waveform: sine
  depth: 0.8

led:
  flux_e_per_s: 3.0e+10  # short exposures need bright LEDs
  lambertian_order: 1
  colour: [1.0, 1.0, 1.0]

camera:
  model: opencv          # a phone's main camera: pinhole, 1000 px focal length (88 x 57 deg)
  width_px: 1920
  height_px: 1080
  pixel_pitch_m: 1.0e-6
  camera_matrix: [[1000.0, 0.0, 959.5], [0.0, 1000.0, 539.5], [0.0, 0.0, 1.0]]
  distortion: [0.0, 0.0, 0.0, 0.0, 0.0]
  row_rate_hz: 32400     # 1080 rows in 1/30 s
  readout: rows

sensor:
  colour: mono
  exposure_s: 5.0e-5     # 1/20000 s: short against a stripe period
  shutter: rolling
  psf_sigma_px: 10.0     # defocused
  full_well_e: 6000
  read_noise_e: 3.0
  gain_dn_per_e: 0.04
  black_level_dn: 16
  bit_depth: 8
  ambient_e_per_s: 100000

trajectory:
  - {position_m: [0.45, 0.55, 0.15], rotation_deg: [4.0, -3.0, 25.0], hold_s: 0.0333333}
