# A walk (issue 11: moving receivers): a handheld camera carried 30 s at 1-1.5 m/s through a 14 x 6 m
# room under a 5 x 3 grid of beacons 2.8 m up, turning its yaw freely and tilting up to 20 deg, with a
# 200 Hz consumer-grade IMU. Twice the walk leaves the grid (past its east end, then its west end): for
# a few seconds fewer than two beacons are in view. The motion is a spline through the waypoints (at
# rest at the start and at the end), so the IMU samples are exactly those of the camera's motion:
# `optiloc render walk -o walk.mp4 --codec h264 --truth truth.csv --imu imu.csv`.
extends: default
name: walk
description: A handheld camera walked 30 s under a 5 x 3 grid of beacons, with a 200 Hz IMU and two outages.
seed: 2026

beacons:
  - {id: W01, x_m: 1.0, y_m: 1.0, z_m: 2.8}
  - {id: W02, x_m: 2.5, y_m: 1.0, z_m: 2.8}
  - {id: W03, x_m: 4.0, y_m: 1.0, z_m: 2.8}
  - {id: W04, x_m: 5.5, y_m: 1.0, z_m: 2.8}
  - {id: W05, x_m: 7.0, y_m: 1.0, z_m: 2.8}
  - {id: W06, x_m: 1.0, y_m: 2.5, z_m: 2.8}
  - {id: W07, x_m: 2.5, y_m: 2.5, z_m: 2.8}
  - {id: W08, x_m: 4.0, y_m: 2.5, z_m: 2.8}
  - {id: W09, x_m: 5.5, y_m: 2.5, z_m: 2.8}
  - {id: W10, x_m: 7.0, y_m: 2.5, z_m: 2.8}
  - {id: W11, x_m: 1.0, y_m: 4.0, z_m: 2.8}
  - {id: W12, x_m: 2.5, y_m: 4.0, z_m: 2.8}
  - {id: W13, x_m: 4.0, y_m: 4.0, z_m: 2.8}
  - {id: W14, x_m: 5.5, y_m: 4.0, z_m: 2.8}
  - {id: W15, x_m: 7.0, y_m: 4.0, z_m: 2.8}

led:
  flux_e_per_s: 3.0e+7   # brighter than paper 000's: the beacons are 1.5-3 m away

motion:
  interpolation: spline  # smooth: a hand's motion, with exact accelerations for the IMU

imu:                     # a consumer-grade MEMS IMU (Kalibr-style continuous-time densities)
  rate_hz: 200
  gyro_noise_density: 1.7e-4      # rad/s/sqrt(Hz)
  accel_noise_density: 2.0e-3     # m/s^2/sqrt(Hz)
  gyro_bias_walk: 2.0e-5          # rad/s^2/sqrt(Hz)
  accel_bias_walk: 3.0e-3         # m/s^3/sqrt(Hz)
  gyro_bias: [0.002, -0.003, 0.001]
  accel_bias: [0.05, -0.03, 0.08]
  misalignment_deg: [0.5, -0.3, 1.0]

trajectory:
  - {position_m: [1.00, 1.00, 1.12], rotation_deg: [0.3, 13.3, 64.9], hold_s: 1.0}
  - {position_m: [3.00, 1.75, 1.13], rotation_deg: [-3.5, 8.5, 31.3], move_s: 1.71}
  - {position_m: [5.50, 1.75, 1.20], rotation_deg: [1.2, 11.3, 37.2], move_s: 1.79}
  - {position_m: [7.50, 1.75, 1.17], rotation_deg: [8.1, 13.6, -7.0], move_s: 1.54}
  - {position_m: [9.60, 2.00, 1.22], rotation_deg: [12.0, -9.0, 53.7], move_s: 1.92}
  - {position_m: [9.60, 3.40, 1.13], rotation_deg: [12.4, 4.6, 110.5], move_s: 1.4}
  - {position_m: [7.50, 4.00, 1.29], rotation_deg: [-0.2, 0.0, 163.8], move_s: 1.82}
  - {position_m: [5.50, 4.00, 1.23], rotation_deg: [-7.7, 0.6, 165.0], move_s: 1.43}
  - {position_m: [3.00, 3.60, 1.29], rotation_deg: [2.3, -6.5, 233.0], move_s: 1.95}
  - {position_m: [1.00, 4.00, 1.14], rotation_deg: [4.9, -0.7, 167.9], move_s: 1.7}
  - {position_m: [-3.20, 3.00, 1.19], rotation_deg: [7.6, -8.7, 220.3], move_s: 3.9}
  - {position_m: [-3.20, 1.60, 1.29], rotation_deg: [-9.2, -7.8, 256.2], move_s: 1.2}
  - {position_m: [0.50, 0.60, 1.11], rotation_deg: [-3.3, 6.7, 13.0], move_s: 2.95}
  - {position_m: [2.50, 2.60, 1.16], rotation_deg: [1.0, 9.0, 86.5], move_s: 2.1}
  - {position_m: [4.50, 2.40, 1.19], rotation_deg: [-4.3, 13.2, -18.1], move_s: 1.55}
  - {position_m: [6.00, 3.00, 1.18], rotation_deg: [12.8, 11.3, 21.8], move_s: 1.29, hold_s: 0.75}
