"""The orientation-free core (:class:`MultiStartCore`): starting poses, their refinement, and the
choice among several solutions.

Without the orientation, the bearings fix a pose only up to a few discrete solutions (up to four
from three beacons). Starts come from OpenCV's perspective-n-point solvers on the bearings turned into
normalised image points of a virtual pinhole camera: SQPnP for four or more bearings, AP3P (all its
solutions) for three. When they give nothing acceptable (bearings wider than a pinhole takes, a
degenerate configuration, a blunder), more starts are tried: AP3P on triples of the bearings and a
coarse search of the angle-difference objective over the bounds.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import ClassVar

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from optiloc._validate import LARGEST_COORDINATE_M, kernel_array
from optiloc.errors import InputError
from optiloc.geometry import angle_between, as_vectors
from optiloc.solve import _kernels
from optiloc.solve.core import ENUMERATE_UP_TO, Problem, Solution, refine_epochs
from optiloc.solve.fix import FixStatus

__all__ = [
    "DISTINCT_M",
    "PNP_HYPOTHESIS_SIZE",
    "Bounds",
    "Choice",
    "MultiStartCore",
    "check_bounds",
    "choose",
    "default_search_bounds",
    "grid_costs",
    "pair_angles",
    "pair_weights",
    "pinhole_starts",
    "pnp_hypotheses",
    "search_grid",
]

FloatArray = NDArray[np.float64]
Bounds = tuple[float, float, float, float, float, float]
"""A box ``(x_min, y_min, z_min, x_max, y_max, z_max)`` [m] the receiver is known to be in."""

_MIN_PINHOLE_COSINE = 0.05
"""Bearings must be within ``acos(0.05)`` (87 deg) of their mean direction for the pinhole starts."""
_IDENTITY = np.eye(3)
_MAX_TRIPLES = 20
"""Most triples of bearings whose AP3P solutions are tried when the first starts fail."""
_WIDE_TRIPLES_UP_TO = 7
"""Epochs of up to this many bearings also start from the AP3P solutions of their
:data:`_WIDE_TRIPLES` widest triples, in the first round: SQPnP gives one start, and a second pose that
fits as well is then missed. Measured on clean epochs of the integrity Monte Carlo
(:mod:`optiloc.integrity`): a second fitting pose in 94 of 600 epochs of four bearings, 20 of 600 of
five, 2 of 600 of six, 1 of 400 of seven, none of 800 of eight or of ten; the two widest triples reach
93, 20, 2 and 1 of them, every triple 94, 20, 2 and 1, at five times the starts."""
_WIDE_TRIPLES = 2
DISTINCT_M = 1e-3
"""Solutions closer than this [m] are the same solution."""


def check_bounds(bounds: Bounds | None) -> Bounds | None:
    """``bounds`` as floats, or :class:`InputError` unless each minimum is below its maximum."""
    if bounds is None:
        return None
    try:
        values = tuple(float(v) for v in bounds)
    except (TypeError, ValueError):
        raise InputError(
            f"bounds must be six numbers (x_min, y_min, z_min, x_max, y_max, z_max), got {bounds!r:.80}"
        ) from None
    if (
        len(values) != 6
        or not all(abs(v) <= LARGEST_COORDINATE_M for v in values)  # NaN fails too
        or any(values[k] >= values[k + 3] for k in range(3))
    ):
        raise InputError(
            f"bounds must be (x_min, y_min, z_min, x_max, y_max, z_max) within +-{LARGEST_COORDINATE_M:g} m, "
            f"minima below maxima, got {bounds}"
        )
    return values[0], values[1], values[2], values[3], values[4], values[5]


def default_search_bounds(beacons: FloatArray) -> Bounds:
    """A box under the beacons for grid searches: their horizontal extent widened by 10% (at least
    0.5 m), from the floor ``z = 0`` (or 1 m below the lowest beacon, if that is lower) up to 5 cm
    below the lowest beacon."""
    low, high = beacons.min(axis=0), beacons.max(axis=0)
    margin = max(0.1 * float(max(high[0] - low[0], high[1] - low[1])), 0.5)
    return (
        float(low[0] - margin),
        float(low[1] - margin),
        float(min(0.0, low[2] - 1.0)),
        float(high[0] + margin),
        float(high[1] + margin),
        float(low[2] - 0.05),  # below, not at, the lowest beacon: no grid point on a beacon itself
    )


def pair_angles(directions: FloatArray, first: NDArray[np.intp], second: NDArray[np.intp]) -> FloatArray:
    """Angles [rad] between direction pairs ``(..., pairs)`` of unit directions ``(..., n, 3)``.

    Notes
    -----
    Paper 000 [1]_ eq. (8): ``gamma_mn = arccos(r_m . r_n / (|r_m| |r_n|))``, the angle difference of
    arrival, the same in every frame; computed with ``atan2`` so that it stays accurate near 0 and pi.

    References
    ----------
    .. [1] M. H. Bergen, F. S. Schaal, R. Klukas, J. Cheng, and J. F. Holzman, "Towards the implementation
       of a universal angle-based optical indoor positioning system," UBC Faculty Research and Publications
       (cIRcle), item 1.0396427 (journal, volume, pages, year and DOI not verified).
       https://open.library.ubc.ca/soa/cIRcle/collections/facultyresearchandpublications/52383/items/1.0396427
    """
    return angle_between(directions[..., first, :], directions[..., second, :])


def pair_weights(weights: FloatArray, first: NDArray[np.intp], second: NDArray[np.intp]) -> FloatArray:
    """Weight ``1 / (sigma_a^2 + sigma_b^2)`` of each angle difference ``(..., pairs)``; 0 if either
    bearing is left out."""
    a, b = weights[..., first], weights[..., second]
    with np.errstate(divide="ignore"):  # np.where evaluates 1/0 for left-out bearings too, then drops it
        return np.where((a > 0.0) & (b > 0.0), 1.0 / (1.0 / a + 1.0 / b), 0.0)


def pinhole_starts(
    beacons: FloatArray, bearings: FloatArray, *, minimal: bool = False
) -> list[tuple[FloatArray, FloatArray]]:
    """Candidate poses ``(position, body-to-global rotation)`` from OpenCV's PnP solvers.

    Parameters
    ----------
    beacons : ndarray, shape (k, 3)
        Positions of the beacons seen [m], ``k >= 3``.
    bearings : ndarray, shape (k, 3)
        Unit bearings to them in the body frame.
    minimal : bool
        For ``k = 4``: AP3P on three bearings, the fourth choosing among its poses, instead of SQPnP.

    Returns
    -------
    list
        SQPnP's pose for ``k >= 4``, every AP3P pose for ``k = 3``; empty when the bearings do not
        fit in front of one virtual pinhole camera or OpenCV finds nothing (or refuses the input).

    Notes
    -----
    OpenCV's SQPnP (Terzakis and Lourakis [1]_, ``cv2.SOLVEPNP_SQPNP``) and AP3P (Ke and
    Roumeliotis [2]_, ``cv2.SOLVEPNP_AP3P``) on the bearings turned into the normalised image points
    of a virtual pinhole camera looking along their mean direction.

    References
    ----------
    .. [1] G. Terzakis and M. Lourakis, "A consistently fast and globally optimal solution to the
       perspective-n-point problem," in *Computer Vision - ECCV 2020*, Springer, 2020, pp. 478-494.
       https://doi.org/10.1007/978-3-030-58452-8_28
    .. [2] T. Ke and S. I. Roumeliotis, "An efficient algebraic solution to the perspective-three-point
       problem," in *Proc. IEEE Conf. Comput. Vis. Pattern Recognit. (CVPR)*, 2017, pp. 4618-4626.
       https://doi.org/10.1109/CVPR.2017.491
    """
    # rows of ``virtual`` take the mean bearing to +z; image points are normalised (x/z, y/z) of a
    # camera with focal length 1, so the intrinsics are I
    virtual, image, usable = _kernels.virtual_camera(np.ascontiguousarray(bearings), _MIN_PINHOLE_COSINE)
    if not usable:
        return []
    world = np.ascontiguousarray(beacons)
    camera = _IDENTITY
    try:
        if len(beacons) == 4 and minimal:  # AP3P on three, the fourth picks among its poses: a third of SQPnP's time
            ok, rvec, tvec = cv2.solvePnP(world, image, camera, None, flags=cv2.SOLVEPNP_AP3P)
            solutions = [(rvec, tvec)] if ok else []
        elif len(beacons) >= 4:
            ok, rvec, tvec = cv2.solvePnP(world, image, camera, None, flags=cv2.SOLVEPNP_SQPNP)
            solutions = [(rvec, tvec)] if ok else []
        else:
            count, rvecs, tvecs = cv2.solveP3P(world, image, camera, None, flags=cv2.SOLVEPNP_AP3P)
            solutions = list(zip(rvecs, tvecs, strict=True))[:count]
    except cv2.error:  # OpenCV's own checks (a tiny or degenerate configuration): other starts follow
        return []
    starts = []
    for rvec, tvec in solutions:
        world_to_camera = cv2.Rodrigues(rvec)[0]
        # OpenCV's x_cam = R x_world + t: the camera centre (x_cam = 0) is -R^T t
        position = -world_to_camera.T @ np.asarray(tvec, dtype=np.float64).reshape(3)
        if np.all(np.isfinite(position)):
            # body -> virtual camera (``virtual``) -> world (R^T): the body-to-global rotation
            starts.append((position, world_to_camera.T @ virtual))
    return starts


PNP_HYPOTHESIS_SIZE = 4
"""Bearings in a hypothesis of the orientation-free blunder search: three leave up to four poses, so a
fourth decides."""


def pnp_hypotheses(problem: Problem, subsets: NDArray[np.intp]) -> tuple[FloatArray, FloatArray]:
    """The poses fitted to each subset of the bearings of ``problem``'s one epoch: the
    orientation-free cores' :meth:`~optiloc.solve.core.Core.hypotheses`.

    With few bearings, when every subset is tried, OpenCV's SQPnP (:func:`pinhole_starts`); with many,
    when subsets are drawn at random, its AP3P (three bearings, the fourth choosing among the poses,
    a third of SQPnP's time), each pose refined on its subset in one compiled batch.
    """
    minimal = math.comb(int(np.count_nonzero(problem.weights[0])), PNP_HYPOTHESIS_SIZE) > ENUMERATE_UP_TO
    owners, positions, rotations = [], [], []
    for row, subset in enumerate(subsets):
        for position, rotation in pinhole_starts(problem.beacons[subset], problem.measured[0, subset], minimal=minimal):
            owners.append(row)
            positions.append(position)
            rotations.append(rotation)
    if not positions:
        return np.zeros((0, 3)), np.zeros((0, 3, 3))
    if not minimal:
        return np.array(positions), np.array(rotations)
    masks = np.zeros((len(owners), problem.weights.shape[1]), dtype=bool)
    np.put_along_axis(masks, subsets[owners], True, axis=1)
    guesses = problem.with_weights(np.where(masks, problem.weights[0], 0.0))
    found = refine_epochs(
        _kernels.Refinement.POSE, guesses.beacons, guesses.measured, guesses.weights,
        start_positions=np.array(positions), start_rotations=np.array(rotations), max_iterations=20, tolerance=1e-6,
    )  # fmt: skip
    good = found.valid & np.all(np.isfinite(found.positions), axis=1)
    return found.positions[good], found.rotations[good]


def search_grid(bounds: Bounds, step_m: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Axis coordinates ``(x, y, z)`` [m] of a grid over ``bounds`` with ``step_m``, both ends included
    where the step divides the box.

    Notes
    -----
    The grid of the exhaustive search of paper 000 [1]_ section IV.A (eqs. (8)-(9)): a spatial step
    over a bounded positioning region.

    References
    ----------
    .. [1] M. H. Bergen, F. S. Schaal, R. Klukas, J. Cheng, and J. F. Holzman, "Towards the implementation
       of a universal angle-based optical indoor positioning system," UBC Faculty Research and Publications
       (cIRcle), item 1.0396427 (journal, volume, pages, year and DOI not verified).
       https://open.library.ubc.ca/soa/cIRcle/collections/facultyresearchandpublications/52383/items/1.0396427
    """
    axes = []
    for k in range(3):
        low, high = bounds[k], bounds[k + 3]
        count = math.floor((high - low) / step_m + 1e-9) + 1  # 1e-9: a step that divides the box keeps its end
        axes.append(np.asarray(low + step_m * np.arange(count), dtype=np.float64))
    return axes[0], axes[1], axes[2]


def grid_costs(
    points: FloatArray,
    beacons: FloatArray,
    measured: FloatArray,
    weights: FloatArray,
    first: NDArray[np.intp],
    second: NDArray[np.intp],
    chunk: int = 16384,
) -> tuple[NDArray[np.intp], FloatArray]:
    """Best grid point per epoch for the angle-difference objective, and its cost.

    Parameters
    ----------
    points : ndarray, shape (G, 3)
        Candidate receiver positions [m].
    measured : ndarray, shape (T, pairs)
        Measured angle differences [rad].
    weights : ndarray, shape (T, pairs)
        Pair weights (:func:`pair_weights`).

    Returns
    -------
    index : ndarray of int, shape (T,)
        Row of ``points`` minimising ``sum w (gamma_measured - gamma(p))^2``.
    cost : ndarray, shape (T,)

    Notes
    -----
    Paper 000 [1]_ eqs. (8)-(9), section IV.A: the exhaustive search "for the position whose ADOAs best
    match the measured ADOAs". For all epochs at once the cost expands to ``sum w g_m^2 - 2 (w g_m) .
    g(p) + w . g(p)^2``, two matrix products per block of grid points.

    References
    ----------
    .. [1] M. H. Bergen, F. S. Schaal, R. Klukas, J. Cheng, and J. F. Holzman, "Towards the implementation
       of a universal angle-based optical indoor positioning system," UBC Faculty Research and Publications
       (cIRcle), item 1.0396427 (journal, volume, pages, year and DOI not verified).
       https://open.library.ubc.ca/soa/cIRcle/collections/facultyresearchandpublications/52383/items/1.0396427
    """
    constant = np.sum(weights * measured**2, axis=1)
    best_cost = np.full(len(measured), np.inf)
    best_index = np.zeros(len(measured), dtype=np.intp)
    weighted = weights * measured
    for start in range(0, len(points), chunk):
        # in blocks, so that the (chunk, n, 3) offsets and (T, chunk) costs stay small whatever the grid
        block = points[start : start + chunk]
        offsets = beacons[None, :, :] - block[:, None, :]  # (chunk, n, 3)
        gamma = pair_angles(offsets / np.linalg.norm(offsets, axis=-1, keepdims=True), first, second)
        cost = constant[:, None] - 2.0 * weighted @ gamma.T + weights @ (gamma * gamma).T  # (T, chunk)
        index = np.argmin(cost, axis=1)
        value = cost[np.arange(len(cost)), index]  # each epoch's minimum over the block
        better = value < best_cost
        best_cost[better] = value[better]
        best_index[better] = start + index[better]
    return best_index, best_cost


def _grid_starts(
    beacons: FloatArray,
    bearings: FloatArray,
    weights: FloatArray,
    bounds: Bounds,
    per_axis: int = 15,
    keep: int = 4,
) -> list[tuple[FloatArray, FloatArray]]:
    """Starts from a coarse search of the angle-difference objective: the best grid points at least
    two grid steps apart, each with the rotation that best aligns the bearings from there."""
    first, second = np.triu_indices(len(beacons), k=1)
    # one step for all axes, from the longest: at most ``per_axis`` points along any axis
    step = max((bounds[k + 3] - bounds[k]) / (per_axis - 1) for k in range(3))
    gx, gy, gz = search_grid(bounds, step)
    points = np.stack(np.meshgrid(gx, gy, gz, indexing="ij"), axis=-1).reshape(-1, 3)
    offsets = beacons[None] - points[:, None]
    gamma = pair_angles(offsets / np.linalg.norm(offsets, axis=-1, keepdims=True), first, second)
    measured = pair_angles(bearings, first, second)
    cost = np.sum(pair_weights(weights, first, second) * (gamma - measured) ** 2, axis=1)
    starts: list[tuple[FloatArray, FloatArray]] = []
    beacons, bearings, weights = map(kernel_array, (beacons, bearings, weights))
    for index in np.argsort(cost):
        point = points[index]
        # the grid neighbours of a good point are good too: starts kept apart can reach different solutions
        if all(np.linalg.norm(point - kept) > 2.0 * step for kept, _ in starts):
            starts.append((point, _kernels.wahba(beacons, bearings, weights, kernel_array(point))))
        if len(starts) == keep:
            break
    return starts


def _more_starts(
    beacons: FloatArray, bearings: FloatArray, weights: FloatArray, bounds: Bounds
) -> list[tuple[FloatArray, FloatArray]]:
    """Second-round starts: AP3P on triples of the bearings, then the coarse grid."""
    return _triple_starts(beacons, bearings) + _grid_starts(beacons, bearings, weights, bounds)


def _triple_starts(beacons: FloatArray, bearings: FloatArray) -> list[tuple[FloatArray, FloatArray]]:
    """Every AP3P solution of triples of the bearings (at most :data:`_MAX_TRIPLES` of them, drawn
    with a fixed seed); none for three bearings or fewer."""
    starts: list[tuple[FloatArray, FloatArray]] = []
    if len(beacons) > 3:
        triples = list(itertools.combinations(range(len(beacons)), 3))
        if len(triples) > _MAX_TRIPLES:
            # a fixed seed: the same bearings always get the same triples, hence the same fix
            picks = np.random.default_rng(0).choice(len(triples), _MAX_TRIPLES, replace=False)
            triples = [triples[k] for k in picks]
        for triple in triples:
            rows = list(triple)
            starts += pinhole_starts(beacons[rows], bearings[rows])
    return starts


def _wide_triple_starts(beacons: FloatArray, bearings: FloatArray) -> list[tuple[FloatArray, FloatArray]]:
    """The AP3P solutions of the :data:`_WIDE_TRIPLES` triples of bearings that span the most solid
    angle (the largest ``|det [u_a u_b u_c]|``): the best-conditioned three-point problems."""
    triples = np.array(list(itertools.combinations(range(len(beacons)), 3)))
    volumes = np.abs(np.linalg.det(bearings[triples]))
    starts: list[tuple[FloatArray, FloatArray]] = []
    for triple in triples[np.argsort(-volumes, kind="stable")[:_WIDE_TRIPLES]]:
        starts += pinhole_starts(beacons[triple], bearings[triple])
    return starts


@dataclass(frozen=True)
class Choice:
    """The candidate chosen for one epoch, the distinct others that explain it as well, and whether
    the chosen one is outside the bounds (no candidate inside was acceptable)."""

    index: int
    alternatives: tuple[FloatArray, ...]
    outside: bool


def _inside(positions: FloatArray, bounds: Bounds | None, beacons: FloatArray) -> NDArray[np.bool_]:
    """Candidates inside ``bounds`` (default: not above the lowest beacon)."""
    if bounds is None:
        # the mirror image of a pose in the beacon plane fits too: a receiver is below its beacons
        return np.asarray(positions[:, 2] <= beacons[:, 2].min() + 1e-9)
    low, high = np.array(bounds[:3]), np.array(bounds[3:])
    # 1e-9: a solution on a face of the box, up to round-off, is inside
    return np.asarray(np.all((positions >= low - 1e-9) & (positions <= high + 1e-9), axis=1))


def choose(
    positions: FloatArray,
    costs: FloatArray,
    acceptable: NDArray[np.bool_],
    valid: NDArray[np.bool_],
    bounds: Bounds | None,
    beacons: FloatArray,
    prior_m: FloatArray | None,
) -> Choice:
    """Pick among refined candidates of one epoch.

    Candidates inside ``bounds`` (default: not above the lowest beacon) that pass the consistency
    test (``acceptable``) compete: the one nearest ``prior_m`` if given, else the one of lowest cost.
    Distinct acceptable candidates left over are the alternatives that make the fix ambiguous.
    Without an acceptable candidate inside, the first non-empty of: acceptable ones outside (flagged
    ``outside``), valid ones inside, valid ones, by lowest cost. (ADOA's mirror image in the beacon
    plane matches every angle difference but no rotation: it is valid, not acceptable.)
    """
    inside = _inside(positions, bounds, beacons)
    pool = np.flatnonzero(acceptable & inside & valid)
    if not len(pool):
        for usable in (acceptable & valid, valid & inside, valid):
            rows = np.flatnonzero(usable)
            if len(rows):
                best = int(rows[np.argmin(costs[rows])])
                return Choice(best, (), not bool(inside[best]))
        return Choice(0, (), False)  # nothing valid: any row will do, its ``valid`` False says there is no fix
    if prior_m is not None:
        best = int(pool[np.argmin(np.linalg.norm(positions[pool] - prior_m, axis=1))])
    else:
        best = int(pool[np.argmin(costs[pool])])
    others: list[FloatArray] = []
    for index in pool[np.argsort(costs[pool])]:  # by cost: the best-fitting alternatives first
        candidate = positions[index]
        # against the chosen one too, so that neither it nor a copy of it counts as an alternative
        if all(np.linalg.norm(candidate - kept) > DISTINCT_M for kept in [positions[best], *others]):
            others.append(candidate.copy())
    return Choice(best, tuple(others), False)


@dataclass
class _Candidates:
    """Refined candidates of several epochs, row by row."""

    owner: NDArray[np.intp]
    positions: FloatArray
    rotations: FloatArray
    iterations: NDArray[np.int64]
    converged: NDArray[np.bool_]
    valid: NDArray[np.bool_]
    costs: FloatArray
    acceptable: NDArray[np.bool_]
    assessment: _kernels.Assessment
    """Each candidate's verdict, neither ambiguous nor out of bounds."""


def _refine(
    problem: Problem,
    starts: list[tuple[int, FloatArray, FloatArray]],
    kind: _kernels.Refinement,
    max_iterations: int,
    tolerance: float,
) -> _Candidates:
    """Refine every start (epoch, position, rotation) in one compiled batch and test each result."""
    n = problem.weights.shape[1]
    owner = np.array([epoch for epoch, _, _ in starts], dtype=np.intp)
    measured = np.ascontiguousarray(problem.measured[owner])
    weights = np.ascontiguousarray(problem.weights[owner])
    pairs = None
    if kind is _kernels.Refinement.ADOA:  # the angle differences of every pair of bearings
        pairs = _pairs(n)
    found = refine_epochs(
        kind,
        problem.beacons,
        measured,
        weights,
        start_positions=np.array([position for _, position, _ in starts]),
        start_rotations=np.array([rotation for _, _, rotation in starts]),
        max_iterations=max_iterations,
        tolerance=tolerance,
        pairs=pairs,
        assess=True,  # not ambiguous, not outside: here the status only says converged and consistent
    )
    assert found.assessment is not None
    return _Candidates(
        owner,
        found.positions,
        found.rotations,
        found.iterations,
        found.converged,
        found.valid,
        found.costs,
        found.assessment.status == FixStatus.OK.code,
        found.assessment,
    )


@lru_cache(maxsize=64)
def _pairs(n: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Each unordered pair of ``n`` bearings once, as two index arrays (shared: not to be written; left
    writeable all the same, since numba compiles read-only arrays as another type)."""
    first, second = (np.ascontiguousarray(rows, dtype=np.int64) for rows in np.triu_indices(n, k=1))
    return first, second


def _merge(a: _Candidates, b: _Candidates) -> _Candidates:
    verdicts = _kernels.Assessment(*(np.concatenate([x, y]) for x, y in zip(a.assessment, b.assessment, strict=True)))
    arrays = {
        name: np.concatenate([getattr(a, name), getattr(b, name)])
        for name in _Candidates.__dataclass_fields__
        if name != "assessment"
    }
    return _Candidates(**arrays, assessment=verdicts)


@dataclass(frozen=True)
class MultiStartCore:
    """The core of the orientation-free methods: a multi-start local search.

    Without the orientation the bearings fix a pose only up to a few discrete solutions, so one local
    solver from one start is not enough. Per epoch: starts from the PnP solvers
    (:func:`pinhole_starts`), all of them refined in one compiled batch by ``kind``; for the epochs
    no acceptable solution inside the bounds came from, more starts (:func:`_more_starts`), refined
    likewise; then :func:`choose` among the refined candidates, the others that fit as well becoming
    alternatives.

    Attributes
    ----------
    kind : Refinement
        ``POSE`` (Levenberg-Marquardt on the 6-DoF bearing residuals) or ``ADOA`` (Levenberg-Marquardt
        on the angle differences, then the rotation by Wahba's problem).
    bounds : Bounds or None
        The box the receiver is in (:func:`check_bounds`); default: not above the lowest beacon.
    prior_m : ndarray, shape (3,), or None
        Where the receiver probably is [m]; chooses among candidates that fit.
    max_iterations, tolerance
        Of the local solver.
    second_round : bool
        Whether epochs the PnP starts leave without an acceptable solution get more starts.

    Notes
    -----
    Both kinds refine by Levenberg-Marquardt [1]_, [2]_; ``ADOA`` then takes the rotation that solves
    Wahba's problem [3]_ at the position found.

    References
    ----------
    .. [1] K. Levenberg, "A method for the solution of certain non-linear problems in least squares,"
       *Q. Appl. Math.*, vol. 2, no. 2, pp. 164-168, 1944. https://doi.org/10.1090/qam/10666
    .. [2] D. W. Marquardt, "An algorithm for least-squares estimation of nonlinear parameters,"
       *J. Soc. Ind. Appl. Math.*, vol. 11, no. 2, pp. 431-441, 1963. https://doi.org/10.1137/0111030
    .. [3] G. Wahba, "A least squares estimate of satellite attitude," *SIAM Rev.*, vol. 7, no. 3, p. 409,
       1965. https://doi.org/10.1137/1007077
    """

    kind: _kernels.Refinement
    bounds: Bounds | None
    prior_m: FloatArray | None
    max_iterations: int
    tolerance: float
    second_round: bool = True
    needs_orientation: ClassVar[bool] = False
    minimal_size: ClassVar[int] = PNP_HYPOTHESIS_SIZE

    def first_round(self) -> MultiStartCore:
        """The same core without the second round of starts (:func:`_more_starts`): what a blunder
        search refits with, since the second round cannot mend a blunder and costs milliseconds."""
        return self._first_round

    @cached_property
    def _first_round(self) -> MultiStartCore:
        if not self.second_round:
            return self
        # the constructor, not dataclasses.replace, which costs more than a fix
        return MultiStartCore(self.kind, self.bounds, self.prior_m, self.max_iterations, self.tolerance, False)

    def hypotheses(self, problem: Problem, subsets: NDArray[np.intp]) -> tuple[FloatArray, FloatArray]:
        """:func:`pnp_hypotheses`."""
        return pnp_hypotheses(problem, subsets)

    @classmethod
    def checked(
        cls,
        kind: _kernels.Refinement,
        bounds: Bounds | None,
        prior_m: ArrayLike | None,
        max_iterations: int,
        tolerance: float,
    ) -> MultiStartCore:
        """A core from user options: bounds checked, the prior as a vector."""
        prior = None if prior_m is None else as_vectors(prior_m, "prior position")
        return cls(kind, check_bounds(bounds), prior, max_iterations, tolerance)

    def __call__(self, problem: Problem) -> Solution:
        used_masks = problem.weights > 0.0
        enough = used_masks.sum(axis=1) >= 3  # fewer cannot fix a pose: left for finish() to flag
        starts = []
        for epoch in np.flatnonzero(enough).tolist():
            beacons, bearings = problem.beacons[used_masks[epoch]], problem.measured[epoch, used_masks[epoch]]
            found = pinhole_starts(beacons, bearings)
            if 3 < len(beacons) <= _WIDE_TRIPLES_UP_TO:
                # so few bearings may fit a second pose as well: the widest triples' solutions reach it
                found += _wide_triple_starts(beacons, bearings)
            starts += [(epoch, position, rotation) for position, rotation in found]
        candidates = self._refine(problem, starts)
        satisfied = np.zeros(len(problem), dtype=bool)
        if candidates is not None:
            # an epoch with an acceptable candidate inside the bounds needs no second round of starts
            inside = _inside(candidates.positions, self.bounds, problem.beacons)
            satisfied[candidates.owner[candidates.acceptable & inside]] = True
        needy = np.flatnonzero(enough & ~satisfied) if self.second_round else np.zeros(0, dtype=np.intp)
        more = self._refine(problem, self._retry_starts(problem, needy))
        if more is not None:
            candidates = more if candidates is None else _merge(candidates, more)
        return self._choose_per_epoch(problem, candidates, satisfied)

    def _refine(self, problem: Problem, starts: list[tuple[int, FloatArray, FloatArray]]) -> _Candidates | None:
        return _refine(problem, starts, self.kind, self.max_iterations, self.tolerance) if starts else None

    def _retry_starts(self, problem: Problem, needy: NDArray[np.intp]) -> list[tuple[int, FloatArray, FloatArray]]:
        """Second-round starts for the epochs ``needy`` (:func:`_more_starts` over the bounds)."""
        if not len(needy):
            return []
        box = self.bounds if self.bounds is not None else default_search_bounds(problem.beacons)
        retry: list[tuple[int, FloatArray, FloatArray]] = []
        for epoch in needy.tolist():
            used = problem.weights[epoch] > 0.0
            extra = _more_starts(
                problem.beacons[used], problem.measured[epoch, used], problem.weights[epoch, used], box
            )
            retry += [(epoch, position, rotation) for position, rotation in extra]
        return retry

    def _choose_per_epoch(
        self, problem: Problem, candidates: _Candidates | None, satisfied: NDArray[np.bool_]
    ) -> Solution:
        """One candidate per epoch (NaN where there is none), with its alternatives."""
        count = len(problem)
        positions = np.full((count, 3), np.nan)
        rotations = np.full((count, 3, 3), np.nan)
        iterations = np.zeros(count, dtype=np.int64)
        converged = np.zeros(count, dtype=bool)
        valid = np.zeros(count, dtype=bool)
        outside = np.zeros(count, dtype=bool)
        alternatives: list[tuple[FloatArray, ...]] = [() for _ in range(count)]
        if candidates is None:
            return Solution(positions, rotations, iterations, converged, valid, tuple(alternatives), outside)
        if count == 1 and len(candidates.owner) == 1 and satisfied[0]:  # one epoch, one good start: it is the fix
            return Solution(
                candidates.positions, candidates.rotations, candidates.iterations, candidates.converged,
                candidates.valid, ((),), outside, candidates.assessment,
            )  # fmt: skip
        if len(candidates.owner) == 1:
            groups = [(int(candidates.owner[0]), np.zeros(1, dtype=np.intp))]
        else:
            # rows of each epoch, in start order: a stable sort keeps the PnP start first
            order = np.argsort(candidates.owner, kind="stable")
            epochs, first_rows = np.unique(candidates.owner[order], return_index=True)
            # splitting the sorted rows where each epoch begins leaves one group of rows per epoch
            groups = list(zip(epochs.tolist(), np.split(order, first_rows[1:]), strict=True))
        chosen = np.full(count, -1)
        for epoch, rows in groups:
            if len(rows) == 1 and satisfied[epoch]:  # one start, acceptable and inside: nothing to choose
                choice = Choice(0, (), False)
            else:
                choice = choose(
                    candidates.positions[rows], candidates.costs[rows], candidates.acceptable[rows],
                    candidates.valid[rows], self.bounds, problem.beacons, self.prior_m,
                )  # fmt: skip
            row = rows[choice.index]
            positions[epoch], rotations[epoch] = candidates.positions[row], candidates.rotations[row]
            iterations[epoch], converged[epoch] = candidates.iterations[row], candidates.converged[row]
            valid[epoch], outside[epoch] = candidates.valid[row], choice.outside
            alternatives[epoch] = choice.alternatives
            chosen[epoch] = row
        verdict = None
        if np.all(chosen >= 0) and not outside.any() and not any(alternatives):
            # neither ambiguous nor outside anywhere: the candidates' verdicts are the fixes' own
            verdict = _kernels.Assessment(*(field[chosen] for field in candidates.assessment))
        return Solution(positions, rotations, iterations, converged, valid, tuple(alternatives), outside, verdict)
