"""A scene's bearings at every frame, as a camera that tracks and names its spots would measure them.

This is the test bench of the tracking filter without video: the scene's trajectory at each frame time,
every beacon the scene's camera sees (in its field of view and on the sensor), each exact body-frame
direction turned by isotropic Gaussian noise (:func:`optiloc.simulate.perturb_directions`). With a
rolling-shutter sensor each beacon is seen from the pose at its own row's time
(:meth:`optiloc.scene.Trajectory.row_timed_poses`), as the renderer draws it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from optiloc.bearings import Bearings
from optiloc.geometry import global_to_body, unit_vectors
from optiloc.scene import Poses, Scene
from optiloc.simulate import body_directions, perturb_directions

__all__ = ["frame_bearings"]

FloatArray = NDArray[np.float64]


def frame_bearings(
    scene: Scene, sigma_rad: float, seed: int = 0, frames: int | None = None
) -> tuple[Poses, list[Bearings], list[FloatArray]]:
    """The true poses at the scene's first ``frames`` frames (all by default), each frame's bearings
    (ids in the map's order) with angular noise ``sigma_rad`` [rad], and each bearing's time after its
    frame's [s] (zero for a global shutter)."""
    count = scene.frame_count if frames is None else min(frames, scene.frame_count)
    times = np.arange(count) / scene.fps
    poses = scene.trajectory.poses(times)
    ids = np.array(scene.beacons.ids)
    beacons, camera = scene.beacons.positions, scene.camera
    if scene.sensor.shutter == "rolling" and camera.row_rate_hz is not None:
        offsets, seen_from = scene.trajectory.row_timed_poses(camera, times, beacons)
        offsets_from = np.tile(beacons, (count, 1)) - seen_from.positions_m
        directions = unit_vectors(global_to_body(seen_from.rotations, offsets_from)).reshape(count, len(beacons), 3)
    else:
        offsets = np.zeros((count, len(beacons)))
        directions = body_directions(poses.positions_m, beacons, poses.rotations)
    projection = camera.project(directions)
    seen = projection.in_fov & projection.in_image
    rng = np.random.default_rng([seed, 11])
    bearings = []
    for k in range(count):
        noisy = perturb_directions(directions[k, seen[k]], sigma_rad, rng)
        bearings.append(Bearings(ids[seen[k]].tolist(), noisy, sigma_rad, float(poses.times_s[k])))
    return poses, bearings, [offsets[k, seen[k]] for k in range(count)]
