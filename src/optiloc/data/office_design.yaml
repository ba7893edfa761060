# optiloc design office: a 20 x 10 m open office under a 3 m ceiling; AOA to 1 cm at 95 % of the floor
name: office
room:
  polygon_m: [[0, 0], [20, 0], [20, 10], [0, 10]]
  ceiling_m: 3.0
receiver:
  height_m: [0.8, 1.2]
  max_tilt_deg: 0
  fov_deg: 120
  sigma_deg: 1.0
requirement:
  sigma_p_m: 0.01
  coverage: 0.95
  method: aoa
identification:
  fps: 240
  colours: 3
