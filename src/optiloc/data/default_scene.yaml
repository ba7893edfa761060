# optiloc's default scene: paper 000's experiment, filmed.
#
# Nine beacons in a 3 x 3 square configuration, 0.5 m apart and 1.25 m above the floor, over a 1 m^3
# working area (the paper gives neither spacing nor height; this is our reading, the one
# `optiloc solve experiment` simulates). A GoPro-like camera lies level on a stand at twelve random
# positions in the working area (the same seed as the simulated experiment), 0.75 s each, then
# slides 1 m along x at 0.5 m/s. Identifier frequencies come from the planner (luma: white LEDs).
name: paper-000
description: >-
  Paper 000's nine beacons over a 1 m^3 working area, a 240 fps 1920x1080 wide-angle camera at twelve
  static positions and on a 1 m slide at 0.5 m/s.
fps: 240
seed: 2017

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

identification:          # codes planned for these beacons (or give each beacon a `code`)
  method: temporal       # temporal (video, global shutter) or stripes (one rolling-shutter photo)
  colours: 1             # 1: luma of white LEDs; 2 or 3: colour channels of RGB LEDs
  window_s: 0.5          # analysis window: 2 Hz bins at 240 fps
  hop_s: 0.25            # one fix every hop
  waveform: sine
  depth: 0.8             # modulation depth: the LED swings between 0.2 and 1.8 times its mean

led:
  flux_e_per_s: 7.0e+6   # electrons per second the camera collects from a beacon 1 m away on both axes
  lambertian_order: 1    # a 60 deg half-power semi-angle
  colour: [1.0, 1.0, 1.0]

camera:                  # what the pipeline assumes; the rendering camera adds `calibration_error`
  model: fisheye         # equidistant wide-angle lens, 640 px per radian
  width_px: 1920
  height_px: 1080
  pixel_pitch_m: 1.55e-6
  camera_matrix: [[640.0, 0.0, 959.5], [0.0, 640.0, 539.5], [0.0, 0.0, 1.0]]
  distortion: [0.0, 0.0, 0.0, 0.0]
  row_rate_hz: 259200    # 1080 rows in 1/240 s (for a rolling shutter)

sensor:
  colour: mono
  exposure_s: 0.0020833  # 1/480 s
  shutter: global
  psf_sigma_px: 1.5      # Gaussian focal spot
  full_well_e: 6000
  read_noise_e: 3.0
  gain_dn_per_e: 0.04    # 6000 e fill the 8-bit range above the black level
  black_level_dn: 16
  bit_depth: 8
  ambient_e_per_s: 5000  # room light on every pixel

calibration_error:       # the rendering camera against the assumed one: none (an ideal camera)
  k_scale: 1.0
  principal_point_offset_px: [0.0, 0.0]

trajectory:              # hold_s: stay; move_s: travel there from the previous pose
  - {position_m: [0.942, 0.535, 0.815], hold_s: 0.75}
  - {position_m: [0.454, 0.044, 0.757], hold_s: 0.75}
  - {position_m: [0.463, 0.328, 0.220], hold_s: 0.75}
  - {position_m: [0.577, 0.680, 0.939], hold_s: 0.75}
  - {position_m: [0.709, 0.934, 0.602], hold_s: 0.75}
  - {position_m: [0.856, 0.466, 0.375], hold_s: 0.75}
  - {position_m: [0.445, 0.797, 0.522], hold_s: 0.75}
  - {position_m: [0.542, 0.550, 0.208], hold_s: 0.75}
  - {position_m: [0.555, 0.803, 0.967], hold_s: 0.75}
  - {position_m: [0.779, 0.051, 0.808], hold_s: 0.75}
  - {position_m: [0.303, 0.571, 0.938], hold_s: 0.75}
  - {position_m: [0.424, 0.625, 0.596], hold_s: 0.75}
  - {position_m: [0.0, 0.5, 0.3], hold_s: 0.5}
  - {position_m: [1.0, 0.5, 0.3], move_s: 2.0}
