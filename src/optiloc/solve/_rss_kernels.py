"""The RSS solver's compiled refinement: Levenberg-Marquardt from every start, one loop (numba).

Measured first: the same refinement vectorised in numpy over 35 starts cost about 370 us per
iteration of array-call overhead, 14-18 ms per epoch of six LEDs (40-60 iterations for the slowest
start). Here each start is a scalar loop over the LEDs. Private: :mod:`optiloc.solve.rss` checks the
inputs and builds the fixes.

Parameters per start, in this order, those that are free: ``x, y`` [m], ``z`` [m] (``height`` NaN),
the tilt ``a, b`` (``tilt`` NaN; the normal ``(a, b, 1) / |(a, b, 1)|``), the log of one common gain
(``log_gains`` NaN). The model and its gradient are :func:`optiloc.rss.model.rss_log_gradient`'s,
written out per LED.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_COMPILE = {"cache": True, "error_model": "numpy"}
_TINY_COSINE = 1e-9
_TWO_PI = 2.0 * math.pi
_MAX_TILT = 5.7
"""Largest tilt slope (80 deg): a photodiode tilted further no longer faces the ceiling."""


@njit(**_COMPILE)
def _evaluate(  # pragma: no cover - compiled
    theta: np.ndarray, leds: np.ndarray, rss: np.ndarray, weight: np.ndarray, log_gains: np.ndarray,
    orders: np.ndarray, detector_order: float, height: float, tilt: np.ndarray,
    normal: np.ndarray, rhs: np.ndarray,
) -> float:  # fmt: skip
    """The cost ``sum (w (RSS - prediction))^2`` at ``theta``; fills the normal matrix and the
    right-hand side of the whitened residuals (``weight`` = mask / sigma)."""
    size = theta.shape[0]
    free_height = math.isnan(height)
    free_tilt = math.isnan(tilt[0])
    free_scale = math.isnan(log_gains[0])
    x, y = theta[0], theta[1]
    column = 2
    z = height
    if free_height:
        z = theta[2]
        column = 3
    a, b = tilt[0], tilt[1]
    tilt_column = column
    if free_tilt:
        a, b = theta[column], theta[column + 1]
        column += 2
    scale = theta[column] if free_scale else 0.0
    length = math.sqrt(1.0 + a * a + b * b)
    nx, ny, nz = a / length, b / length, 1.0 / length
    normal[:, :] = 0.0
    rhs[:] = 0.0
    cost = 0.0
    row = np.empty(size)
    for i in range(leds.shape[0]):
        if weight[i] == 0.0:
            continue
        ox, oy, oz = x - leds[i, 0], y - leds[i, 1], z - leds[i, 2]
        d = math.sqrt(ox * ox + oy * oy + oz * oz)
        ux, uy, uz = ox / d, oy / d, oz / d
        emission = max(-uz, _TINY_COSINE)  # the LED faces down
        incidence = max(-(ux * nx + uy * ny + uz * nz), _TINY_COSINE)
        m = orders[i]
        log_value = (
            math.log((m + 1.0) / _TWO_PI) - 2.0 * math.log(d) + m * math.log(emission)
            + detector_order * math.log(incidence)
        )  # fmt: skip
        gain = scale if free_scale else log_gains[i]
        predicted = math.exp(min(max(log_value + gain, -700.0), 700.0))
        residual = (rss[i] - predicted) * weight[i]
        cost += residual * residual
        # d log(prediction) / d position: -2 u / d + m (n_L - cos(psi) u) / (d cos(psi))
        #   - k (n_R + cos(phi) u) / (d cos(phi))
        e_term, i_term = m / (d * emission), detector_order / (d * incidence)
        gx = -2.0 * ux / d + e_term * (0.0 - emission * ux) - i_term * (nx + incidence * ux)
        gy = -2.0 * uy / d + e_term * (0.0 - emission * uy) - i_term * (ny + incidence * uy)
        gz = -2.0 * uz / d + e_term * (-1.0 - emission * uz) - i_term * (nz + incidence * uz)
        factor = predicted * weight[i]
        row[0], row[1] = factor * gx, factor * gy
        if free_height:
            row[2] = factor * gz
        if free_tilt:
            tilt_factor = -detector_order / incidence / length * factor
            row[tilt_column] = tilt_factor * (ux + incidence * nx)
            row[tilt_column + 1] = tilt_factor * (uy + incidence * ny)
        if free_scale:
            row[size - 1] = factor
        for j in range(size):
            rhs[j] += row[j] * residual
            for k in range(j + 1):
                normal[j, k] += row[j] * row[k]
    for j in range(size):
        for k in range(j):
            normal[k, j] = normal[j, k]
    return cost if math.isfinite(cost) else math.inf


@njit(**_COMPILE)
def _clamp(theta: np.ndarray, z_max: float, free_height: bool, free_tilt: bool) -> None:  # pragma: no cover
    """Keep the receiver below the lowest LED and within the tilt a photodiode can have, in place."""
    column = 2
    if free_height:
        theta[2] = min(theta[2], z_max)
        column = 3
    if free_tilt:
        for j in range(column, column + 2):
            theta[j] = min(max(theta[j], -_MAX_TILT), _MAX_TILT)


@njit(**_COMPILE)
def _solve_small(system: np.ndarray, rhs: np.ndarray, out: np.ndarray) -> bool:  # pragma: no cover - compiled
    """``system out = rhs`` by Gaussian elimination with partial pivoting (``system`` overwritten);
    ``False`` when it is singular."""
    size = rhs.shape[0]
    b = rhs.copy()
    for col in range(size):
        pivot = col
        for r in range(col + 1, size):
            if abs(system[r, col]) > abs(system[pivot, col]):
                pivot = r
        if not abs(system[pivot, col]) > 0.0:
            return False
        if pivot != col:
            for k in range(size):
                system[col, k], system[pivot, k] = system[pivot, k], system[col, k]
            b[col], b[pivot] = b[pivot], b[col]
        for r in range(col + 1, size):
            f = system[r, col] / system[col, col]
            for k in range(col, size):
                system[r, k] -= f * system[col, k]
            b[r] -= f * b[col]
    for r in range(size - 1, -1, -1):
        total = b[r]
        for k in range(r + 1, size):
            total -= system[r, k] * out[k]
        out[r] = total / system[r, r]
    return True


@njit(**_COMPILE)
def refine_starts(  # pragma: no cover - compiled
    starts: np.ndarray, masks: np.ndarray, leds: np.ndarray, rss: np.ndarray, sigma: np.ndarray,
    log_gains: np.ndarray, orders: np.ndarray, detector_order: float, height: float, tilt: np.ndarray,
    z_max: float, iterations: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """Levenberg-Marquardt from every start ``(S, P)`` with its readings' mask ``(S, n)`` (0: left out).

    Returns the parameters ``(S, P)``, their costs ``(S,)``, whether each converged ``(S,)`` and the
    iterations each took ``(S,)``.
    """
    count, size = starts.shape
    free_height, free_tilt = math.isnan(height), math.isnan(tilt[0])
    theta_out = starts.copy()
    cost_out = np.empty(count)
    converged = np.zeros(count, dtype=np.bool_)
    taken = np.zeros(count, dtype=np.int64)
    normal, trial_normal = np.empty((size, size)), np.empty((size, size))
    rhs, trial_rhs = np.empty(size), np.empty(size)
    system, step, trial = np.empty((size, size)), np.empty(size), np.empty(size)
    weight = np.empty(rss.shape[0])
    for s in range(count):
        for i in range(rss.shape[0]):
            weight[i] = masks[s, i] / sigma[i]
        theta = theta_out[s]
        _clamp(theta, z_max, free_height, free_tilt)
        cost = _evaluate(theta, leds, rss, weight, log_gains, orders, detector_order, height, tilt, normal, rhs)
        damping = 1e-3
        for _ in range(iterations):
            taken[s] += 1
            for j in range(size):
                for k in range(size):
                    system[j, k] = normal[j, k]
                system[j, j] += damping * normal[j, j] + 1e-12 * (1.0 + damping)
            if not _solve_small(system, rhs, step):
                step[:] = 0.0
            for j in range(size):
                trial[j] = theta[j] + step[j]
            _clamp(trial, z_max, free_height, free_tilt)
            trial_cost = _evaluate(
                trial, leds, rss, weight, log_gains, orders, detector_order, height, tilt, trial_normal, trial_rhs
            )
            if trial_cost <= cost:
                move = math.sqrt(step[0] * step[0] + step[1] * step[1] + (step[2] * step[2] if free_height else 0.0))
                gain = cost - trial_cost
                theta[:] = trial
                normal[:, :] = trial_normal
                rhs[:] = trial_rhs
                cost = trial_cost
                damping *= 0.3
                if move < 1e-9 or gain <= 1e-10 * (1.0 + cost):
                    converged[s] = True
                    break
            else:
                damping *= 10.0
                if damping > 1e8:  # no step lowers the cost: a minimum at rounding level
                    converged[s] = True
                    break
        cost_out[s] = cost
    return theta_out, cost_out, converged, taken
