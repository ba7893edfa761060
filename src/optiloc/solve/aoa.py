"""AOA positioning with a known receiver orientation (paper 000 section III).

``aoa`` (the default): the least-squares intersection of the lines of position, reweighted once by
``1 / R_i^2``, then maximum-likelihood Gauss-Newton on singularity-free tangent-plane residuals.
``aoa_gauss_newton``: the paper's own method, Gauss-Newton on azimuth and polar residuals with the
design matrix of eq. (5), kept by name to reproduce and compare.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from optiloc.beacons import BeaconMap
from optiloc.bearings import DEFAULT_SIGMA_RAD, Bearings
from optiloc.dop import AZIMUTH_POLAR_MIN_POLAR_RAD
from optiloc.geometry import as_vectors
from optiloc.solve import _kernels
from optiloc.solve.core import Core, Problem, Solution, problem_from_arrays, solve_batch, solve_epoch
from optiloc.solve.fix import Fix, FixBatch

__all__ = ["aoa", "aoa_batch", "aoa_gauss_newton", "aoa_gauss_newton_batch"]

FloatArray = NDArray[np.float64]


def _global(problem: Problem) -> tuple[FloatArray, FloatArray]:
    assert problem.rotations is not None  # AOA: the orientation is known
    rotations = np.ascontiguousarray(problem.rotations)
    return np.ascontiguousarray(np.einsum("tij,tnj->tni", rotations, problem.measured)), rotations


def _aoa_core(refine: bool, max_iterations: int, tolerance_m: float) -> Core:
    def core(problem: Problem) -> Solution:
        directions, rotations = _global(problem)
        positions, iterations, converged, valid = _kernels.loop("aoa", len(problem))(
            problem.beacons,
            directions,
            np.ascontiguousarray(problem.weights),
            refine,
            max_iterations,
            tolerance_m,
        )
        return Solution(positions, rotations, iterations, converged, valid)

    return core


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
    """
    problem = problem_from_arrays(beacons, directions, sigma_rad, orientation, known=True)
    return solve_batch(_aoa_core(refine, max_iterations, tolerance_m), problem, ids, "aoa")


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
        Refinement stops when a step is shorter than ``tolerance_m`` [m].

    Returns
    -------
    Fix

    Notes
    -----
    The lines of position ``b_i - t u_i`` are intersected in the least-squares sense,
    ``sum_i w_i (I - u_i u_i^T)(p - b_i) = 0``, first with ``w_i = 1/sigma_i^2``, then once more with
    ``w_i = 1 / (sigma_i^2 R_i^2)``, which turns distances from the lines into angles. Nothing is
    singular directly below a beacon, unlike the paper's azimuth (paper 000 section III.C). The
    refinement minimises ``sum_i |(e_i1 . u_i(p), e_i2 . u_i(p))|^2 / sigma_i^2`` with ``e_i1, e_i2`` a
    fixed basis perpendicular to the measured bearing.
    """
    return solve_epoch(
        _aoa_core(refine, max_iterations, tolerance_m),
        bearings,
        beacons,
        method="aoa",
        orientation=orientation,
        orientation_known=True,
        reject_blunders=reject_blunders,
    )


def _default_start(beacons: FloatArray) -> FloatArray:
    """Below the beacons' centroid by their horizontal spread ``s``, ``(0.1 s, 0.07 s)`` aside (1 m
    for a single beacon)."""
    spread = float(np.ptp(beacons[:, :2], axis=0).max()) or 1.0
    return np.asarray(beacons.mean(axis=0) + spread * np.array([0.1, 0.07, -1.0]))


def _paper_core(initial_m: FloatArray | None, max_iterations: int, tolerance_m: float) -> Core:
    def core(problem: Problem) -> Solution:
        directions, rotations = _global(problem)
        start = _default_start(problem.beacons) if initial_m is None else initial_m
        positions, iterations, converged, valid = _kernels.loop("paper", len(problem))(
            problem.beacons,
            directions,
            np.ascontiguousarray(problem.weights),
            start,
            max_iterations,
            tolerance_m,
            AZIMUTH_POLAR_MIN_POLAR_RAD,
        )
        return Solution(positions, rotations, iterations, converged, valid)

    return core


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
    """:func:`aoa_gauss_newton` for ``T`` epochs at once, in parallel (no blunder rejection)."""
    problem = problem_from_arrays(beacons, directions, sigma_rad, orientation, known=True)
    start = None if initial_m is None else as_vectors(initial_m, "initial position")
    return solve_batch(_paper_core(start, max_iterations, tolerance_m), problem, ids, "aoa-gauss-newton")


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
    Each iteration linearises eqs. (3)-(4) at the current position, forms the design matrix ``H`` of
    eq. (5) (the rows of :func:`optiloc.dop.design_matrix`, computed in the compiled kernel), and adds
    ``(H^T W H)^-1 H^T W [d phi; d theta]``
    (eq. (6), with ``W = 1/sigma^2``; the paper's equal sigmas make ``W`` drop out). Azimuth residuals
    are wrapped to [-pi, pi]. A measured azimuth within 1e-4 rad of the zenith is left out. An iterate
    directly below a beacon, or a singular system after the first step, stops the method with
    ``not_converged`` (``degenerate_geometry`` when the very first system is singular): the paper's
    largest errors are there.
    """
    start = None if initial_m is None else as_vectors(initial_m, "initial position")
    return solve_epoch(
        _paper_core(start, max_iterations, tolerance_m),
        bearings,
        beacons,
        method="aoa-gauss-newton",
        orientation=orientation,
        orientation_known=True,
        reject_blunders=reject_blunders,
    )
