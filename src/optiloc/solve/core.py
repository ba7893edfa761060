"""What the solvers share: the problem, the verdict on a solution, and one epoch with blunder rejection.

A solver *core* maps a :class:`Problem` (``T`` epochs of body-frame bearings to the same ``n``
beacons, with weights ``1/sigma^2``, 0 for a bearing left out) to a :class:`Solution`.
:func:`finish` turns a solution into a :class:`FixBatch` with status, covariance, DOP and residuals;
:func:`solve_epoch` runs a core on one :class:`Bearings` and rejects blunders.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator
from dataclasses import dataclass, replace
from functools import cache, lru_cache
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation
from scipy.special import chdtri

from optiloc._validate import angular_sigmas, kernel_array
from optiloc.beacons import BeaconMap
from optiloc.bearings import Bearings
from optiloc.errors import InputError
from optiloc.geometry import as_vectors, unit_vectors
from optiloc.solve import _kernels
from optiloc.solve.fix import Fix, FixBatch, FixStatus, no_fix
from optiloc.solve.protection import exclusion_alternatives, integrity_table

__all__ = [
    "CONSISTENCY_ALPHA",
    "ENUMERATE_UP_TO",
    "MAX_HYPOTHESES",
    "Core",
    "Problem",
    "Solution",
    "assess_solutions",
    "chi_square_limit",
    "default_ids",
    "finish",
    "inlier_threshold",
    "problem_from_arrays",
    "refine_epochs",
    "solve_batch",
    "solve_epoch",
]

CONSISTENCY_ALPHA = 1e-3
"""False-alarm probability of the chi-square test on a fix's residuals, and of the per-bearing outlier
tests together (:func:`optiloc.solve.protection.integrity_table`)."""
MAX_HYPOTHESES = 300
"""Most subsets a blunder search tries."""
RANSAC_CONFIDENCE = 0.999
"""Probability that a blunder search tries a subset of inliers only (:func:`required_hypotheses`)."""
ENUMERATE_UP_TO = 64
"""Up to this many subsets a blunder search draws each at most once, in a fixed shuffled order."""
_CHUNK = 8
"""Hypotheses fitted and tested at once in a blunder search."""
_SUSPECT = (FixStatus.INCONSISTENT, FixStatus.NOT_CONVERGED)
"""Statuses of a first fit that may come from a blunder."""

FloatArray = NDArray[np.float64]
_LEVEL = Rotation.identity()
_STATUS_BY_CODE = np.array(list(FixStatus), dtype=object)
"""``FixStatus`` by the code the kernels write (:attr:`FixStatus.code`)."""


@dataclass(frozen=True)
class Problem:
    """``T`` epochs of bearings to the same ``n`` beacons.

    Attributes
    ----------
    beacons : ndarray, shape (n, 3)
        Beacon positions [m].
    measured : ndarray, shape (T, n, 3)
        Unit bearings in the body frame.
    weights : ndarray, shape (T, n)
        ``1 / sigma^2`` [1/rad^2]; 0 leaves a bearing out.
    rotations : ndarray, shape (T, 3, 3), or None
        Known body-to-global rotations (AOA); ``None`` when the orientation is estimated.
    """

    beacons: FloatArray
    measured: FloatArray
    weights: FloatArray
    rotations: FloatArray | None

    def __len__(self) -> int:
        return len(self.measured)

    def with_weights(self, weights: FloatArray) -> Problem:
        """The same problem with other weights, broadcast to ``(T', n)`` epochs."""
        count = len(weights)
        measured = np.broadcast_to(self.measured, (count, *self.measured.shape[1:]))
        rotations = None if self.rotations is None else np.broadcast_to(self.rotations, (count, 3, 3))
        return Problem(self.beacons, measured, weights, rotations)


@dataclass(frozen=True)
class Solution:
    """Raw output of a core for ``T`` epochs.

    ``alternatives`` lists, per epoch, other positions that explain the bearings as well
    (orientation-free methods with few beacons); they make a fix ``ambiguous``.
    """

    positions: FloatArray
    rotations: FloatArray
    iterations: NDArray[np.int64]
    converged: NDArray[np.bool_]
    valid: NDArray[np.bool_]
    alternatives: tuple[tuple[FloatArray, ...], ...] | None = None
    outside: NDArray[np.bool_] | None = None
    """Per epoch: the solution is outside the bounds given to the solver."""
    assessment: _kernels.Assessment | None = None
    """The verdict, when the core judged its solutions in the same compiled pass (neither ambiguous
    nor outside); :func:`finish` then uses it."""


class Core(Protocol):
    """A solver core: :class:`Problem` in, :class:`Solution` out, for every epoch at once."""

    @property
    def needs_orientation(self) -> bool:
        """Whether the problems it solves carry known rotations (the AOA methods)."""
        ...

    @property
    def minimal_size(self) -> int:
        """Bearings in a hypothesis of the blunder search (:meth:`hypotheses`)."""
        ...

    def __call__(self, problem: Problem) -> Solution: ...

    def first_round(self) -> Core:
        """The core without any costly second round of starts (itself if it has none): a blunder
        search is tried before that round, which a blunder defeats anyway."""
        ...

    def hypotheses(self, problem: Problem, subsets: NDArray[np.intp]) -> tuple[FloatArray, FloatArray]:
        """Poses ``(H, 3)``, ``(H, 3, 3)`` fitted to the bearings of each subset ``(S, minimal_size)`` of
        the one epoch of ``problem`` (none, one or several per subset): the blunder search's guesses."""
        ...


_NO_PAIRS = (np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64))
"""The pairs argument of the methods that have none (the loop's arguments always have the same types)."""


def refine_epochs(
    kind: _kernels.Refinement,
    beacons: FloatArray,
    measured: FloatArray,
    weights: FloatArray,
    *,
    start_positions: FloatArray | None = None,
    start_rotations: FloatArray | None = None,
    max_iterations: int,
    tolerance: float,
    refine: bool = True,
    pairs: tuple[NDArray[np.int64], NDArray[np.int64]] | None = None,
    min_polar_rad: float = 0.0,
    assess: bool = False,
) -> _kernels.Refined:
    """Run the compiled local solver ``kind`` on ``T`` epochs of body-frame bearings
    (:func:`optiloc.solve._kernels.refine_many`), and with ``assess`` judge each solution in the same
    pass (the :class:`~optiloc.solve._kernels.Assessment` of :func:`finish`, never ambiguous or out of
    bounds).

    Starts default to the origin and the identity (the AOA methods: the known rotations); every array
    is handed over contiguous and in one layout, so the loop compiles once.
    """
    count = len(measured)
    positions = np.zeros((count, 3)) if start_positions is None else kernel_array(start_positions, (count, 3))
    rotations = kernel_array(np.eye(3) if start_rotations is None else start_rotations, (count, 3, 3))
    first, second = pairs if pairs is not None else _NO_PAIRS
    found = _kernels.compiled(_kernels.refine_many, count)(
        int(kind),
        kernel_array(beacons),
        kernel_array(measured),
        kernel_array(weights),
        positions,
        rotations,
        refine,
        first,
        second,
        max_iterations,
        tolerance,
        min_polar_rad,
        assess,
        integrity_table(2 * measured.shape[1], CONSISTENCY_ALPHA),
    )
    refined: _kernels.Refined = _kernels.unpack(found[0], found[1], found[2], refined=True, assessed=assess)
    return refined


def assess_solutions(
    problem: Problem,
    positions: FloatArray,
    rotations: FloatArray,
    *,
    known: bool,
    converged: NDArray[np.bool_],
    valid: NDArray[np.bool_],
    ambiguous: NDArray[np.bool_],
    outside: NDArray[np.bool_],
) -> _kernels.Assessment:
    """Status, covariance, DOP and angle errors of ``T`` solutions of ``problem``
    (:func:`optiloc.solve._kernels.assess_many`)."""
    count = len(problem)
    packed = _kernels.compiled(_kernels.assess_many, count)(
        *(kernel_array(a) for a in (problem.beacons, problem.measured, problem.weights, positions, rotations)),
        known, converged, valid, ambiguous, outside, integrity_table(2 * problem.weights.shape[1], CONSISTENCY_ALPHA),
    )  # fmt: skip
    assessment: _kernels.Assessment = _kernels.unpack(packed[0], packed[1], packed[2], refined=False, assessed=True)
    return assessment


def problem_from_arrays(
    beacons: ArrayLike, directions: ArrayLike, sigma_rad: ArrayLike, orientation: Rotation | None, known: bool
) -> Problem:
    """Validate batch inputs: beacons ``(n, 3)``, bearings ``(T, n, 3)``, sigma scalar, ``(n,)`` or
    ``(T, n)`` (``inf`` leaves a bearing out), and one or ``T`` orientations (AOA; level if omitted)."""
    positions = as_vectors(beacons, "beacon positions")
    bearings = as_vectors(directions, "bearings")
    if positions.ndim != 2 or bearings.ndim != 3 or bearings.shape[1] != len(positions):
        raise InputError(f"bearings: expected shape (T, {len(positions)}, 3), got {bearings.shape}")
    # unit bearings (the usual input) are kept as they are: normalising them would change nothing
    unit = bearings
    with np.errstate(over="ignore"):  # a huge component overflows the check: then the bearing is normalised
        lengths = np.einsum("tni,tni->tn", bearings, bearings)
    if not (bearings.size == 0 or np.abs(lengths - 1.0).max() < 1e-12):
        unit = unit_vectors(bearings, "bearings")
    sigma = angular_sigmas(sigma_rad, bearings.shape[:2], "bearings: angular sigma [rad]")
    weights = np.ascontiguousarray(1.0 / sigma**2)
    rotations = None
    if known:
        count = len(bearings)
        if orientation is None:
            rotations = np.broadcast_to(np.eye(3), (count, 3, 3))
        else:
            matrices = np.asarray(orientation.as_matrix())
            if matrices.ndim == 3 and len(matrices) != count:
                raise InputError(f"{len(matrices)} orientations for {count} epochs")
            rotations = np.broadcast_to(matrices, (count, 3, 3))
    return Problem(positions, unit, weights, rotations)


@lru_cache(maxsize=256)
def chi_square_limit(dof: int, alpha: float = CONSISTENCY_ALPHA) -> float:
    """Upper ``1 - alpha`` quantile of the chi-square distribution (``inf`` without redundancy)."""
    # chdtri is the inverse survival function of the chi-square distribution: scipy.stats' chi2.ppf(1 - alpha)
    return math.inf if dof <= 0 else float(chdtri(dof, alpha))


def inlier_threshold(alpha: float = CONSISTENCY_ALPHA) -> float:
    """Largest normalised angle error ``angle / sigma`` of an inlier bearing (two degrees of freedom)."""
    return math.sqrt(chi_square_limit(2, alpha))


def default_ids(count: int) -> tuple[str, ...]:
    """Ids ``B1``, ``B2``... of batch problems given without names."""
    return tuple(f"B{k + 1}" for k in range(count))


def solve_batch(
    core: Core,
    beacons: ArrayLike,
    directions: ArrayLike,
    sigma_rad: ArrayLike,
    *,
    method: str,
    ids: tuple[str, ...] | None,
    orientation: Rotation | None = None,
) -> FixBatch:
    """Run a core on ``T`` epochs given as arrays (:func:`problem_from_arrays`) and :func:`finish` them
    (ids ``B1``... when none are given). No blunder rejection."""
    problem = problem_from_arrays(beacons, directions, sigma_rad, orientation, known=core.needs_orientation)
    names = ids if ids is not None else default_ids(len(problem.beacons))
    given = (orientation or _LEVEL) if core.needs_orientation else None  # the fixes keep it as given
    return finish(problem, core(problem), ids=names, method=method, orientation=given)


def finish(
    problem: Problem,
    solution: Solution,
    *,
    ids: tuple[str, ...],
    method: str,
    times_s: FloatArray | None = None,
    orientation: Rotation | None = None,
) -> FixBatch:
    """Status, covariance, DOP and residuals of a solution.

    ``orientation`` is the known one (AOA), kept as given in the fixes; without it the estimated
    rotations become ``Rotation`` objects.

    Notes
    -----
    The covariance is the Cramer-Rao bound for isotropic bearing noise at the solution:
    ``(sum_i (I - u_i u_i^T) / (sigma_i^2 R_i^2))^-1`` with a known orientation, the position block of
    the 6-DoF bound without one. DOP is the same with unit weights (isotropic convention). A fix is
    ``inconsistent`` when ``sum (angle_i / sigma_i)^2`` exceeds the chi-square quantile
    ``1 - CONSISTENCY_ALPHA`` with ``2 n - 3`` (``2 n - 6`` without the orientation) degrees of freedom,
    when one bearing's outlier statistic exceeds its limit (Baarda's data snooping, at
    ``CONSISTENCY_ALPHA / n`` each: :func:`optiloc.solve.protection.integrity_table`), or when a used
    bearing points more than 90 deg away from its beacon.
    """
    known = problem.rotations is not None
    count = len(problem)
    assessed = solution.assessment
    if assessed is None:
        ambiguous = np.zeros(count, dtype=bool)
        if solution.alternatives is not None:
            ambiguous = np.array([bool(others) for others in solution.alternatives], dtype=bool)
        outside = np.zeros(count, dtype=bool) if solution.outside is None else solution.outside
        assessed = assess_solutions(
            problem, solution.positions, solution.rotations, known=known, converged=solution.converged,
            valid=solution.valid, ambiguous=ambiguous, outside=outside,
        )  # fmt: skip
    used = problem.weights > 0.0
    status = _STATUS_BY_CODE[assessed.status]
    protection = assessed.protection
    unguarded = (status == FixStatus.OK) & (protection == math.inf)
    if unguarded.any():
        status = status.copy()  # np.where would turn the StrEnum members into plain strings
        status[unguarded] = FixStatus.UNVERIFIED
    return FixBatch(
        ids=ids,
        positions_m=assessed.positions,
        status=status,
        covariance_m2=assessed.covariance,
        dop=assessed.dop,
        residual_rms_rad=assessed.rms,
        iterations=solution.iterations.astype(np.int64),
        used=used,
        rejected=np.zeros_like(used),
        rotations=solution.rotations,
        method=method,
        times_s=np.zeros(count) if times_s is None else times_s,
        alternatives=solution.alternatives,
        orientations=orientation if orientation is not None else _as_rotations(solution.rotations),
        protection_m=protection,
    )


def _as_rotations(matrices: FloatArray) -> Rotation:
    """A batch ``Rotation`` from rotation matrices ``(T, 3, 3)`` (via quaternions: faster). Failed
    solutions (NaN) become the identity; their fixes carry no orientation anyway."""
    clean = matrices
    if not np.isfinite(matrices).all():
        finite = np.all(np.isfinite(matrices), axis=(1, 2))
        clean = np.where(finite[:, None, None], matrices, np.eye(3))
    quaternions = _kernels.quaternions(np.ascontiguousarray(clean))
    return Rotation.from_quat(quaternions[0] if len(quaternions) == 1 else quaternions)


def _subset_stream(n: int, size: int) -> Iterator[tuple[int, ...]]:
    """Subsets of ``size`` of ``n`` bearings in the order a blunder search tries them: all of them in a
    fixed shuffled order when there are few, otherwise fixed-seed random draws (the same epoch always
    gets the same verdict)."""
    rng = np.random.default_rng(0)
    if math.comb(n, size) <= ENUMERATE_UP_TO:
        every = list(itertools.combinations(range(n), size))
        for index in rng.permutation(len(every)):
            yield every[index]
        return
    while True:
        yield tuple(sorted(rng.choice(n, size, replace=False).tolist()))


def required_hypotheses(inliers: int, n: int, size: int, confidence: float = RANSAC_CONFIDENCE) -> float:
    """Hypotheses a sample consensus must try so that, with probability ``confidence``, one of them
    has only inliers, when ``inliers`` of ``n`` bearings are (subsets of ``size`` drawn at random).

    Notes
    -----
    ``log(1 - confidence) / log(1 - q)`` with ``q`` the probability that a subset holds only inliers
    (hypergeometric, exact for small ``n``), the adaptive stopping rule of RANSAC [1]_.

    References
    ----------
    .. [1] M. A. Fischler and R. C. Bolles, "Random sample consensus: a paradigm for model fitting with
       applications to image analysis and automated cartography," *Commun. ACM*, vol. 24, no. 6,
       pp. 381-395, Jun. 1981. https://doi.org/10.1145/358669.358692
    """
    clean = 1.0
    for k in range(size):
        clean *= max(inliers - k, 0) / (n - k)
    if clean >= 1.0:
        return 1.0
    if clean <= 0.0:
        return math.inf
    return math.log(1.0 - confidence) / math.log(1.0 - clean)


def _normalised_errors(problem: Problem, positions: FloatArray, rotations: FloatArray) -> FloatArray:
    """``angle / sigma`` of every bearing (used or not) under each solution ``(T, n)``."""
    # unit weights so that every bearing, also one left out, gets its angle; "orientation known"
    # skips the 6-DoF Schur complement, which the angles do not need
    everything = problem.with_weights(np.ones(problem.weights.shape))
    count = len(everything)
    yes, no = np.ones(count, dtype=bool), np.zeros(count, dtype=bool)
    angles = assess_solutions(
        everything, positions, rotations, known=True, converged=yes, valid=yes, ambiguous=no, outside=no
    ).angles
    return np.asarray(angles * np.sqrt(problem.weights))


def _consensus(core: Core, problem: Problem) -> NDArray[np.bool_] | None:
    """The largest set of bearings one hypothesis explains (RANSAC with adaptive stopping); ``None``
    when no hypothesis could be fitted."""
    full = problem.weights[0]
    used = np.flatnonzero(full > 0.0)
    n, size = len(used), core.minimal_size
    limit = inlier_threshold()
    best: NDArray[np.bool_] | None = None
    best_score = -math.inf
    tried = 0
    needed = math.inf
    stream = _subset_stream(n, size)
    while tried < min(needed, MAX_HYPOTHESES):
        chunk = list(itertools.islice(stream, min(_CHUNK, MAX_HYPOTHESES - tried)))
        if not chunk:
            break  # every subset tried
        tried += len(chunk)
        positions, rotations = core.hypotheses(problem, used[np.array(chunk)])
        if not len(positions):
            continue
        every = problem.with_weights(np.broadcast_to(full, (len(positions), len(full))))
        errors = _normalised_errors(every, positions, rotations)
        inliers = (errors < limit) & (full > 0.0)
        # most inliers first; among equals the smallest sum of squares (the second term stays below 1)
        score = inliers.sum(axis=1) - np.where(inliers, errors**2, 0.0).sum(axis=1) / (limit**2 * n + 1.0)
        top = int(np.argmax(score))
        if score[top] > best_score:
            best, best_score = inliers[top], float(score[top])
            needed = required_hypotheses(int(best.sum()), n, size)
    return best


def _search_blunders(
    core: Core, problem: Problem, keep: NDArray[np.bool_] | None, ids: tuple[str, ...], method: str
) -> FixBatch | None:
    """RANSAC: ``keep``, the largest set of bearings one hypothesis explains (:func:`_consensus`),
    refitted by ``core`` until stable; ``None`` when there is none or no consistent fit.

    Notes
    -----
    The random sample consensus of Fischler and Bolles [1]_: hypotheses from minimal subsets (the core's
    :meth:`Core.hypotheses`), each tested on every bearing, drawn until the best consensus so far makes a
    better one unlikely (:func:`required_hypotheses`, at most :data:`MAX_HYPOTHESES`); then the core
    itself refits the consensus until its inliers stop changing.

    References
    ----------
    .. [1] M. A. Fischler and R. C. Bolles, "Random sample consensus: a paradigm for model fitting with
       applications to image analysis and automated cartography," *Commun. ACM*, vol. 24, no. 6,
       pp. 381-395, Jun. 1981. https://doi.org/10.1145/358669.358692
    """
    if keep is None:
        return None
    full = problem.weights[0]
    limit = inlier_threshold()
    for _ in range(5):  # refit on the inliers until the inlier set stops changing
        single = problem.with_weights(np.where(keep, full, 0.0)[None])
        refit = finish(single, core(single), ids=ids, method=method)
        if not refit.status[0].has_position:
            return None
        assert refit.rotations is not None
        updated = (_normalised_errors(problem, refit.positions_m, refit.rotations)[0] < limit) & (full > 0.0)
        if np.array_equal(updated, keep):
            break
        keep = updated
    if refit.status[0] not in (FixStatus.OK, FixStatus.UNVERIFIED, FixStatus.AMBIGUOUS):  # out of bounds is no better
        return None
    rejected = ~keep & (full > 0.0)
    assert refit.rotations is not None
    rivals = exclusion_alternatives(
        problem.beacons, problem.measured[0], full, rejected, refit.positions_m[0], refit.rotations[0],
        known=problem.rotations is not None, false_alarm=CONSISTENCY_ALPHA,
    )  # fmt: skip
    if rivals:  # another set of bearings left out explains the epoch as well: the blunder is not pinned down
        return None
    return replace(refit, rejected=rejected[None])


def solve_epoch(
    core: Core,
    bearings: Bearings,
    beacons: BeaconMap,
    *,
    method: str,
    reject_blunders: bool,
    orientation: Rotation | None = None,
) -> Fix:
    """Run a solver core on one epoch: look the ids up, solve, and reject blunders if needed.

    Bearings whose id is not in the map cannot be used and are listed in ``unknown_ids``. With
    ``reject_blunders``, a fix that fails its tests (or does not converge) is searched for
    the largest subset of bearings one hypothesis explains (RANSAC on pairs for AOA, quadruples
    without the orientation, drawn until a better consensus is unlikely, at most
    :data:`MAX_HYPOTHESES`); the bearings outside it are rejected when the refit on it passes the tests
    and no other exclusion of as many bearings would pass them too
    (:func:`~optiloc.solve.protection.exclusion_alternatives`); otherwise the fix stays
    ``inconsistent``, nothing rejected. Finding a blunder needs one bearing more than a hypothesis: 3
    for AOA, 5 without the orientation; pinning it down, one more.

    Notes
    -----
    The blunder search is the random sample consensus (RANSAC) of Fischler and Bolles [1]_.

    References
    ----------
    .. [1] M. A. Fischler and R. C. Bolles, "Random sample consensus: a paradigm for model fitting with
       applications to image analysis and automated cartography," *Commun. ACM*, vol. 24, no. 6,
       pp. 381-395, Jun. 1981. https://doi.org/10.1145/358669.358692
    """
    orientation_known = core.needs_orientation
    rows = [beacons.row_of.get(beacon_id, -1) for beacon_id in bearings.ids]
    unknown_ids: tuple[str, ...] = ()
    if -1 in rows:
        unknown_ids = tuple(beacon_id for beacon_id, row in zip(bearings.ids, rows, strict=True) if row < 0)
        rows = [row for row in rows if row >= 0]
    needed = 2 if orientation_known else 3
    if len(rows) < needed:
        return no_fix(FixStatus.TOO_FEW_BEACONS, method, time_s=bearings.time_s, unknown_ids=unknown_ids)
    usable = (
        bearings.subset([k for k, b in enumerate(bearings.ids) if b in beacons.row_of]) if unknown_ids else bearings
    )
    rotations = None
    if orientation_known:
        matrix = np.eye(3) if orientation is None else np.asarray(orientation.as_matrix())
        if matrix.ndim != 2:
            raise InputError("one epoch takes one orientation, not a batch")
        rotations = matrix[None]
    problem = Problem(beacons.positions.take(rows, axis=0), usable.directions[None], usable.weights[None], rotations)
    times = np.array([bearings.time_s])
    given = (orientation or _LEVEL) if orientation_known else None

    def solved(with_core: Core) -> FixBatch:
        return finish(problem, with_core(problem), ids=usable.ids, method=method, times_s=times, orientation=given)

    @cache  # the hypotheses do not depend on the core's rounds: one consensus serves both searches
    def consensus() -> NDArray[np.bool_] | None:
        enough = np.count_nonzero(problem.weights[0]) >= core.minimal_size + 1
        return _consensus(core.first_round(), problem) if enough else None

    def cleaned(with_core: Core, fit: FixBatch) -> FixBatch | None:
        if fit.status[0] not in _SUSPECT:
            return None
        return _search_blunders(with_core, problem, consensus(), usable.ids, method)

    if not reject_blunders:
        result = solved(core)
    else:
        # first without the core's costly second round of starts: a blunder defeats that round, and
        # the search for one is cheaper; the round runs, with a search of its own, if that finds nothing
        first = core.first_round()
        result = solved(first)
        clean = cleaned(first, result)
        if clean is None and first is not core and result.status[0] not in (FixStatus.OK, FixStatus.AMBIGUOUS):
            result = solved(core)
            clean = cleaned(core, result)
        if clean is not None:
            result = replace(clean, times_s=times, orientations=given or clean.orientations)
    fix = result.fix(0)
    return replace(fix, unknown_ids=unknown_ids) if unknown_ids else fix
