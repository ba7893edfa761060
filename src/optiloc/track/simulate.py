"""A scene's bearings at every frame, as a camera that tracks and names its spots would measure them.

This is the test bench of the tracking filter without video: the scene's trajectory at each frame time,
every beacon the scene's camera sees (in its field of view and on the sensor), each exact body-frame
direction turned by isotropic Gaussian noise (:func:`optiloc.simulate.perturb_directions`).
"""

from __future__ import annotations

import numpy as np

from optiloc.bearings import Bearings
from optiloc.scene import Poses, Scene
from optiloc.simulate import body_directions, perturb_directions

__all__ = ["frame_bearings"]


def frame_bearings(
    scene: Scene, sigma_rad: float, seed: int = 0, frames: int | None = None
) -> tuple[Poses, list[Bearings]]:
    """The true poses at the scene's first ``frames`` frames (all by default) and each frame's bearings
    (ids in the map's order) with angular noise ``sigma_rad`` [rad]."""
    count = scene.frame_count if frames is None else min(frames, scene.frame_count)
    poses = scene.trajectory.poses(np.arange(count) / scene.fps)
    ids = np.array(scene.beacons.ids)
    directions = body_directions(poses.positions_m, scene.beacons.positions, poses.rotations)
    projection = scene.camera.project(directions)
    seen = projection.in_fov & projection.in_image
    rng = np.random.default_rng([seed, 11])
    bearings = []
    for k in range(count):
        noisy = perturb_directions(directions[k, seen[k]], sigma_rad, rng)
        bearings.append(Bearings(ids[seen[k]].tolist(), noisy, sigma_rad, float(poses.times_s[k])))
    return poses, bearings
