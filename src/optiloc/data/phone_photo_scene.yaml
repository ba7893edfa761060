# A phone photo of five ceiling LEDs (beyond the papers: what a real phone records, to test the front end
# on it without the phone).
#
# A 12 MP phone camera (4000 x 3000, 70 deg across) held 1 m above the floor and tilted 15 deg, reads
# its rows at 47.5 kHz (a photo's readout: 63 ms for the frame). Five round LEDs 12 cm across, 2.4-2.6 m
# up, are switched on and off (PWM, 50 % duty) at 2000-4000 Hz, 500 Hz apart: each is a blob 150-250 px
# across with its bright stripes clipped, crossed by 7-14 dark stripes. The photo is a JPEG (quality 90,
# chroma 4:2:0) with the lens's vignetting; a window shines on the left wall, and the window's glass shows
# a mirror image of the nearest LED (its frequency, at a third of its light, where no beacon is). A
# floor's reflection is the same kind of light, but a camera looking up cannot see the floor.
# `optiloc render phone-photo -o photo.jpg` then `optiloc locate-image photo.jpg --scene phone-photo`.
name: phone-photo
description: A 12 MP phone JPEG of five PWM ceiling LEDs, a window and a reflection, identified by stripes.
fps: 10
seed: 11

beacons:
  - {id: L1, x_m: 0.0, y_m: 0.0, z_m: 2.45, code: {luma: [2000]}}
  - {id: L2, x_m: 1.0, y_m: 0.0, z_m: 2.55, code: {luma: [2500]}}
  - {id: L3, x_m: 0.5, y_m: 0.5, z_m: 2.60, code: {luma: [3000]}}
  - {id: L4, x_m: 0.0, y_m: 1.0, z_m: 2.40, code: {luma: [3500]}}
  - {id: L5, x_m: 1.0, y_m: 1.0, z_m: 2.50, code: {luma: [4000]}}

identification:
  method: stripes        # one frequency per beacon, read from the stripes of one photo
  waveform: square       # PWM: on, then off
  duty_cycle: 0.5
  depth: 1.0             # fully off between pulses
  frequency_error_fraction: 0.01  # each driver's clock 1 % off at most

led:
  flux_e_per_s: 3.0e+13  # bright enough to clip the bright stripes
  lambertian_order: 1
  colour: [1.0, 1.0, 1.0]
  diameter_m: 0.12

camera:
  model: opencv          # a phone's main camera: 4000 x 3000, 2900 px focal length (69 x 55 deg)
  width_px: 4000
  height_px: 3000
  camera_matrix: [[2900.0, 0.0, 1999.5], [0.0, 2900.0, 1499.5], [0.0, 0.0, 1.0]]
  distortion: [0.02, -0.01, 0.0, 0.0, 0.0]
  row_rate_hz: 47500     # 3000 rows in 63 ms
  readout: rows

sensor:
  colour: rgb
  exposure_s: 5.0e-5     # 1/20000 s: short against a stripe period (250-500 us)
  shutter: rolling
  psf_sigma_px: 1.5
  full_well_e: 6000
  read_noise_e: 3.0
  gain_dn_per_e: 0.04
  black_level_dn: 16
  bit_depth: 8
  ambient_e_per_s: 1.5e+7  # a lit room: the background about 45 of 255
  vignetting: [-0.35, 0.0, 0.0]
  jpeg_quality: 90

calibration_error:
  row_rate_scale: 1.0

distractors:
  - {name: window, centre_m: [-0.3, 0.8, 2.0], size_m: [0.6, 0.5], normal: [1.0, 0.0, 0.0], along: [0.0, 1.0, 0.0],
     radiance_e_per_s: 3.0e+8}

reflections:
  - {beacon: L1, plane_point_m: [-0.3, 0.0, 0.0], plane_normal: [1.0, 0.0, 0.0], reflectance: 0.3}

trajectory:
  - {position_m: [0.6, 0.6, 1.0], rotation_deg: [2.0, -15.0, 5.0], hold_s: 0.1}
