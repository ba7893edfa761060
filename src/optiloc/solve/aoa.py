"""AOA positioning with a known receiver orientation (paper 000 section III).

``aoa`` (the default): the least-squares intersection of the lines of position, reweighted once by
``1 / R_i^2``, then maximum-likelihood Gauss-Newton on singularity-free tangent-plane residuals.
``aoa_gauss_newton``: the paper's own method, Gauss-Newton on azimuth and polar residuals with the
design matrix of eq. (5), kept by name to reproduce and compare.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from optiloc.beacons import BeaconMap
from optiloc.bearings import DEFAULT_SIGMA_RAD, Bearings
from optiloc.dop import AZIMUTH_POLAR_MIN_POLAR_RAD
from optiloc.geometry import as_vectors
from optiloc.solve import _kernels
from optiloc.solve.core import Problem, Solution, refine_epochs, solve_batch, solve_epoch
from optiloc.solve.fix import Fix, FixBatch

__all__ = ["KnownOrientationCore", "aoa", "aoa_batch", "aoa_gauss_newton", "aoa_gauss_newton_batch"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class KnownOrientationCore:
    """The core of both AOA methods: the compiled local solver ``kind`` on every epoch, its bearings
    turned into the global frame by the known rotations, and the verdict on each fix.

    ``start_m`` is the paper's starting position (``PAPER``; default :func:`_default_start`);
    ``refine`` adds the Gauss-Newton after the closed form (``AOA``).
    """

    kind: _kernels.Refinement
    max_iterations: int
    tolerance_m: float
    refine: bool = True
    start_m: FloatArray | None = None
    needs_orientation: ClassVar[bool] = True
    minimal_size: ClassVar[int] = 2
    """Two lines of position fix a point."""

    def first_round(self) -> KnownOrientationCore:
        """Itself: a known orientation needs no second round of starts."""
        return self

    def hypotheses(self, problem: Problem, subsets: NDArray[np.intp]) -> tuple[FloatArray, FloatArray]:
        """The closed-form intersection of each subset's lines of position (no refinement)."""
        assert problem.rotations is not None
        masks = np.zeros((len(subsets), problem.weights.shape[1]), dtype=bool)
        np.put_along_axis(masks, subsets, True, axis=1)
        guesses = problem.with_weights(np.where(masks, problem.weights[0], 0.0))
        assert guesses.rotations is not None
        found = refine_epochs(
            _kernels.Refinement.AOA, guesses.beacons, guesses.measured, guesses.weights,
            start_rotations=guesses.rotations, max_iterations=1, tolerance=0.0, refine=False,
        )  # fmt: skip
        good = found.valid & np.all(np.isfinite(found.positions), axis=1)
        return found.positions[good], found.rotations[good]

    def __call__(self, problem: Problem) -> Solution:
        assert problem.rotations is not None  # AOA: the orientation is known
        start = self.start_m
        # only the paper's method reads a start; AOA starts from its own closed form
        if start is None and self.kind is _kernels.Refinement.PAPER:
            start = _default_start(problem.beacons)
        found = refine_epochs(
            self.kind,
            problem.beacons,
            problem.measured,
            problem.weights,
            start_positions=start,
            start_rotations=problem.rotations,
            max_iterations=self.max_iterations,
            tolerance=self.tolerance_m,
            refine=self.refine,
            min_polar_rad=AZIMUTH_POLAR_MIN_POLAR_RAD,
            assess=True,  # nothing makes a known-orientation fix ambiguous: judged in the same pass
        )
        return Solution(
            found.positions, found.rotations, found.iterations, found.converged, found.valid,
            assessment=found.assessment,
        )  # fmt: skip


def aoa_batch(
    beacons: ArrayLike,
    directions: ArrayLike,
    sigma_rad: ArrayLike = DEFAULT_SIGMA_RAD,
    *,
    orientation: Rotation | None = None,
    refine: bool = True,
    max_iterations: int = 50,
    tolerance_m: float = 1e-9,
    ids: tuple[str, ...] | None = None,
) -> FixBatch:
    """:func:`aoa` for ``T`` epochs at once, in parallel (no blunder rejection).

    Parameters
    ----------
    beacons : array_like, shape (n, 3)
        Positions of the beacons the bearings point at [m].
    directions : array_like, shape (T, n, 3)
        Body-frame bearings (any non-zero length).
    sigma_rad : float or array_like, shape (n,) or (T, n)
        Angular standard deviations [rad]; ``inf`` leaves a bearing out.
    orientation : Rotation, optional
        Body-to-global rotation, one or ``T``; level when omitted.
    ids : tuple of str, optional
        Beacon ids for the fixes' ``used_ids``; ``B1``, ``B2``... by default.

    Notes
    -----
    As :func:`aoa`: optiloc's improvement on the AOA method of paper 000 [1]_ section III.

    References
    ----------
    .. [1] M. H. Bergen, F. S. Schaal, R. Klukas, J. Cheng, and J. F. Holzman, "Towards the implementation
       of a universal angle-based optical indoor positioning system," UBC Faculty Research and Publications
       (cIRcle), item 1.0396427 (journal, volume, pages, year and DOI not verified).
       https://open.library.ubc.ca/soa/cIRcle/collections/facultyresearchandpublications/52383/items/1.0396427
    """
    core = KnownOrientationCore(_kernels.Refinement.AOA, max_iterations, tolerance_m, refine=refine)
    return solve_batch(core, beacons, directions, sigma_rad, method="aoa", ids=ids, orientation=orientation)


def aoa(
    bearings: Bearings,
    beacons: BeaconMap,
    *,
    orientation: Rotation | None = None,
    refine: bool = True,
    reject_blunders: bool = True,
    max_iterations: int = 50,
    tolerance_m: float = 1e-9,
) -> Fix:
    """Position from bearings with a known orientation: closed form, then maximum likelihood.

    Parameters
    ----------
    bearings : Bearings
        Body-frame bearings to identified beacons (at least 2).
    beacons : BeaconMap
        Where the beacons are.
    orientation : Rotation, optional
        Receiver body-to-global rotation (for example from an IMU); level (identity, the paper's
        setting) when omitted.
    refine : bool
        Follow the closed form by Gauss-Newton on tangent-plane angular residuals weighted by
        ``1 / sigma^2``: the maximum-likelihood estimate for isotropic bearing noise. Without it the
        fix is the reweighted closed form.
    reject_blunders : bool
        Search for and drop misidentified bearings and reflections when the residuals fail the
        chi-square test (:func:`optiloc.solve.core.solve_epoch`).
    max_iterations, tolerance_m
        Refinement stops when the distance still to go, estimated from the last two steps (the
        iteration converges linearly), is below ``tolerance_m`` [m].

    Returns
    -------
    Fix

    Notes
    -----
    The lines of position ``b_i - t u_i`` are intersected in the least-squares sense,
    ``sum_i w_i (I - u_i u_i^T)(p - b_i) = 0``, first with ``w_i = 1/sigma_i^2``, then once more with
    ``w_i = 1 / (sigma_i^2 R_i^2)``, which turns distances from the lines into angles. Nothing is
    singular directly below a beacon, unlike the paper's azimuth (paper 000 [1]_ section III.C). The
    refinement minimises ``sum_i |(e_i1 . u_i(p), e_i2 . u_i(p))|^2 / sigma_i^2`` with ``e_i1, e_i2`` a
    fixed basis perpendicular to the measured bearing. The method is optiloc's improvement on the
    Gauss-Newton of paper 000 section III (:func:`aoa_gauss_newton`).

    References
    ----------
    .. [1] M. H. Bergen, F. S. Schaal, R. Klukas, J. Cheng, and J. F. Holzman, "Towards the implementation
       of a universal angle-based optical indoor positioning system," UBC Faculty Research and Publications
       (cIRcle), item 1.0396427 (journal, volume, pages, year and DOI not verified).
       https://open.library.ubc.ca/soa/cIRcle/collections/facultyresearchandpublications/52383/items/1.0396427
    """
    core = KnownOrientationCore(_kernels.Refinement.AOA, max_iterations, tolerance_m, refine=refine)
    return solve_epoch(core, bearings, beacons, method="aoa", orientation=orientation, reject_blunders=reject_blunders)


def _default_start(beacons: FloatArray) -> FloatArray:
    """Below the beacons' centroid by their horizontal spread ``s``, ``(0.1 s, 0.07 s)`` aside (1 m
    for a single beacon)."""
    # zero spread (a single beacon) would leave the start on the beacon itself
    spread = float(np.ptp(beacons[:, :2], axis=0).max()) or 1.0
    # the sideways offset keeps the start off the vertical of a beacon above the centroid, where the
    # azimuth is undefined and the paper's iteration stops
    return np.asarray(beacons.mean(axis=0) + spread * np.array([0.1, 0.07, -1.0]))


def _paper_core(initial_m: ArrayLike | None, max_iterations: int, tolerance_m: float) -> KnownOrientationCore:
    start = None if initial_m is None else as_vectors(initial_m, "initial position")
    return KnownOrientationCore(_kernels.Refinement.PAPER, max_iterations, tolerance_m, start_m=start)


def aoa_gauss_newton_batch(
    beacons: ArrayLike,
    directions: ArrayLike,
    sigma_rad: ArrayLike = DEFAULT_SIGMA_RAD,
    *,
    orientation: Rotation | None = None,
    initial_m: ArrayLike | None = None,
    max_iterations: int = 50,
    tolerance_m: float = 1e-6,
    ids: tuple[str, ...] | None = None,
) -> FixBatch:
    """:func:`aoa_gauss_newton` for ``T`` epochs at once, in parallel (no blunder rejection).

    Notes
    -----
    Paper 000 [1]_ eqs. (3)-(6), as :func:`aoa_gauss_newton`.

    References
    ----------
    .. [1] M. H. Bergen, F. S. Schaal, R. Klukas, J. Cheng, and J. F. Holzman, "Towards the implementation
       of a universal angle-based optical indoor positioning system," UBC Faculty Research and Publications
       (cIRcle), item 1.0396427 (journal, volume, pages, year and DOI not verified).
       https://open.library.ubc.ca/soa/cIRcle/collections/facultyresearchandpublications/52383/items/1.0396427
    """
    core = _paper_core(initial_m, max_iterations, tolerance_m)
    method = "aoa-gauss-newton"
    return solve_batch(core, beacons, directions, sigma_rad, method=method, ids=ids, orientation=orientation)


def aoa_gauss_newton(
    bearings: Bearings,
    beacons: BeaconMap,
    *,
    orientation: Rotation | None = None,
    initial_m: ArrayLike | None = None,
    max_iterations: int = 50,
    tolerance_m: float = 1e-6,
    reject_blunders: bool = True,
) -> Fix:
    """Paper 000's AOA method: Gauss-Newton on azimuth and polar angles (eqs. (3)-(6)).

    Parameters
    ----------
    initial_m : array_like, shape (3,), optional
        Starting position [m]; default the beacons' centroid lowered by their horizontal spread ``s``
        and moved ``(0.1 s, 0.07 s)`` sideways, off any beacon above the centroid.
    max_iterations, tolerance_m
        Iterate until the correction is shorter than ``tolerance_m`` [m] or ``max_iterations``;
        the status says ``not_converged`` otherwise.

    Notes
    -----
    Each iteration linearises eqs. (3)-(4) of paper 000 [1]_ at the current position, forms the design
    matrix ``H`` of eq. (5) (the rows of :func:`optiloc.dop.design_matrix`, computed in the compiled
    kernel), and adds ``(H^T W H)^-1 H^T W [d phi; d theta]``
    (eq. (6), with ``W = 1/sigma^2``; the paper's equal sigmas make ``W`` drop out). Azimuth residuals
    are wrapped to [-pi, pi]. A measured azimuth within 1e-4 rad of the zenith is left out. An iterate
    directly below a beacon, or a singular system after the first step, stops the method with
    ``not_converged`` (``degenerate_geometry`` when the very first system is singular): the paper's
    largest errors are there.

    References
    ----------
    .. [1] M. H. Bergen, F. S. Schaal, R. Klukas, J. Cheng, and J. F. Holzman, "Towards the implementation
       of a universal angle-based optical indoor positioning system," UBC Faculty Research and Publications
       (cIRcle), item 1.0396427 (journal, volume, pages, year and DOI not verified).
       https://open.library.ubc.ca/soa/cIRcle/collections/facultyresearchandpublications/52383/items/1.0396427
    """
    core = _paper_core(initial_m, max_iterations, tolerance_m)
    return solve_epoch(
        core, bearings, beacons, method="aoa-gauss-newton", orientation=orientation, reject_blunders=reject_blunders
    )
