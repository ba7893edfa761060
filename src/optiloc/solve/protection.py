"""Integrity of a bearing fix: protection levels against one undetected blunder, and whether a
blunder that was rejected could have been another bearing.

The chi-square test of :func:`optiloc.solve.core.finish` detects a blunder only when it is large
enough against the redundancy; a smaller one passes and moves the fix. GNSS integrity monitoring
(RAIM) bounds that move: for each bearing, the largest position error per unit of test statistic a
fault on that bearing alone can cause (its *slope*), times the fault size that the test detects
with probability ``1 - p_md``. Everything is linearised at the solution, on the whitened
tangent-plane residuals that the solvers minimise.
"""

from __future__ import annotations

import itertools
import math
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.special import chdtri, chndtrinc

from optiloc._validate import kernel_array
from optiloc.solve import _kernels

__all__ = ["MISSED_DETECTION", "exclusion_alternatives", "fault_detectable", "fault_noncentrality", "integrity_table"]

FloatArray = NDArray[np.float64]

MISSED_DETECTION = 1e-3
"""Missed-detection probability ``p_md`` of the protection levels: an undetected blunder moves a fix
beyond its protection level with at most about this probability (plus the noise's own ``p_md``)."""


@lru_cache(maxsize=512)
def fault_noncentrality(dof: int, false_alarm: float, missed_detection: float) -> float:
    """Noncentrality ``lambda`` of the chi-square statistic (``dof`` degrees of freedom) that the
    test at false-alarm probability ``false_alarm`` misses with probability ``missed_detection``;
    ``inf`` without redundancy."""
    if dof <= 0:
        return math.inf
    limit = float(chdtri(dof, false_alarm))
    return float(chndtrinc(limit, dof, missed_detection))


@lru_cache(maxsize=64)
def integrity_table(largest_dof: int, false_alarm: float, missed_detection: float = MISSED_DETECTION) -> FloatArray:
    """What the compiled verdict tests a fix with, for ``k = 0 .. largest_dof`` degrees of freedom:
    row 0 the chi-square limit at ``false_alarm`` (``inf`` for ``k = 0``), row 1 the protection
    level's bias factor ``sqrt(lambda_k)`` (:func:`fault_noncentrality`), row 2 (every column) its
    noise factor ``sqrt(chi2_3^-1(1 - p_md))``, row 3 the limit of the per-bearing outlier statistic
    for ``k`` bearings, ``chi2_2^-1(1 - false_alarm / k)``. Shared and cached: not to be written.

    Notes
    -----
    The protection level (:func:`optiloc.solve._kernels.protection_level`) is RAIM's slope method [1]_
    for faults of two components (a bearing's two tangent angles). With ``J`` the whitened Jacobian of
    the tangent-plane residuals at the fix, ``G_i = (J^T J)^-1 J_i^T`` and ``M_i = I - J_i G_i`` (the
    share of a fault on bearing ``i`` left in the residuals), a fault ``f`` moves the position by
    ``K_i f`` (``K_i`` the position rows of ``G_i``) and gives the chi-square statistic the
    noncentrality ``f^T M_i f``. The worst position error per unit noncentrality is ``slope_i^2``, the
    largest eigenvalue of ``M_i^-1 K_i^T K_i``; the test misses a fault of noncentrality ``lambda``
    with probability ``p_md``, so the protection level is
    ``max_i slope_i sqrt(lambda) + sqrt(chi2_3^-1(1 - p_md)) sigma_max``: the largest bias an
    undetected fault leaves, plus the noise along the covariance's worst axis. It is infinite when a
    fault on some bearing would not show at all (``det M_i`` about 0: too little redundancy).

    Beside the chi-square test of all residuals, which spreads a blunder's two components over every
    degree of freedom, each bearing is tested on its own: Baarda's data snooping [2]_ for a fault of
    two components, ``w_i = e_i^T M_i^-1 e_i`` with ``e`` the residuals projected off the solution's
    tangent space, chi-square with 2 degrees of freedom when bearing ``i`` is good. Its false-alarm
    probability ``false_alarm / n`` (Bonferroni over the ``n`` bearings) keeps the two tests together
    at most ``2 false_alarm``. The protection level assumes the chi-square test alone: the second test
    only detects more.

    References
    ----------
    .. [1] R. G. Brown and G. Y. Chin, "GPS RAIM: calculation of threshold and protection radius using
       chi-square methods - a geometric approach," in *Global Positioning System: Papers published in
       Navigation*, vol. V, The Institute of Navigation, 1998, pp. 155-178.
    .. [2] W. Baarda, *A testing procedure for use in geodetic networks*, Netherlands Geodetic
       Commission, Publications on Geodesy, New Series, vol. 2, no. 5, 1968.
    """
    table = np.empty((4, largest_dof + 1))
    for k in range(largest_dof + 1):
        table[0, k] = math.inf if k == 0 else float(chdtri(k, false_alarm))
        table[1, k] = math.sqrt(fault_noncentrality(k, false_alarm, missed_detection))
        table[3, k] = math.inf if k == 0 else float(chdtri(2, false_alarm / k))
    table[2] = math.sqrt(float(chdtri(3, missed_detection)))
    return table


def exclusion_alternatives(
    beacons: FloatArray,
    measured: FloatArray,
    weights: FloatArray,
    rejected: NDArray[np.bool_],
    position: FloatArray,
    rotation: FloatArray,
    *,
    known: bool,
    false_alarm: float,
) -> int:
    """How many other sets of bearings than ``rejected``, of its size, explain one epoch as well when
    left out: 0 when the exclusion is the only one that passes the chi-square test.

    Parameters
    ----------
    beacons, measured, weights
        One epoch: ``(n, 3)`` [m], ``(n, 3)`` unit body-frame bearings, ``(n,)`` [1/rad^2] over the
        used and the rejected bearings (0: not in the epoch).
    rejected : ndarray of bool, shape (n,)
        The bearings the blunder search left out (one or two; more are not checked: 0).
    position, rotation
        The fix without them [m], body-to-global.
    known : bool
        Whether the orientation is known.
    false_alarm : float
        Of the chi-square test.

    Notes
    -----
    Linearised at the fix, with every bearing in: for a set ``F`` of ``k`` bearings, the statistic of
    the fit that leaves ``F`` out is ``r^T S r - (E_F^T S r)^T (E_F^T S E_F)^-1 (E_F^T S r)``, with ``S``
    the residual projector and ``E_F`` the columns of ``F``'s tangent angles: Baarda's data snooping
    [1]_ for a fault of ``2 k`` components.

    References
    ----------
    .. [1] W. Baarda, *A testing procedure for use in geodetic networks*, Netherlands Geodetic
       Commission, Publications on Geodesy, New Series, vol. 2, no. 5, 1968.
    """
    candidates = np.flatnonzero(weights > 0.0)
    size = int(rejected.sum())
    dof = 2 * (len(candidates) - size) - (3 if known else 6)
    if size == 0 or size > 2 or dof <= 0:
        return 0
    residuals, rows = _kernels.whitened_rows(
        *map(kernel_array, (beacons, measured, weights, position, rotation)), known
    )
    r = residuals.reshape(-1)
    jacobian = rows.reshape(len(r), -1)
    try:
        projector = np.eye(len(r)) - jacobian @ np.linalg.solve(jacobian.T @ jacobian, jacobian.T)
    except np.linalg.LinAlgError:
        return 0
    projected = projector @ r
    total = float(r @ projected)
    limit = float(chdtri(dof, false_alarm))
    own = tuple(np.flatnonzero(rejected).tolist())
    passing = 0
    for subset in itertools.combinations(candidates.tolist(), size):
        if subset == own:
            continue
        columns = np.array([c for i in subset for c in (2 * i, 2 * i + 1)])
        part = projected[columns]
        try:
            explained = float(part @ np.linalg.solve(projector[np.ix_(columns, columns)], part))
        except np.linalg.LinAlgError:
            continue  # a fault there would not show: it cannot explain the blunder either
        passing += total - explained <= limit
    return passing


def fault_detectable(
    beacons: FloatArray,
    faulty: FloatArray,
    weights: FloatArray,
    position: FloatArray,
    rotation: FloatArray,
    *,
    known: bool,
    false_alarm: float,
    missed_detection: float = MISSED_DETECTION,
) -> bool:
    """Whether the verdict's tests (:func:`integrity_table`) detect the faults of one epoch with
    probability at least ``1 - missed_detection``: the blunder exceeds its minimal detectable bias.

    Parameters
    ----------
    beacons, weights
        ``(n, 3)`` [m] and ``(n,)`` [1/rad^2] (0: not in the epoch).
    faulty : ndarray, shape (n, 3)
        Noise-free unit body-frame bearings at the true pose, the faulty ones replaced by what the
        fault makes of them.
    position, rotation
        The true pose [m], body-to-global.
    known, false_alarm
        Whether the orientation is known; the tests' false-alarm probability.

    Notes
    -----
    Linearised at the truth, the whitened fault ``f`` (the tangent-plane residuals of ``faulty``)
    gives the chi-square statistic the noncentrality ``f^T M f`` and bearing ``i``'s outlier statistic
    ``e_i^T M_i^-1 e_i`` with ``e = M f``: Baarda's internal reliability [1]_. Detectable when
    either reaches the noncentrality its test misses with probability ``missed_detection``
    (:func:`fault_noncentrality`).

    References
    ----------
    .. [1] W. Baarda, *A testing procedure for use in geodetic networks*, Netherlands Geodetic
       Commission, Publications on Geodesy, New Series, vol. 2, no. 5, 1968.
    """
    used = np.flatnonzero(weights > 0.0)
    residuals, rows = _kernels.whitened_rows(*map(kernel_array, (beacons, faulty, weights, position, rotation)), known)
    fault = residuals[used].reshape(-1)
    jacobian = rows[used].reshape(len(fault), -1)
    dof = len(fault) - jacobian.shape[1]
    if dof <= 0:
        return False
    try:
        projector = np.eye(len(fault)) - jacobian @ np.linalg.solve(jacobian.T @ jacobian, jacobian.T)
    except np.linalg.LinAlgError:
        return False
    left = projector @ fault
    if float(fault @ left) >= fault_noncentrality(dof, false_alarm, missed_detection):
        return True
    needed = fault_noncentrality(2, false_alarm / len(used), missed_detection)
    for k in range(len(used)):
        block = slice(2 * k, 2 * k + 2)
        try:
            if float(left[block] @ np.linalg.solve(projector[block, block], left[block])) >= needed:
                return True
        except np.linalg.LinAlgError:
            continue  # a fault there would not show
    return False
