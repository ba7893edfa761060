"""Angles of arrival, frames and the receiver's field of view.

Conventions (``DESIGN.md``): the global frame has x, y on the floor and z up; the receiver body frame
has +z along the optical axis (at the ceiling when the receiver lies flat). A direction ``u`` has
azimuth ``atan2(u_y, u_x)`` in (-pi, pi] and polar angle ``arccos(u_z)`` in [0, pi]. A pose is a
:class:`scipy.spatial.transform.Rotation` from body to global plus a position.

Azimuth at the zenith and nadir
-------------------------------
Along the optical axis (``u_x = u_y = 0``) the azimuth is undefined. optiloc's rule: when the
horizontal part of a direction is at most :data:`AZIMUTH_UNDEFINED_TOLERANCE` times its length, the
azimuth returned is exactly ``0.0`` (never NaN, never the +-pi that ``atan2(-0.0, -0.0)`` gives), and
:func:`azimuth_is_defined` reports ``False`` there, so callers can tell a true 0 from the rule.
The polar angle stays exact there (it is the direction's angle from the axis, well defined everywhere),
so :func:`direction_from_azimuth_polar` of such a pair gives the direction on the same cone about the z
axis turned to azimuth 0: within ``2 * AZIMUTH_UNDEFINED_TOLERANCE`` rad of the original, not equal to
it. Only where the azimuth is defined does the round trip through the angles restore the direction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from optiloc._validate import LARGEST_COORDINATE_M, float_array
from optiloc.errors import InputError

__all__ = [
    "AZIMUTH_UNDEFINED_TOLERANCE",
    "EVERYWHERE",
    "HEMISPHERE",
    "FieldOfView",
    "angle_between",
    "as_vectors",
    "azimuth_is_defined",
    "azimuth_polar",
    "body_to_global",
    "direction_from_azimuth_polar",
    "directions_and_ranges",
    "disc_rim",
    "global_to_body",
    "tangent_basis",
    "unit_vectors",
]

AZIMUTH_UNDEFINED_TOLERANCE = 1e-12
"""Horizontal-to-total length ratio at or below which a direction's azimuth is undefined [-]."""

_FOV_EDGE_TOLERANCE_RAD = 1e-12
"""Directions this close outside a field of view's edge still count as inside [rad]."""

FloatArray = NDArray[np.float64]


def as_vectors(values: ArrayLike, name: str = "vectors") -> FloatArray:
    """Return ``values`` as a finite float64 array of shape ``(..., 3)``.

    Parameters
    ----------
    values : array_like
        Points or directions, last axis of length 3.
    name : str
        What the values are, for the error message.

    Raises
    ------
    InputError
        If the last axis is not 3 or a value is NaN or infinite.
    """
    array = float_array(values, name)
    if array.ndim == 0 or array.shape[-1] != 3:
        raise InputError(f"{name}: expected shape (..., 3), got {array.shape}")
    if not np.all(np.isfinite(array)):
        bad = int(np.count_nonzero(~np.isfinite(array).all(axis=-1)))
        raise InputError(f"{name}: {bad} of them contain NaN or infinite values")
    return array


def as_points(values: ArrayLike, name: str = "points") -> FloatArray:
    """:func:`as_vectors` for positions: also within ``LARGEST_COORDINATE_M`` (1e5 m) of the origin.

    Raises
    ------
    InputError
        As :func:`as_vectors`, or a coordinate beyond the limit.
    """
    array = as_vectors(values, name)
    if array.size and np.abs(array).max() > LARGEST_COORDINATE_M:
        raise InputError(
            f"{name}: coordinates must be within +-{LARGEST_COORDINATE_M:g} m, got {np.abs(array).max():g}"
        )
    return array


def unit_vectors(directions: ArrayLike, name: str = "directions") -> FloatArray:
    """Normalise directions ``(..., 3)`` to unit length.

    Raises
    ------
    InputError
        If a direction is zero, NaN or infinite, or the shape is not ``(..., 3)``.
    """
    array = as_vectors(directions, name)
    # scaled by the largest component first: the norm of (1e200, 0, 0) or (1e-200, 0, 0) neither
    # overflows nor underflows
    scale = np.abs(array).max(axis=-1, keepdims=True) if array.size else np.ones((*array.shape[:-1], 1))
    if np.any(scale == 0.0):
        raise InputError(f"{name}: {int(np.count_nonzero(scale == 0.0))} zero-length direction(s)")
    scaled = array / scale
    unit: FloatArray = scaled / np.linalg.norm(scaled, axis=-1, keepdims=True)
    return unit


def angle_between(first: ArrayLike, second: ArrayLike) -> FloatArray:
    """Angles [rad] between directions ``(..., 3)`` (any lengths), by ``atan2(|a x b|, a . b)``: accurate
    near 0 and pi, where ``arccos`` of the dot product is not."""
    a = np.asarray(first, dtype=np.float64)
    b = np.asarray(second, dtype=np.float64)
    return np.asarray(np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1)))


def azimuth_polar(directions: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Azimuth and polar angle of directions ``(..., 3)`` (any non-zero length).

    Returns
    -------
    azimuth : ndarray, shape (...)
        ``atan2(u_y, u_x)`` in (-pi, pi] [rad]; exactly 0 where it is undefined (see module notes).
    polar : ndarray, shape (...)
        ``arccos(u_z)`` in [0, pi] [rad], the angle from the +z axis.

    Notes
    -----
    Paper 000 [1]_ eqs. (3)-(4) and paper 001 [2]_ eqs. (5)-(6) write the same angles for the
    receiver-to-beacon vector with ``arctan`` of ratios; ``atan2`` keeps the quadrant and the polar
    angle is computed as ``atan2(rho, u_z)``, accurate near 0 and pi where ``arccos`` is not.

    References
    ----------
    .. [1] M. H. Bergen, F. S. Schaal, R. Klukas, J. Cheng, and J. F. Holzman, "Towards the implementation
       of a universal angle-based optical indoor positioning system," UBC Faculty Research and Publications
       (cIRcle), item 1.0396427 (journal, volume, pages, year and DOI not verified).
       https://open.library.ubc.ca/soa/cIRcle/collections/facultyresearchandpublications/52383/items/1.0396427
    .. [2] M. H. Bergen, A. Arafa, X. Jin, R. Klukas, and J. F. Holzman, "Characteristics of angular
       precision and dilution of precision for optical wireless positioning," *J. Lightw. Technol.*,
       vol. 33, no. 20, pp. 4253-4260, Oct. 2015 (DOI not verified).
    """
    u = unit_vectors(directions)
    rho = np.hypot(u[..., 0], u[..., 1])
    defined = rho > AZIMUTH_UNDEFINED_TOLERANCE
    azimuth = np.where(defined, np.arctan2(u[..., 1], u[..., 0]), 0.0)
    azimuth = np.where(azimuth == -np.pi, np.pi, azimuth)
    polar = np.arctan2(rho, u[..., 2])
    return azimuth, polar


def azimuth_is_defined(directions: ArrayLike) -> NDArray[np.bool_]:
    """``True`` where a direction is far enough from the z axis for its azimuth to mean something."""
    u = unit_vectors(directions)
    return np.asarray(np.hypot(u[..., 0], u[..., 1]) > AZIMUTH_UNDEFINED_TOLERANCE)


def direction_from_azimuth_polar(azimuth: ArrayLike, polar: ArrayLike) -> FloatArray:
    """Unit direction ``(..., 3)`` from azimuth and polar angle [rad] (broadcast together).

    Notes
    -----
    The inverse of :func:`azimuth_polar`: the angles of paper 000 [1]_ eqs. (3)-(4) and paper 001 [2]_
    eqs. (5)-(6), ``u = (sin theta cos phi, sin theta sin phi, cos theta)``.

    References
    ----------
    .. [1] M. H. Bergen, F. S. Schaal, R. Klukas, J. Cheng, and J. F. Holzman, "Towards the implementation
       of a universal angle-based optical indoor positioning system," UBC Faculty Research and Publications
       (cIRcle), item 1.0396427 (journal, volume, pages, year and DOI not verified).
       https://open.library.ubc.ca/soa/cIRcle/collections/facultyresearchandpublications/52383/items/1.0396427
    .. [2] M. H. Bergen, A. Arafa, X. Jin, R. Klukas, and J. F. Holzman, "Characteristics of angular
       precision and dilution of precision for optical wireless positioning," *J. Lightw. Technol.*,
       vol. 33, no. 20, pp. 4253-4260, Oct. 2015 (DOI not verified).
    """
    phi = float_array(azimuth, "azimuth")
    theta = float_array(polar, "polar angle")
    if not (np.all(np.isfinite(phi)) and np.all(np.isfinite(theta))):
        raise InputError("azimuth and polar angles must be finite")
    try:
        phi, theta = np.broadcast_arrays(phi, theta)
    except ValueError:
        raise InputError(f"azimuth {phi.shape} and polar angle {theta.shape} do not broadcast together") from None
    sin_theta = np.sin(theta)
    return np.stack(
        np.broadcast_arrays(sin_theta * np.cos(phi), sin_theta * np.sin(phi), np.cos(theta)),
        axis=-1,
    )


def _rotate(rotation: Rotation, vectors: ArrayLike, inverse: bool) -> FloatArray:
    v = as_vectors(vectors)
    matrix = rotation.as_matrix()
    if inverse:
        matrix = np.swapaxes(matrix, -1, -2)
    if matrix.ndim == 2:
        return np.asarray(v @ matrix.T)
    if v.ndim < 2 or v.shape[0] != matrix.shape[0]:
        raise InputError(
            f"a batch of {matrix.shape[0]} rotations needs vectors of shape ({matrix.shape[0]}, ..., 3), got {v.shape}"
        )
    flat = v.reshape(v.shape[0], -1, 3)
    rotated: FloatArray = np.einsum("nij,nkj->nki", matrix, flat).reshape(v.shape)
    return rotated


def body_to_global(rotation: Rotation, vectors: ArrayLike) -> FloatArray:
    """Rotate body-frame vectors ``(..., 3)`` into the global frame.

    A single rotation applies to every vector; a batch of ``N`` rotations applies rotation ``k`` to
    ``vectors[k]``, which must have shape ``(N, ..., 3)``.
    """
    return _rotate(rotation, vectors, inverse=False)


def global_to_body(rotation: Rotation, vectors: ArrayLike) -> FloatArray:
    """Rotate global-frame vectors ``(..., 3)`` into the body frame (inverse of :func:`body_to_global`)."""
    return _rotate(rotation, vectors, inverse=True)


def directions_and_ranges(receiver: ArrayLike, beacons: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Unit directions and distances from receiver positions to beacons.

    Parameters
    ----------
    receiver : array_like, shape (..., 3)
        Receiver positions [m].
    beacons : array_like, shape (n, 3)
        Beacon positions [m].

    Returns
    -------
    directions : ndarray, shape (..., n, 3)
        Unit vectors from each receiver position to each beacon (global frame).
    ranges : ndarray, shape (..., n)
        Distances [m].

    Raises
    ------
    InputError
        If a receiver coincides with a beacon (the direction is undefined).
    """
    p = as_vectors(receiver, "receiver positions")
    b = as_vectors(beacons, "beacon positions")
    offsets = b - p[..., None, :]
    ranges = np.linalg.norm(offsets, axis=-1)
    if np.any(ranges == 0.0):
        raise InputError("a receiver position coincides with a beacon: the direction is undefined")
    return offsets / ranges[..., None], ranges


@dataclass(frozen=True)
class FieldOfView:
    """A receiver's field of view: a cone about the body +z axis, optionally with a blind centre.

    Parameters
    ----------
    max_polar_rad : float
        Largest polar angle the receiver images [rad]; half the full FOV angle.
    min_polar_rad : float
        Smallest polar angle it measures [rad]; paper 001 finds the azimuth unusable below 3 deg.

    Notes
    -----
    Paper 001 [1]_ section II.A: effective imaging for ``3 deg <= theta <= 60 deg``, "an angular FOV of
    roughly 120 deg", so the full FOV angle is twice :attr:`max_polar_rad`.

    References
    ----------
    .. [1] M. H. Bergen, A. Arafa, X. Jin, R. Klukas, and J. F. Holzman, "Characteristics of angular
       precision and dilution of precision for optical wireless positioning," *J. Lightw. Technol.*,
       vol. 33, no. 20, pp. 4253-4260, Oct. 2015 (DOI not verified).
    """

    max_polar_rad: float
    min_polar_rad: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.max_polar_rad) and 0.0 < self.max_polar_rad <= math.pi):
            raise InputError(
                "field of view: the full angle must be in (0, 360] deg, "
                f"got {2 * math.degrees(self.max_polar_rad):g} deg"
            )
        if not (math.isfinite(self.min_polar_rad) and 0.0 <= self.min_polar_rad < self.max_polar_rad):
            raise InputError(
                "field of view: the minimum polar angle must be >= 0 and below the maximum "
                f"({math.degrees(self.max_polar_rad):g} deg), got {math.degrees(self.min_polar_rad):g} deg"
            )

    @classmethod
    def from_degrees(cls, fov_deg: float, min_polar_deg: float = 0.0) -> FieldOfView:
        """Field of view from its full angle and the minimum polar angle [deg]."""
        if not math.isfinite(fov_deg) or not 0.0 < fov_deg <= 360.0:
            raise InputError(f"field of view: the full angle must be in (0, 360] deg, got {fov_deg:g} deg")
        return cls(math.radians(fov_deg) / 2.0, math.radians(min_polar_deg))

    @property
    def full_angle_rad(self) -> float:
        """The full FOV angle [rad]."""
        return 2.0 * self.max_polar_rad

    def contains(self, directions_body: ArrayLike) -> NDArray[np.bool_]:
        """``True`` for body-frame directions ``(..., 3)`` inside the field of view (edges included)."""
        return self.contains_cosine(unit_vectors(directions_body)[..., 2])

    def contains_polar(self, polar_rad: ArrayLike) -> NDArray[np.bool_]:
        """``True`` for polar angles [rad] inside the field of view (edges included, to 1e-12 rad)."""
        return self.contains_cosine(np.cos(np.asarray(polar_rad, dtype=np.float64)))

    def cosine_limits(self) -> tuple[float, float]:
        """The cosines of the polar angle inside the field of view: ``[widest, narrowest]`` (edges
        included to 1e-12 rad; ``narrowest`` is ``inf`` without a blind centre)."""
        widest = math.cos(min(self.max_polar_rad + _FOV_EDGE_TOLERANCE_RAD, math.pi))
        narrowest = (
            math.cos(max(self.min_polar_rad - _FOV_EDGE_TOLERANCE_RAD, 0.0)) if self.min_polar_rad > 0.0 else math.inf
        )
        return widest, narrowest

    def contains_cosine(self, cos_polar: ArrayLike) -> NDArray[np.bool_]:
        """``True`` for cosines of the polar angle inside the field of view (the cheap test)."""
        cosine = np.asarray(cos_polar, dtype=np.float64)
        widest, narrowest = self.cosine_limits()
        return np.asarray((cosine >= widest) & (cosine <= narrowest))


HEMISPHERE = FieldOfView(math.pi / 2.0)
"""The hemisphere a receiver faces: every direction up to 90 deg from its optical axis."""
EVERYWHERE = FieldOfView(math.pi)
"""No field-of-view limit."""


def tangent_basis(u: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Two unit vectors ``(..., 3)`` perpendicular to unit vectors ``u`` and to each other.

    ``e1 x e2 = u``. The helper axis is z, or x for directions within about 26 deg of the z axis, so
    the basis is smooth except where that choice switches.
    """
    v = np.asarray(u, dtype=np.float64)
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    near_z = np.abs(z) >= 0.9
    # helper (0, 0, 1) -> e1 = (-y, x, 0); helper (1, 0, 0) -> e1 = (0, -z, y)
    e1 = np.stack([np.where(near_z, 0.0, -y), np.where(near_z, -z, x), np.where(near_z, y, 0.0)], axis=-1)
    e1 /= np.linalg.norm(e1, axis=-1, keepdims=True)
    e2 = np.stack(
        [y * e1[..., 2] - z * e1[..., 1], z * e1[..., 0] - x * e1[..., 2], x * e1[..., 1] - y * e1[..., 0]],
        axis=-1,
    )
    return e1, e2


def disc_rim(centres_m: ArrayLike, normals: ArrayLike, radius_m: float, points: int = 64) -> FloatArray:
    """``points`` points ``(n, points, 3)`` on the rims of discs of ``radius_m`` at ``centres_m``
    ``(n, 3)``, perpendicular to ``normals`` ``(n, 3)`` (a round LED's outline)."""
    centres = np.asarray(centres_m, dtype=np.float64)
    e1, e2 = tangent_basis(unit_vectors(normals))
    angle = np.linspace(0.0, 2 * math.pi, points, endpoint=False)
    ring = np.cos(angle)[None, :, None] * e1[:, None, :] + np.sin(angle)[None, :, None] * e2[:, None, :]
    return np.asarray(centres[:, None, :] + radius_m * ring)
