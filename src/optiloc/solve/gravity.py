"""The pose from bearings and the direction of gravity: an accelerometer (or a level) fixes the tilt.

Three bearings leave an orientation-free pose up to four-fold ambiguous (:func:`optiloc.solve.pose` says
``ambiguous``, and its first choice is often the wrong one). The direction "up" in the body frame
(what an accelerometer at rest reads: the specific force ``R^T (0, 0, g)``) fixes roll and pitch; what is
left is the position and the yaw. :func:`pose_with_gravity` levels the bearings by that tilt, searches
the yaw on a grid, each yaw's position by the known-orientation solver (:func:`optiloc.solve.aoa`,
paper 000's AOA), refines the best yaws by Brent's method on the weighted squared residuals, and keeps
the best; another yaw that fits as well (its residuals within the chi-square test's margin) makes the
fix ``ambiguous`` with that position among ``alternatives``.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize_scalar
from scipy.spatial.transform import Rotation
from scipy.stats import chi2

from optiloc.beacons import BeaconMap
from optiloc.bearings import Bearings
from optiloc.errors import InputError
from optiloc.solve.aoa import aoa
from optiloc.solve.fix import Fix, FixStatus

__all__ = ["YAW_STEPS", "pose_with_gravity"]

FloatArray = NDArray[np.float64]
YAW_STEPS = 24
"""Yaws tried before refining [per turn]: 15 deg apart."""
_NO_FIT = 1e300
"""The cost of a yaw at which no position fits (finite: the line search compares costs)."""


def _tilt(up_body: FloatArray) -> Rotation:
    """The smallest rotation that turns the body's measured up direction onto the global +z."""
    up = up_body / np.linalg.norm(up_body)
    axis = np.cross(up, [0.0, 0.0, 1.0])
    sine, cosine = float(np.linalg.norm(axis)), float(up[2])
    if sine < 1e-12:
        return Rotation.identity() if cosine > 0 else Rotation.from_rotvec([math.pi, 0.0, 0.0])
    return Rotation.from_rotvec(axis / sine * math.atan2(sine, cosine))


def pose_with_gravity(bearings: Bearings, beacons: BeaconMap, up_body: ArrayLike) -> Fix:
    """Position and orientation from bearings and the body's up direction (module notes).

    Parameters
    ----------
    bearings : Bearings
        At least two bearings to known beacons.
    beacons : BeaconMap
    up_body : array_like, shape (3,)
        The up direction in the body frame, any length (an accelerometer's reading at rest).

    Returns
    -------
    Fix
        The best yaw's AOA fix (its verdict, covariance given the orientation) with ``method``
        ``pose-gravity`` and the orientation found; ``ambiguous`` when another yaw fits as well.

    Raises
    ------
    InputError
        A zero or non-finite up direction.
    """
    up = np.asarray(up_body, dtype=np.float64).reshape(-1)
    if up.shape != (3,) or not np.all(np.isfinite(up)) or not np.linalg.norm(up) > 0:
        raise InputError(f"up_body: expected a non-zero direction (x, y, z), got {up_body!r}")
    level = _tilt(up)

    def fix_at(yaw: float) -> Fix:
        return aoa(bearings, beacons, orientation=Rotation.from_euler("z", yaw) * level)

    variance = float(np.mean(bearings.sigma_rad**2))

    def cost(yaw: float) -> float:
        """The residuals' chi-square at this yaw (two components per bearing used)."""
        fix = fix_at(yaw)
        if not fix.status.has_position or not math.isfinite(fix.residual_rms_rad):
            return _NO_FIT
        return float(fix.residual_rms_rad**2 * 2 * len(fix.used_ids) / variance)

    grid = np.arange(YAW_STEPS) * (2 * math.pi / YAW_STEPS)
    costs = np.array([cost(float(yaw)) for yaw in grid])
    if not (costs < _NO_FIT).any():
        return replace(fix_at(0.0), method="pose-gravity")
    step = 2 * math.pi / YAW_STEPS
    minima = [k for k in range(YAW_STEPS) if costs[k] <= costs[k - 1] and costs[k] <= costs[(k + 1) % YAW_STEPS]]
    refined = []
    for k in sorted(minima, key=lambda k: costs[k])[:4]:
        found = minimize_scalar(cost, bounds=(grid[k] - step, grid[k] + step), method="bounded",
                                options={"xatol": 1e-6})  # fmt: skip
        refined.append((float(found.fun), float(found.x)))
    refined.sort()
    best_cost, best_yaw = refined[0]
    fix = fix_at(best_yaw)
    # another yaw fits as well when its cost is within the chi-square test's margin of the best one's
    margin = float(chi2.ppf(0.999, 1))
    others = [yaw for value, yaw in refined[1:] if value - best_cost < margin
              and abs(math.remainder(yaw - best_yaw, 2 * math.pi)) > step / 2]  # fmt: skip
    alternatives = tuple(fix_at(yaw).position_m for yaw in others)
    status = FixStatus.AMBIGUOUS if alternatives and fix.status.consistent else fix.status
    orientation = Rotation.from_euler("z", best_yaw) * level
    return replace(fix, status=status, method="pose-gravity", orientation=orientation, alternatives=alternatives)
