# optiloc's imperfect-camera scene: the default scene (paper 000's experiment), filmed by a camera
# whose real focal length is 1.5 % longer and whose principal point is (7, -5) px off from what the
# pipeline assumes. That costs about 0.94 deg RMS of bearing error over the field of view, close to
# the 1 deg angular error behind the paper's 1.4 cm (AOA) and 3.9 cm (ADOA). Locate it with
# `--sigma-deg 1` so the solvers weigh the bearings by the error they really have.
extends: default
name: paper-000-imperfect
description: >-
  The default scene filmed by a camera whose calibration is off (k 1.5 % long, principal point
  7 px right and 5 px up): about 0.94 deg RMS bearing error, the paper's 1 deg.
calibration_error:
  k_scale: 1.015
  principal_point_offset_px: [7.0, -5.0]
