"""Simulated bearings: what an ideal receiver with isotropic angular noise would measure.

The noise model is the one the isotropic DOP and the solvers' covariances assume: each bearing is
turned by a random tangent-plane vector with independent Gaussian components of standard deviation
``sigma`` [rad], so ``sigma^2 (H^T H)^-1`` is the Cramer-Rao bound of any unbiased estimator.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from optiloc._validate import float_array
from optiloc.beacons import BeaconMap
from optiloc.bearings import DEFAULT_SIGMA_RAD, Bearings
from optiloc.errors import InputError
from optiloc.geometry import HEMISPHERE, FieldOfView, as_points, as_vectors, global_to_body, tangent_basis, unit_vectors

__all__ = ["body_directions", "perturb_directions", "reflection_points", "simulate_bearings", "tilted_orientations"]

FloatArray = NDArray[np.float64]


def body_directions(position: ArrayLike, beacons: ArrayLike, orientation: Rotation | None = None) -> FloatArray:
    """Exact unit bearings ``(..., n, 3)`` in the body frame from positions ``(..., 3)`` [m].

    ``orientation`` is one body-to-global rotation, or a batch matching the leading axis; level if
    omitted.
    """
    p = as_vectors(position, "receiver positions")
    b = as_vectors(beacons, "beacon positions")
    offsets = b - p[..., None, :]
    if np.any(np.linalg.norm(offsets, axis=-1) == 0.0):
        raise InputError("a receiver position coincides with a beacon")
    directions = unit_vectors(offsets)
    return directions if orientation is None else global_to_body(orientation, directions)


def perturb_directions(
    directions: ArrayLike, sigma_rad: ArrayLike, rng: np.random.Generator | int | None = None
) -> FloatArray:
    """Unit directions ``(..., 3)`` turned by isotropic Gaussian angular noise of ``sigma_rad`` [rad]
    per tangent component (broadcast against ``directions[..., 0]``)."""
    generator = np.random.default_rng(rng)
    u = unit_vectors(directions)
    sigma = float_array(sigma_rad, "angular noise sigma")
    try:
        sigma = np.broadcast_to(sigma, u.shape[:-1])
    except ValueError:
        raise InputError(f"angular noise sigma: shape {sigma.shape} does not fit {u.shape[:-1]}") from None
    if not np.all((sigma >= 0.0) & (sigma <= math.pi)):  # written so that NaN fails too
        raise InputError("angular noise sigma must be in [0, pi] [rad]")
    e1, e2 = tangent_basis(u)
    noise = generator.standard_normal((*u.shape[:-1], 2)) * sigma[..., None]
    # a step in the tangent plane, renormalised: a turn by atan(|noise|), |noise| to first order
    turned = u + noise[..., 0:1] * e1 + noise[..., 1:2] * e2
    return np.asarray(turned / np.linalg.norm(turned, axis=-1, keepdims=True))


def simulate_bearings(
    position: ArrayLike,
    beacons: BeaconMap,
    *,
    orientation: Rotation | None = None,
    sigma_rad: float = DEFAULT_SIGMA_RAD,
    fov: FieldOfView | None = HEMISPHERE,
    rng: np.random.Generator | int | None = None,
    time_s: float = 0.0,
) -> Bearings:
    """One epoch of noisy bearings to the beacons inside the receiver's field of view.

    Parameters
    ----------
    position : array_like, shape (3,)
        Receiver position [m].
    beacons : BeaconMap
    orientation : Rotation, optional
        Body-to-global rotation; level if omitted.
    sigma_rad : float
        Angular noise per tangent component [rad]; 0 for exact bearings (their stated sigma is then
        1 urad, so that fixes still have a finite covariance).
    fov : FieldOfView or None
        Beacons outside it are not seen; ``None`` sees all.
    rng : numpy Generator or seed, optional
    """
    point = as_points(position, "receiver position")
    if point.shape != (3,):
        raise InputError(f"one position of shape (3,) expected, got {point.shape}")
    sigma = float_array(sigma_rad, "sigma")
    if sigma.shape != () or not 0.0 <= float(sigma) <= math.pi:
        raise InputError(f"sigma must be one number in [0, pi] [rad], got {sigma_rad!r:.60}")
    exact = body_directions(point, beacons.positions, orientation)
    # the field of view is judged on the exact bearings: noise does not move a beacon in or out of view
    seen = np.ones(len(beacons), dtype=bool) if fov is None else fov.contains(exact)
    noisy = perturb_directions(exact[seen], float(sigma), rng)
    stated = float(sigma) if sigma > 0.0 else 1e-6  # noise-free bearings still state a sigma
    return Bearings([beacons.ids[k] for k in np.flatnonzero(seen)], noisy, stated, time_s)


def tilted_orientations(count: int, max_tilt_rad: float, rng: np.random.Generator) -> Rotation:
    """``count`` random body-to-global rotations of an upward-looking receiver: yaw uniform, the
    optical axis uniform over the spherical cap within ``max_tilt_rad`` of the zenith."""
    yaw = rng.uniform(0.0, 2.0 * math.pi, count)
    cosine = rng.uniform(math.cos(max_tilt_rad), 1.0, count)  # uniform in cos: uniform over the cap
    tilt = np.arccos(cosine)
    heading = rng.uniform(0.0, 2.0 * math.pi, count)
    axis = np.column_stack([np.cos(heading), np.sin(heading), np.zeros(count)])
    return Rotation.from_rotvec(axis * tilt[:, None]) * Rotation.from_euler("z", yaw[:, None])


def reflection_points(beacons: FloatArray, rng: np.random.Generator) -> FloatArray:
    """Where reflection ghosts of beacons ``(k, 3)`` appear [m]: 0.5-1 m from each, in a random
    horizontal direction (a glossy ceiling, a fitting's housing)."""
    heading = rng.uniform(0.0, 2.0 * math.pi, len(beacons))
    distance = rng.uniform(0.5, 1.0, len(beacons))
    offsets = np.column_stack([np.cos(heading), np.sin(heading), np.zeros(len(beacons))])
    return np.asarray(beacons + distance[:, None] * offsets)
