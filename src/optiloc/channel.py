"""The optical channel: how much of a beacon's light reaches a receiver.

The line-of-sight gain of paper 002 eq. (2), for Lambertian LEDs: a beacon radiates
``(m + 1) / (2 pi) cos^m(psi)`` per steradian, ``psi`` the angle from its normal; a receiver of area
``A`` at distance ``d`` whose normal makes the angle ``phi`` with the incoming light collects
``A cos(phi) / d^2`` of it, if ``phi`` is inside its field of view. The camera renderer uses it for
spot brightness, the photodiode receivers for their photocurrents.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optiloc.errors import InputError
from optiloc.geometry import as_vectors, unit_vectors

__all__ = ["DOWN", "UP", "lambertian_gain", "lambertian_order"]

FloatArray = NDArray[np.float64]
DOWN = (0.0, 0.0, -1.0)
"""A ceiling beacon's normal."""
UP = (0.0, 0.0, 1.0)
"""A level receiver's normal."""


def lambertian_order(semi_angle_rad: float) -> float:
    """Lambertian order ``m = -ln 2 / ln(cos psi_1/2)`` of an LED whose intensity halves at
    ``semi_angle_rad`` from its axis (paper 002 after eq. (2); 60 deg gives 1)."""
    angle = float(semi_angle_rad)
    if not (math.isfinite(angle) and 0.0 < angle < math.pi / 2):
        raise InputError(f"semi-angle at half power must be in (0, 90) deg, got {math.degrees(angle):g} deg")
    return -math.log(2.0) / math.log(math.cos(angle))


def lambertian_gain(
    transmitters_m: ArrayLike,
    receivers_m: ArrayLike,
    *,
    order: float = 1.0,
    transmitter_normals: ArrayLike = DOWN,
    receiver_normals: ArrayLike = UP,
    area_m2: float = 1.0,
    half_fov_rad: float = math.pi / 2,
) -> FloatArray:
    """Line-of-sight DC gain ``h`` (broadcast over the leading axes) of paper 002 eq. (2).

    Parameters
    ----------
    transmitters_m, receivers_m : array_like, shape (..., 3)
        Beacon and receiver positions [m].
    order : float
        Lambertian order ``m`` of the beacons (:func:`lambertian_order`).
    transmitter_normals, receiver_normals : array_like, shape (..., 3)
        Where the beacons and the receivers face (any length).
    area_m2 : float
        Receiver collecting area ``A_R`` [m^2] (times a responsivity ``R_p`` for a photocurrent).
    half_fov_rad : float
        Largest angle of incidence received [rad] (the ``rect`` of eq. (2)).

    Returns
    -------
    ndarray
        ``(m + 1) / (2 pi d^2) cos^m(psi) cos(phi) A`` [1/sr * m^2 / m^2 = fraction of the beacon's
        power], 0 where the light comes from behind either side or outside the field of view.

    Notes
    -----
    Paper 002 eq. (2): ``h = (m + 1) / (2 pi d^2) cos^m(psi) cos(phi) rect(phi / FOV) A_R R_p``.
    """
    tx = as_vectors(transmitters_m, "transmitter positions")
    rx = as_vectors(receivers_m, "receiver positions")
    offset = rx - tx
    distance = np.linalg.norm(offset, axis=-1)
    if np.any(distance == 0.0):
        raise InputError("a receiver coincides with a transmitter")
    if not (math.isfinite(order) and order >= 0.0):
        raise InputError(f"Lambertian order must be >= 0, got {order!r}")
    direction = offset / distance[..., None]
    cos_emission = np.sum(direction * unit_vectors(transmitter_normals, "transmitter normals"), axis=-1)
    cos_incidence = -np.sum(direction * unit_vectors(receiver_normals, "receiver normals"), axis=-1)
    inside = (cos_emission > 0.0) & (cos_incidence > 0.0) & (cos_incidence >= math.cos(half_fov_rad) - 1e-12)
    gain = (order + 1.0) / (2.0 * math.pi * distance**2) * np.clip(cos_emission, 0.0, None) ** order
    return np.asarray(np.where(inside, gain * cos_incidence * area_m2, 0.0))
