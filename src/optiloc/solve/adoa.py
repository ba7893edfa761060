"""ADOA positioning: the angles between pairs of bearings, which no receiver orientation changes
(paper 000 section IV).

``adoa_grid`` is the paper's method: an exhaustive search of a bounded region with a spatial step.
``adoa`` solves the same objective fast: starts from OpenCV's PnP solvers (or a coarse search), then
Levenberg-Marquardt on the angle differences of all pairs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optiloc._validate import MAX_GRID_POINTS, kernel_array
from optiloc.beacons import BeaconMap
from optiloc.bearings import DEFAULT_SIGMA_RAD, Bearings
from optiloc.errors import InputError
from optiloc.solve import _kernels
from optiloc.solve.core import Problem, Solution, solve_batch, solve_epoch
from optiloc.solve.fix import Fix, FixBatch
from optiloc.solve.multistart import (
    PNP_HYPOTHESIS_SIZE,
    Bounds,
    MultiStartCore,
    check_bounds,
    default_search_bounds,
    grid_costs,
    pair_angles,
    pair_weights,
    pnp_hypotheses,
    search_grid,
)

FloatArray = NDArray[np.float64]

__all__ = ["GridCore", "adoa", "adoa_batch", "adoa_grid", "adoa_grid_batch"]


def adoa(
    bearings: Bearings,
    beacons: BeaconMap,
    *,
    bounds: Bounds | None = None,
    prior_m: ArrayLike | None = None,
    reject_blunders: bool = True,
    max_iterations: int = 100,
    tolerance_m: float = 1e-9,
) -> Fix:
    """Position from the angle differences of arrival; the receiver orientation is not needed.

    Parameters as for :func:`optiloc.solve.pose`. The fix's orientation is the rotation that best
    aligns the bearings with the directions from the position found (Wahba's problem); its
    covariance is the position block of the 6-DoF Cramer-Rao bound.

    Notes
    -----
    Paper 000 [1]_ eq. (8): ``gamma_mn = arccos(r_m . r_n / (|r_m| |r_n|))``. Eq. (9) writes
    ``cos(gamma)`` of two measured bearings as ``1 - |u_m - u_n|^2 / 2`` in spherical coordinates; its
    last term should read ``(cos theta'_m - cos theta'_n)^2`` (the text has ``phi``). Here the angle
    comes from the unit bearings directly. The objective ``sum_pairs w (gamma_measured - gamma(p))^2``,
    with ``w = 1 / (sigma_m^2 + sigma_n^2)``, is the one the paper's exhaustive search minimises.
    Levenberg-Marquardt [2]_, [3]_ minimises it here; the orientation is then the solution of Wahba's
    problem [4]_.

    References
    ----------
    .. [1] M. H. Bergen, F. S. Schaal, R. Klukas, J. Cheng, and J. F. Holzman, "Towards the implementation
       of a universal angle-based optical indoor positioning system," UBC Faculty Research and Publications
       (cIRcle), item 1.0396427 (journal, volume, pages, year and DOI not verified).
       https://open.library.ubc.ca/soa/cIRcle/collections/facultyresearchandpublications/52383/items/1.0396427
    .. [2] K. Levenberg, "A method for the solution of certain non-linear problems in least squares,"
       *Q. Appl. Math.*, vol. 2, no. 2, pp. 164-168, 1944. https://doi.org/10.1090/qam/10666
    .. [3] D. W. Marquardt, "An algorithm for least-squares estimation of nonlinear parameters,"
       *J. Soc. Ind. Appl. Math.*, vol. 11, no. 2, pp. 431-441, 1963. https://doi.org/10.1137/0111030
    .. [4] G. Wahba, "A least squares estimate of satellite attitude," *SIAM Rev.*, vol. 7, no. 3, p. 409,
       1965. https://doi.org/10.1137/1007077
    """
    core = MultiStartCore.checked(_kernels.Refinement.ADOA, bounds, prior_m, max_iterations, tolerance_m)
    return solve_epoch(core, bearings, beacons, method="adoa", reject_blunders=reject_blunders)


def adoa_batch(
    beacons: ArrayLike,
    directions: ArrayLike,
    sigma_rad: ArrayLike = DEFAULT_SIGMA_RAD,
    *,
    bounds: Bounds | None = None,
    prior_m: ArrayLike | None = None,
    max_iterations: int = 100,
    tolerance_m: float = 1e-9,
    ids: tuple[str, ...] | None = None,
) -> FixBatch:
    """:func:`adoa` for ``T`` epochs at once (no blunder rejection).

    Notes
    -----
    As :func:`adoa`: the angle differences of paper 000 [1]_ eqs. (8)-(9), minimised by
    Levenberg-Marquardt [2]_, [3]_, the orientation from Wahba's problem [4]_.

    References
    ----------
    .. [1] M. H. Bergen, F. S. Schaal, R. Klukas, J. Cheng, and J. F. Holzman, "Towards the implementation
       of a universal angle-based optical indoor positioning system," UBC Faculty Research and Publications
       (cIRcle), item 1.0396427 (journal, volume, pages, year and DOI not verified).
       https://open.library.ubc.ca/soa/cIRcle/collections/facultyresearchandpublications/52383/items/1.0396427
    .. [2] K. Levenberg, "A method for the solution of certain non-linear problems in least squares,"
       *Q. Appl. Math.*, vol. 2, no. 2, pp. 164-168, 1944. https://doi.org/10.1090/qam/10666
    .. [3] D. W. Marquardt, "An algorithm for least-squares estimation of nonlinear parameters,"
       *J. Soc. Ind. Appl. Math.*, vol. 11, no. 2, pp. 431-441, 1963. https://doi.org/10.1137/0111030
    .. [4] G. Wahba, "A least squares estimate of satellite attitude," *SIAM Rev.*, vol. 7, no. 3, p. 409,
       1965. https://doi.org/10.1137/1007077
    """
    core = MultiStartCore.checked(_kernels.Refinement.ADOA, bounds, prior_m, max_iterations, tolerance_m)
    return solve_batch(core, beacons, directions, sigma_rad, method="adoa", ids=ids)


@dataclass(frozen=True)
class GridCore:
    """The core of :func:`adoa_grid`: the paper's exhaustive search over ``bounds`` with ``step_m``, the
    grid's angle differences computed once for all epochs.

    Notes
    -----
    Paper 000 [1]_ section IV.A-B, eqs. (8)-(9) (:func:`adoa_grid`).

    References
    ----------
    .. [1] M. H. Bergen, F. S. Schaal, R. Klukas, J. Cheng, and J. F. Holzman, "Towards the implementation
       of a universal angle-based optical indoor positioning system," UBC Faculty Research and Publications
       (cIRcle), item 1.0396427 (journal, volume, pages, year and DOI not verified).
       https://open.library.ubc.ca/soa/cIRcle/collections/facultyresearchandpublications/52383/items/1.0396427
    """

    bounds: Bounds | None
    step_m: float
    needs_orientation: ClassVar[bool] = False
    minimal_size: ClassVar[int] = PNP_HYPOTHESIS_SIZE

    def first_round(self) -> GridCore:
        """Itself: the search has one round."""
        return self

    def hypotheses(self, problem: Problem, subsets: NDArray[np.intp]) -> tuple[FloatArray, FloatArray]:
        """:func:`~optiloc.solve.multistart.pnp_hypotheses` (the search itself is too slow to fit each)."""
        return pnp_hypotheses(problem, subsets)

    @classmethod
    def checked(cls, bounds: Bounds | None, step_m: float) -> GridCore:
        """A core from user options: bounds and step checked."""
        if not math.isfinite(step_m) or step_m <= 0.0:  # NaN would slip past ``<= 0`` alone
            raise InputError(f"grid step must be a positive number [m], got {step_m!r}")
        return cls(check_bounds(bounds), step_m)

    def __call__(self, problem: Problem) -> Solution:
        box = self.bounds if self.bounds is not None else default_search_bounds(problem.beacons)
        gx, gy, gz = search_grid(box, self.step_m)
        size = len(gx) * len(gy) * len(gz)
        # refused from the axis lengths, before the (size, 3) array of points is allocated
        if size > MAX_GRID_POINTS:
            raise InputError(
                f"the search grid has {size:.3g} points (step {self.step_m} m); use a larger step or bounds"
            )
        points = np.stack(np.meshgrid(gx, gy, gz, indexing="ij"), axis=-1).reshape(-1, 3)
        count, n = problem.weights.shape
        first, second = np.triu_indices(n, k=1)  # each unordered pair once, no bearing with itself
        measured = pair_angles(problem.measured, first, second)
        index, _ = grid_costs(
            points, problem.beacons, measured, pair_weights(problem.weights, first, second), first, second
        )
        positions = points[index]
        # angle differences say nothing of the orientation: it is the rotation aligning the bearings
        beacons, measured_body, weights = map(kernel_array, (problem.beacons, problem.measured, problem.weights))
        rotations = np.stack(
            [_kernels.wahba(beacons, measured_body[t], weights[t], positions[t]) for t in range(count)]
        )
        # a search has no iterations and cannot fail to converge; it reports no alternative positions
        ones = np.ones(count, dtype=bool)
        return Solution(
            positions, rotations, np.zeros(count, dtype=np.int64), ones, ones, tuple(() for _ in range(count))
        )


def adoa_grid(
    bearings: Bearings,
    beacons: BeaconMap,
    *,
    bounds: Bounds | None = None,
    step_m: float = 0.01,
    reject_blunders: bool = True,
) -> Fix:
    """Paper 000's ADOA method: exhaustive search for the position whose angle differences best match.

    Parameters
    ----------
    bounds : tuple, optional
        ``(x_min, y_min, z_min, x_max, y_max, z_max)`` [m], the bounded positioning region; default
        :func:`~optiloc.solve.multistart.default_search_bounds` (a box under the beacons).
    step_m : float
        Spatial step [m]; the paper uses 1 cm. The accuracy is limited by it, and the cost grows with
        its inverse cube.

    Notes
    -----
    Paper 000 [1]_ section IV.A-B: "an exhaustive search within a bounded positioning region to find
    the position whose ADOAs best match the measured ADOAs", least squares over all pairs
    (eqs. (8)-(9)). It cannot fail to converge, and it is the baseline :func:`adoa` is measured against.

    References
    ----------
    .. [1] M. H. Bergen, F. S. Schaal, R. Klukas, J. Cheng, and J. F. Holzman, "Towards the implementation
       of a universal angle-based optical indoor positioning system," UBC Faculty Research and Publications
       (cIRcle), item 1.0396427 (journal, volume, pages, year and DOI not verified).
       https://open.library.ubc.ca/soa/cIRcle/collections/facultyresearchandpublications/52383/items/1.0396427
    """
    core = GridCore.checked(bounds, step_m)
    return solve_epoch(core, bearings, beacons, method="adoa-grid", reject_blunders=reject_blunders)


def adoa_grid_batch(
    beacons: ArrayLike,
    directions: ArrayLike,
    sigma_rad: ArrayLike = DEFAULT_SIGMA_RAD,
    *,
    bounds: Bounds | None = None,
    step_m: float = 0.01,
    ids: tuple[str, ...] | None = None,
) -> FixBatch:
    """:func:`adoa_grid` for ``T`` epochs: the grid's angle differences are computed once for all.

    Notes
    -----
    Paper 000 [1]_ section IV.A-B, eqs. (8)-(9), as :func:`adoa_grid`.

    References
    ----------
    .. [1] M. H. Bergen, F. S. Schaal, R. Klukas, J. Cheng, and J. F. Holzman, "Towards the implementation
       of a universal angle-based optical indoor positioning system," UBC Faculty Research and Publications
       (cIRcle), item 1.0396427 (journal, volume, pages, year and DOI not verified).
       https://open.library.ubc.ca/soa/cIRcle/collections/facultyresearchandpublications/52383/items/1.0396427
    """
    return solve_batch(GridCore.checked(bounds, step_m), beacons, directions, sigma_rad, method="adoa-grid", ids=ids)
