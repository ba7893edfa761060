"""Position information over a floor, beacon by beacon: the design search's error model.

Each pair of a receiver point and a beacon it sees adds one term to the point's information, so a
layout's errors are sums over pairs and removing a beacon subtracts its terms
(:mod:`optiloc.design.prune`). With ``P = I - u u^T`` (``u`` the unit bearing, ``R`` the range) and an
isotropic angular error, a pair adds ``P / R^2`` to the position information (paper 001 eq. (4) in
optiloc's isotropic convention, :mod:`optiloc.dop`); without the orientation (``pose``) it adds
``P / R^2``, ``P`` and ``[u]x / R`` to the position, orientation and cross blocks, and the position's
information is their Schur complement (:func:`optiloc.dop.orientation_free_dop`). A camera's
per-bearing information ``W`` (:func:`optiloc.planning.camera_weights`) replaces ``P``: ``W / R^2``,
``[u]x^T W [u]x`` and ``W [u]x / R``.

Pairs are found with a k-d tree over the beacons' plan positions, within the footprint of the field
of view at each receiver height, then kept by the exact cone test.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from itertools import chain

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree
from scipy.stats import chi2

from optiloc.dop import BearingWeights, isotropic_information_sums
from optiloc.geometry import FieldOfView

__all__ = [
    "ERROR_MEASURES", "MAX_BLOCK_PAIRS", "FloorInformation", "floor_information", "floor_sums", "pair_count",
    "point_errors", "position_covariances",
]  # fmt: skip

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

ERROR_MEASURES = ("sigma_p", "p95")
"""What a requirement bounds at a floor point: ``sigma_p = sigma_a sqrt(tr C)`` (paper 001 eq. (1)),
or the 95th percentile of the 3D position error."""

MAX_BLOCK_PAIRS = 2_000_000
"""Most (point, beacon) pairs :func:`floor_sums` holds at once: a view to the horizon pairs every point
with every beacon."""
_MAX_CONDITION = 1e12
"""``tr(N) tr(N^-1)`` above which a point's geometry counts as degenerate (as :mod:`optiloc.dop`)."""


@dataclass(frozen=True, eq=False)
class FloorInformation:
    """Information sums at receiver points and the pair terms they are made of.

    Attributes
    ----------
    method : {"aoa", "pose"}
    sums : ndarray, shape (P, d)
        Per point: the six upper entries of the position information (``aoa``, ``d = 6``), or those of
        the position and orientation blocks and the nine of the cross block (``pose``, ``d = 21``)
        [1/m^2, 1/m, 1], relative to the reference angular error.
    n_visible : ndarray of int, shape (P,)
        Beacons each point sees.
    pair_point, pair_beacon : ndarray of int, shape (k,)
        The point and the beacon of each pair.
    terms : ndarray, shape (k, d)
        Each pair's term of :attr:`sums`.
    """

    method: str
    sums: FloatArray
    n_visible: IntArray
    pair_point: IntArray
    pair_beacon: IntArray
    terms: FloatArray


def _footprints(points: FloatArray, beacons: FloatArray, fov: FieldOfView) -> Iterator[tuple[IntArray, cKDTree, float]]:
    """Per receiver height: the rows of ``points`` at it, a k-d tree of their plan positions, and the
    plan radius [m] within which a level receiver there can see the highest beacon (the whole layout
    for a view to the horizon)."""
    top = float(beacons[:, 2].max())
    extent = float(np.ptp(beacons[:, :2], axis=0).max()) + float(np.ptp(points[:, :2], axis=0).max()) + 1.0
    for height in np.unique(points[:, 2]):
        rows = np.flatnonzero(points[:, 2] == height)
        if fov.max_polar_rad >= math.pi / 2:
            radius = extent
        else:
            radius = max(top - float(height), 0.0) * math.tan(fov.max_polar_rad) * (1 + 1e-9)
        yield rows, cKDTree(points[rows, :2]), radius


def pair_count(points: FloatArray, beacons: FloatArray, fov: FieldOfView) -> int:
    """At least as many as the pairs :func:`floor_information` finds: the beacons within each point's
    footprint, before the exact cone test."""
    return sum(
        int(np.sum(tree.query_ball_point(beacons[:, :2], radius, return_length=True)))
        for _, tree, radius in _footprints(points, beacons, fov)
    )


def _pairs(points: FloatArray, beacons: FloatArray, fov: FieldOfView) -> tuple[IntArray, IntArray, FloatArray]:
    """Every (point, beacon) pair with the beacon inside a level receiver's ``fov``, and its offset
    (beacon minus point) [m]."""
    found_points: list[IntArray] = []
    found_beacons: list[IntArray] = []
    for rows, tree, radius in _footprints(points, beacons, fov):
        found = tree.query_ball_point(beacons[:, :2], radius, return_sorted=False)
        near: list[list[int]] = list(np.asarray(found, dtype=object))  # one list of point indices per beacon
        counts = np.fromiter(map(len, near), np.int64, count=len(near))
        found_points.append(rows[np.fromiter(chain.from_iterable(near), np.int64, count=int(counts.sum()))])
        found_beacons.append(np.repeat(np.arange(len(beacons)), counts))
    point_index, beacon_index = np.concatenate(found_points), np.concatenate(found_beacons)
    offsets = beacons[beacon_index] - points[point_index]
    range2 = np.einsum("ki,ki->k", offsets, offsets)
    keep = range2 > 0.0
    keep[keep] = fov.contains_cosine(offsets[keep, 2] / np.sqrt(range2[keep]))
    return point_index[keep], beacon_index[keep], offsets[keep]


def _upper(matrices: FloatArray) -> FloatArray:
    """The six upper entries (xx, yy, zz, xy, xz, yz) of symmetric 3x3 matrices ``(k, 3, 3)``."""
    return np.asarray(matrices[:, [0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]])


def _terms(method: str, offsets: FloatArray, weights: BearingWeights | None) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Each pair's information term (module notes) and whether the receiver measures that bearing."""
    range2 = np.einsum("ki,ki->k", offsets, offsets)
    ranges = np.sqrt(range2)
    u = offsets / ranges[:, None]
    if weights is None:  # closed forms of P = I - u u^T: no 3x3 arrays per pair
        x, y, z = u.T
        projector = np.stack([1.0 - x * x, 1.0 - y * y, 1.0 - z * z, -x * y, -x * z, -y * z], axis=1)
        measured = np.ones(len(u), dtype=bool)
        if method == "aoa":
            return projector / range2[:, None], measured
        zero = np.zeros_like(x)
        skew = np.stack([zero, -z, y, z, zero, -x, -y, x, zero], axis=1)  # [u]x, row-major; P [u]x = [u]x
        return np.concatenate([projector / range2[:, None], projector, skew / ranges[:, None]], axis=1), measured
    # a level receiver: its body frame is the global frame
    angular, measured = weights(u)
    angular = np.where(measured[:, None, None], angular, 0.0)
    position = _upper(angular / range2[:, None, None])
    if method == "aoa":
        return position, measured
    zero = np.zeros(len(u))
    skew = np.stack([zero, -u[:, 2], u[:, 1], u[:, 2], zero, -u[:, 0], -u[:, 1], u[:, 0], zero], axis=1)
    skew = skew.reshape(-1, 3, 3)
    orientation = _upper(np.swapaxes(skew, 1, 2) @ angular @ skew)
    cross = (angular @ skew / ranges[:, None, None]).reshape(-1, 9)
    return np.concatenate([position, orientation, cross], axis=1), measured


def floor_information(
    method: str,
    points: FloatArray,
    beacons: FloatArray,
    fov: FieldOfView,
    weights: BearingWeights | None = None,
) -> FloorInformation:
    """The information at level receivers ``points`` ``(P, 3)`` [m] from ``beacons`` ``(n, 3)`` [m]
    inside ``fov`` (and measured by ``weights``, when given), pair by pair (module notes)."""
    point_index, beacon_index, offsets = _pairs(points, beacons, fov)
    terms, measured = _terms(method, offsets, weights)
    point_index, beacon_index, terms = point_index[measured], beacon_index[measured], terms[measured]
    sums = np.stack(
        [np.bincount(point_index, terms[:, k], len(points)).astype(np.float64) for k in range(terms.shape[1])], axis=1
    )
    n_visible = np.bincount(point_index, minlength=len(points)).astype(np.int64)
    return FloorInformation(method, sums, n_visible, point_index, beacon_index, terms)


def floor_sums(
    method: str,
    points: FloatArray,
    beacons: FloatArray,
    fov: FieldOfView,
    weights: BearingWeights | None = None,
) -> tuple[FloatArray, IntArray]:
    """:attr:`FloorInformation.sums` and :attr:`~FloorInformation.n_visible` alone: for ``aoa`` with an
    isotropic error from the compiled closed forms (:func:`optiloc.dop.isotropic_information_sums`),
    otherwise pair by pair (:func:`floor_information`)."""
    if method == "aoa" and weights is None:
        return isotropic_information_sums(points, beacons, fov)
    block = max(1, MAX_BLOCK_PAIRS // max(len(beacons), 1))  # pairs held at once, however wide the view
    parts = [
        floor_information(method, points[k : k + block], beacons, fov, weights) for k in range(0, len(points), block)
    ]
    return np.concatenate([part.sums for part in parts]), np.concatenate([part.n_visible for part in parts])


def _symmetric(upper: FloatArray) -> FloatArray:
    xx, yy, zz, xy, xz, yz = upper.T
    return np.stack([xx, xy, xz, xy, yy, yz, xz, yz, zz], axis=-1).reshape(-1, 3, 3)


def _adjugate(upper: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The adjugate (upper entries, as ``upper``) and the determinant of symmetric 3x3 matrices given
    by their upper entries ``(k, 6)``: closed forms, no per-matrix LAPACK call."""
    a, b, c, d, e, f = upper.T
    adjugate = np.stack(
        [b * c - f * f, a * c - e * e, a * b - d * d, e * f - c * d, d * f - b * e, d * e - a * f], axis=1
    )
    determinant = a * adjugate[:, 0] + d * adjugate[:, 3] + e * adjugate[:, 4]
    return adjugate, determinant


def _inverse(upper: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Inverses (upper entries) of symmetric 3x3 matrices ``(k, 6)`` and which are regular: a positive
    determinant and ``tr(N) tr(N^-1)`` below :data:`_MAX_CONDITION` (as :mod:`optiloc.dop`)."""
    adjugate, determinant = _adjugate(upper)
    regular = determinant > 0.0
    safe = np.where(regular, determinant, 1.0)
    inverse = adjugate / safe[:, None]
    regular &= upper[:, :3].sum(axis=1) * inverse[:, :3].sum(axis=1) < _MAX_CONDITION
    return inverse, regular


def position_covariances(
    method: str, sums: FloatArray, n_visible: IntArray, min_in_view: int
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """The position covariance at each point relative to the reference angular error (upper entries
    as the sums, ``(P, 6)`` [m^2/rad^2]) from its information ``sums``, and where it exists (at least
    ``min_in_view`` beacons seen, a regular geometry; :func:`point_errors`)."""
    position = sums[:, :6]
    usable = n_visible >= min_in_view
    if method == "pose":  # the Schur complement N_pp - N_pw N_ww^-1 N_pw^T
        orientation_inverse, regular = _inverse(sums[:, 6:12])
        usable &= regular
        cross = sums[:, 12:21].reshape(-1, 3, 3)
        reduced = np.einsum("kij,kjl,kml->kim", cross, _symmetric(orientation_inverse), cross)
        position = position - reduced[:, [0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]]
    covariance, regular = _inverse(position)
    return covariance, usable & regular


def point_errors(
    method: str, sums: FloatArray, n_visible: IntArray, min_in_view: int, sigma_rad: float, measure: str
) -> FloatArray:
    """The error ``measure`` [m] at each point from its information ``sums`` (:class:`FloorInformation`);
    ``inf`` where fewer than ``min_in_view`` beacons are seen or the geometry is degenerate.

    Notes
    -----
    ``sigma_p = sigma_a sqrt(tr C)`` with ``C`` the inverse of the position information (paper 001
    eq. (1), (4)). The 95th percentile of ``|e|`` for ``e ~ N(0, sigma_a^2 C)`` is that of a weighted sum
    of chi-squares, ``sum lambda_i chi2_1``; it is taken as ``g chi2_h`` with the first two moments
    matched (Satterthwaite), ``g = tr(C^2) / tr(C)`` and ``h = tr(C)^2 / tr(C^2)``: exact when the
    eigenvalues are equal, or all but one are zero, and within 1 % between.
    """
    covariance, usable = position_covariances(method, sums, n_visible, min_in_view)
    trace = covariance[:, :3].sum(axis=1)
    errors = np.full(len(sums), np.inf)
    if measure == "sigma_p":
        errors[usable] = sigma_rad * np.sqrt(trace[usable])
    else:
        square = np.sum(covariance[:, :3] ** 2, axis=1) + 2.0 * np.sum(covariance[:, 3:] ** 2, axis=1)
        trace, square = trace[usable], square[usable]
        errors[usable] = sigma_rad * np.sqrt(square / trace * chi2.ppf(0.95, trace**2 / square))
    return errors
