"""Compiled per-epoch solver arithmetic (numba), and parallel loops over epochs.

Measured first: with numpy, one AOA fix of 9 bearings took about 1 ms of array-call overhead, and a
batch about 50 us per fix. These kernels do the same arithmetic in loops, once per epoch, so a single
fix costs microseconds and a batch runs on all cores. Everything here is private: the public solvers
in :mod:`optiloc.solve` validate inputs, choose kernels and build :class:`~optiloc.solve.Fix` objects.

Conventions: ``m`` are measured unit bearings, ``w`` their weights ``1/sigma^2`` (0 leaves a bearing
out), ``R`` body-to-global rotation matrices, ``p`` positions [m]. The bearing residual is the
predicted body-frame direction ``R^T u_i(p)`` projected on a fixed orthonormal basis ``e_1, e_2`` of
the plane perpendicular to the measured one: ``r_ik = e_ik . R^T u_i(p)``. It vanishes when prediction
and measurement agree, equals the angular error to first order, and has no singularity at the zenith,
where the papers' azimuth is undefined.
"""

from __future__ import annotations

import math
import types
from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from optiloc.solve.fix import FixStatus

_MAX_CONDITION = 1e12
_UNDETECTABLE = 1e-9
"""A fault that leaves less than this of itself in the residuals (a pivot of its share of the
residual projector) cannot be detected."""
_COMPILE = {"cache": True, "error_model": "numpy"}
"""Options of every kernel: cached on disk, numpy's floating-point error semantics."""


@njit(**_COMPILE)
def bases(m: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """Orthonormal ``e1, e2`` perpendicular to each unit ``m_i``, as rows ``[i, 0]`` and ``[i, 1]``
    of an ``(n, 2, 3)`` array (helper axis z, or x near the z axis)."""
    out = np.empty((m.shape[0], 2, 3))
    for i in range(m.shape[0]):
        u0, u1, u2 = m[i, 0], m[i, 1], m[i, 2]
        if abs(u2) < 0.9:  # a helper axis far from u, so that the cross product below is not tiny
            h0, h1, h2 = 0.0, 0.0, 1.0
        else:
            h0, h1, h2 = 1.0, 0.0, 0.0
        a0, a1, a2 = h1 * u2 - h2 * u1, h2 * u0 - h0 * u2, h0 * u1 - h1 * u0
        norm = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        a0, a1, a2 = a0 / norm, a1 / norm, a2 / norm
        out[i, 0, 0], out[i, 0, 1], out[i, 0, 2] = a0, a1, a2
        out[i, 1, 0], out[i, 1, 1], out[i, 1, 2] = u1 * a2 - u2 * a1, u2 * a0 - u0 * a2, u0 * a1 - u1 * a0
    return out


@njit(**_COMPILE)
def virtual_camera(bearings, min_cosine):  # pragma: no cover - compiled
    """A virtual pinhole camera looking along the mean of unit ``bearings`` ``(k, 3)``: its rows
    ``(e1, e2, axis)`` (body -> camera), the bearings' normalised image points ``(k, 2)``, and whether
    every bearing is at least ``min_cosine`` in front of it (the mean does not vanish)."""
    k = bearings.shape[0]
    mean = np.zeros((1, 3))
    for i in range(k):
        for c in range(3):
            mean[0, c] += bearings[i, c]
    norm = math.sqrt(mean[0, 0] ** 2 + mean[0, 1] ** 2 + mean[0, 2] ** 2)
    virtual = np.empty((3, 3))
    image = np.empty((k, 2))
    if norm == 0.0:  # bearings that cancel out: no mean direction to point the camera along
        return virtual, image, False
    mean /= norm
    tangents = bases(mean)
    for c in range(3):
        virtual[0, c], virtual[1, c], virtual[2, c] = tangents[0, 0, c], tangents[0, 1, c], mean[0, c]
    for i in range(k):
        x = virtual[0, 0] * bearings[i, 0] + virtual[0, 1] * bearings[i, 1] + virtual[0, 2] * bearings[i, 2]
        y = virtual[1, 0] * bearings[i, 0] + virtual[1, 1] * bearings[i, 1] + virtual[1, 2] * bearings[i, 2]
        z = virtual[2, 0] * bearings[i, 0] + virtual[2, 1] * bearings[i, 1] + virtual[2, 2] * bearings[i, 2]
        # near or behind the image plane, x/z and y/z blow up or flip sign: no usable image point
        if not z >= min_cosine:
            return virtual, image, False
        image[i, 0], image[i, 1] = x / z, y / z
    return virtual, image, True


@njit(**_COMPILE)
def _inverse3(a: np.ndarray) -> tuple[np.ndarray, bool]:  # pragma: no cover - compiled
    """Inverse of a symmetric positive semi-definite 3x3 matrix by cofactors, and whether it is
    regular (``tr(A) tr(A^-1) < 1e12``, which bounds the condition number)."""
    c00 = a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]
    c01 = a[1, 2] * a[2, 0] - a[1, 0] * a[2, 2]
    c02 = a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]
    det = a[0, 0] * c00 + a[0, 1] * c01 + a[0, 2] * c02
    inverse = np.empty((3, 3))
    # written as ``not >`` so that a NaN determinant is singular too; PSD: det < 0 is round-off of 0
    if not (det > 0.0) or not math.isfinite(det):
        inverse[:] = np.nan
        return inverse, False
    inverse[0, 0] = c00 / det
    inverse[1, 0] = c01 / det
    inverse[2, 0] = c02 / det
    inverse[0, 1] = (a[0, 2] * a[2, 1] - a[0, 1] * a[2, 2]) / det
    inverse[1, 1] = (a[0, 0] * a[2, 2] - a[0, 2] * a[2, 0]) / det
    inverse[2, 1] = (a[0, 1] * a[2, 0] - a[0, 0] * a[2, 1]) / det
    inverse[0, 2] = (a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]) / det
    inverse[1, 2] = (a[0, 2] * a[1, 0] - a[0, 0] * a[1, 2]) / det
    inverse[2, 2] = (a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]) / det
    trace = a[0, 0] + a[1, 1] + a[2, 2]
    trace_inverse = inverse[0, 0] + inverse[1, 1] + inverse[2, 2]
    # tr(A) tr(A^-1) >= lambda_max / lambda_min: an upper bound of the condition number, no eigenvalues
    return inverse, trace * trace_inverse < _MAX_CONDITION


@njit(**_COMPILE)
def _factor(matrix, width, lower, floor):  # pragma: no cover - compiled
    """Cholesky factor of ``matrix[:width, :width]`` (its lower triangle is read) into
    ``lower[:width, :width]``; ``False`` as soon as a squared pivot is not above ``floor`` (NaN too)."""
    for i in range(width):
        for j in range(i + 1):
            total = matrix[i, j]
            for k in range(j):
                total -= lower[i, k] * lower[j, k]
            if i == j:
                if not total > floor:
                    return False
                lower[i, i] = math.sqrt(total)
            else:
                lower[i, j] = total / lower[j, j]
    return True


@njit(**_COMPILE)
def _cholesky(normal: np.ndarray) -> tuple[np.ndarray, bool]:  # pragma: no cover - compiled
    """Lower Cholesky factor of a small symmetric positive definite matrix (its lower triangle is
    read); ``False`` when it is not positive definite or too ill-conditioned."""
    size = normal.shape[0]
    lower = np.zeros((size, size))
    if not _factor(normal, size, lower, 1e-300):
        return lower, False
    diagonal_min, diagonal_max = np.inf, 0.0
    for i in range(size):
        diagonal_min = min(diagonal_min, lower[i, i])
        diagonal_max = max(diagonal_max, lower[i, i])
    # the pivots L_ii^2 lie between the extreme eigenvalues: their ratio is a lower bound of the condition
    return lower, (diagonal_max / diagonal_min) ** 2 <= _MAX_CONDITION


@njit(**_COMPILE)
def _solve_spd(normal: np.ndarray, gradient: np.ndarray) -> tuple[np.ndarray, bool]:  # pragma: no cover
    """``normal^-1 gradient`` for a small symmetric positive definite system (Cholesky); ``False``
    when it is not positive definite or too ill-conditioned."""
    size = normal.shape[0]
    lower, regular = _cholesky(normal)
    if not regular:
        return np.full(size, np.nan), False
    y = np.empty(size)
    for i in range(size):
        total = gradient[i]
        for k in range(i):
            total -= lower[i, k] * y[k]
        y[i] = total / lower[i, i]
    x = np.empty(size)
    for i in range(size - 1, -1, -1):
        total = y[i]
        for k in range(i + 1, size):
            total -= lower[k, i] * x[k]
        x[i] = total / lower[i, i]
    return x, True


@njit(**_COMPILE)
def _rotate_t(rotation: np.ndarray, u: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """``R^T u``: a global vector in the body frame."""
    out = np.empty(3)
    for i in range(3):
        out[i] = rotation[0, i] * u[0] + rotation[1, i] * u[1] + rotation[2, i] * u[2]
    return out


@njit(**_COMPILE)
def _matmul3(a: np.ndarray, b: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """``a @ b`` for 3x3 matrices, without a BLAS call (which costs more than the arithmetic)."""
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            out[i, j] = a[i, 0] * b[0, j] + a[i, 1] * b[1, j] + a[i, 2] * b[2, j]
    return out


@njit(**_COMPILE)
def _matvec3(a: np.ndarray, v: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """``a @ v`` for a 3x3 matrix and a 3-vector."""
    out = np.empty(3)
    for i in range(3):
        out[i] = a[i, 0] * v[0] + a[i, 1] * v[1] + a[i, 2] * v[2]
    return out


@njit(**_COMPILE)
def _exp_so3(w: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """Rotation matrix ``exp([w]x)`` (Rodrigues)."""
    angle = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    k = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    if angle < 1e-12:  # first order: sin(a)/a and (1 - cos a)/a^2 would be 0/0
        return np.eye(3) + k
    return np.eye(3) + math.sin(angle) / angle * k + (1.0 - math.cos(angle)) / (angle * angle) * _matmul3(k, k)


@njit(**_COMPILE)
def _lines_of_position(beacons, m, w):  # pragma: no cover - compiled
    """Least-squares intersection of the lines ``b_i + t m_i`` with weights ``w``:
    ``sum_i w_i (I - m_i m_i^T) (p - b_i) = 0``."""
    n00 = n01 = n02 = n11 = n12 = n22 = 0.0
    r0 = r1 = r2 = 0.0
    for i in range(beacons.shape[0]):
        weight = w[i]
        if weight <= 0.0:
            continue
        m0, m1, m2 = m[i, 0], m[i, 1], m[i, 2]
        b0, b1, b2 = beacons[i, 0], beacons[i, 1], beacons[i, 2]
        along = m0 * b0 + m1 * b1 + m2 * b2
        n00 += weight * (1.0 - m0 * m0)
        n01 -= weight * m0 * m1
        n02 -= weight * m0 * m2
        n11 += weight * (1.0 - m1 * m1)
        n12 -= weight * m1 * m2
        n22 += weight * (1.0 - m2 * m2)
        r0 += weight * (b0 - m0 * along)  # (I - m m^T) b
        r1 += weight * (b1 - m1 * along)
        r2 += weight * (b2 - m2 * along)
    normal = np.empty((3, 3))
    normal[0, 0], normal[0, 1], normal[0, 2] = n00, n01, n02
    normal[1, 0], normal[1, 1], normal[1, 2] = n01, n11, n12
    normal[2, 0], normal[2, 1], normal[2, 2] = n02, n12, n22
    inverse, regular = _inverse3(normal)
    p = np.empty(3)
    for k in range(3):
        p[k] = inverse[k, 0] * r0 + inverse[k, 1] * r1 + inverse[k, 2] * r2
    return p, regular


@njit(**_COMPILE)
def aoa_epoch(beacons, m_global, w, refine, max_iterations, tolerance):  # pragma: no cover - compiled
    """One AOA fix: lines of position, reweighted by ``1/R^2``, then Gauss-Newton on tangent residuals.

    Returns ``(position, iterations, converged, valid)``.
    """
    n = beacons.shape[0]
    p, valid = _lines_of_position(beacons, m_global, w)
    if not valid:
        return p, 0, False, False
    w2 = np.empty(n)
    for i in range(n):
        d2 = 0.0
        for k in range(3):
            d2 += (beacons[i, k] - p[k]) ** 2
        # 1/R^2 turns a distance from the line into an angle; the floor guards a first fix on a beacon
        w2[i] = w[i] / max(d2, 1e-300)
    p, valid = _lines_of_position(beacons, m_global, w2)
    if not valid:
        return p, 0, False, False
    if not refine:
        return p, 0, True, True
    tangents = bases(m_global)
    p0, p1, p2 = p[0], p[1], p[2]
    # one pass over the bearings gives the cost and the normal equations at a point: a step is tried
    # and, when accepted, the same pass has already linearised the next iteration
    terms = _aoa_terms(beacons, w, tangents, p0, p1, p2)
    previous = 0.0
    for iteration in range(1, max_iterations + 1):
        cost, n00, n01, n02, n11, n12, n22, g0, g1, g2 = terms
        s0, s1, s2, ok = _solve3(n00, n01, n02, n11, n12, n22, -g0, -g1, -g2)
        if not ok:
            p[0], p[1], p[2] = p0, p1, p2
            return p, iteration, False, False
        # backtracking: a Gauss-Newton step that raises the cost (large residuals, a blunder) is halved
        full = True
        for _halving in range(30):
            terms = _aoa_terms(beacons, w, tangents, p0 + s0, p1 + s1, p2 + s2)
            if terms[0] <= cost:
                break
            s0, s1, s2 = s0 / 2.0, s1 / 2.0, s2 / 2.0
            full = False
        else:  # no decrease: the (tiny) last step is taken anyway
            terms = _aoa_terms(beacons, w, tangents, p0 + s0, p1 + s1, p2 + s2)
        p0, p1, p2 = p0 + s0, p1 + s1, p2 + s2
        size = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
        # a halved step says nothing of the rate of convergence: judged on its own length
        if (_remaining(size, previous) if full else size) < tolerance:
            p[0], p[1], p[2] = p0, p1, p2
            return p, iteration, True, True
        previous = size if full else 0.0
    p[0], p[1], p[2] = p0, p1, p2
    return p, max_iterations, False, True


@njit(**_COMPILE)
def _remaining(size, previous):  # pragma: no cover - compiled
    """How far a linearly converging iteration still is from its limit after a step of ``size``
    that followed one of ``previous``: ``size r / (1 - r)`` with the ratio ``r = size / previous``
    (``size`` itself before a second step, ``inf`` for a ratio of 1 or more)."""
    if not previous > 0.0:
        return size
    ratio = size / previous
    return size * ratio / (1.0 - ratio) if ratio < 1.0 else math.inf


@njit(fastmath={"reassoc", "contract"}, **_COMPILE)
def _aoa_terms(beacons, w, tangents, p0, p1, p2):  # pragma: no cover - compiled
    """At ``(p0, p1, p2)``: the weighted squared tangent residuals of a known-orientation fix (global
    frame), the upper triangle of the Gauss-Newton normal matrix and the gradient, as scalars (a
    temporary array per bearing would cost more than its arithmetic)."""
    cost = 0.0
    n00 = n01 = n02 = n11 = n12 = n22 = 0.0
    g0 = g1 = g2 = 0.0
    for i in range(beacons.shape[0]):
        weight = w[i]
        if weight <= 0.0:
            continue
        d0, d1, d2 = beacons[i, 0] - p0, beacons[i, 1] - p1, beacons[i, 2] - p2
        inverse = 1.0 / math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        u0, u1, u2 = d0 * inverse, d1 * inverse, d2 * inverse
        for which in range(2):
            e0, e1, e2 = tangents[i, which, 0], tangents[i, which, 1], tangents[i, which, 2]
            residual = e0 * u0 + e1 * u1 + e2 * u2
            # d(e.u)/dp = -(e - (e.u) u) / R
            j0 = (residual * u0 - e0) * inverse
            j1 = (residual * u1 - e1) * inverse
            j2 = (residual * u2 - e2) * inverse
            cost += weight * residual * residual
            g0 += weight * j0 * residual
            g1 += weight * j1 * residual
            g2 += weight * j2 * residual
            n00 += weight * j0 * j0
            n01 += weight * j0 * j1
            n02 += weight * j0 * j2
            n11 += weight * j1 * j1
            n12 += weight * j1 * j2
            n22 += weight * j2 * j2
    return cost, n00, n01, n02, n11, n12, n22, g0, g1, g2


@njit(**_COMPILE)
def _solve3(a00, a01, a02, a11, a12, a22, b0, b1, b2):  # pragma: no cover - compiled
    """:func:`_solve_spd` for a 3x3 system given by its upper triangle, in scalars: ``(x0, x1, x2,
    ok)``."""
    nan = math.nan
    if not a00 > 1e-300:  # also catches NaN
        return nan, nan, nan, False
    l00 = math.sqrt(a00)
    l10 = a01 / l00
    l20 = a02 / l00
    t11 = a11 - l10 * l10
    if not t11 > 1e-300:
        return nan, nan, nan, False
    l11 = math.sqrt(t11)
    l21 = (a12 - l20 * l10) / l11
    t22 = a22 - l20 * l20 - l21 * l21
    if not t22 > 1e-300:
        return nan, nan, nan, False
    l22 = math.sqrt(t22)
    low, high = min(l00, l11, l22), max(l00, l11, l22)
    if (high / low) ** 2 > _MAX_CONDITION:  # as in _solve_spd: the pivots bound the condition number
        return nan, nan, nan, False
    y0 = b0 / l00
    y1 = (b1 - l10 * y0) / l11
    y2 = (b2 - l20 * y0 - l21 * y1) / l22
    x2 = y2 / l22
    x1 = (y1 - l21 * x2) / l11
    x0 = (y0 - l10 * x1 - l20 * x2) / l00
    return x0, x1, x2, True


@njit(**_COMPILE)
def _azimuth_polar(d: np.ndarray) -> tuple[float, float]:  # pragma: no cover - compiled
    rho = math.sqrt(d[0] * d[0] + d[1] * d[1])
    # polar angle from +z by atan2, accurate near 0 and pi where acos(z / |d|) is not
    return math.atan2(d[1], d[0]), math.atan2(rho, d[2])


@njit(**_COMPILE)
def paper_epoch(beacons, m_global, w, start, max_iterations, tolerance, min_polar):  # pragma: no cover - compiled
    """Paper 000's Gauss-Newton on azimuth and polar residuals (eqs. (3)-(6)) from ``start``.

    Returns ``(position, iterations, converged, valid)``: ``valid`` is ``False`` only when the very
    first system is singular; an iteration that runs away later is ``not converged``.

    Notes
    -----
    Paper 000 [1]_ eqs. (3)-(4) linearised into the rows of the design matrix of eq. (5), each step
    that of eq. (6) with the weights ``w``.

    References
    ----------
    .. [1] M. H. Bergen, F. S. Schaal, R. Klukas, J. Cheng, and J. F. Holzman, "Towards the implementation
       of a universal angle-based optical indoor positioning system," UBC Faculty Research and Publications
       (cIRcle), item 1.0396427 (journal, volume, pages, year and DOI not verified).
       https://open.library.ubc.ca/soa/cIRcle/collections/facultyresearchandpublications/52383/items/1.0396427
    """
    n = beacons.shape[0]
    measured_azimuth = np.empty(n)
    measured_polar = np.empty(n)
    for i in range(n):
        measured_azimuth[i], measured_polar[i] = _azimuth_polar(m_global[i])
    p = start.copy()
    for iteration in range(1, max_iterations + 1):
        normal = np.zeros((3, 3))
        gradient = np.zeros(3)
        for i in range(n):
            if w[i] <= 0.0:
                continue
            d = beacons[i] - p
            r2 = d[0] * d[0] + d[1] * d[1]
            if not r2 > 0.0:  # an iterate directly below a beacon: the paper's method stops
                return p, iteration, False, iteration > 1
            r = math.sqrt(r2)
            range2 = r2 + d[2] * d[2]
            azimuth, polar = _azimuth_polar(d)
            rows = np.empty((2, 3))
            deltas = np.empty(2)
            weights = np.empty(2)
            # derivatives by the receiver p, and d = b - p: signs opposite to those by d
            rows[0, 0], rows[0, 1], rows[0, 2] = d[1] / r2, -d[0] / r2, 0.0
            rows[1, 0], rows[1, 1], rows[1, 2] = (
                -d[2] * d[0] / (r * range2),
                -d[2] * d[1] / (r * range2),
                r / range2,
            )
            turn = measured_azimuth[i] - azimuth
            deltas[0] = turn - 2.0 * math.pi * round(turn / (2.0 * math.pi))  # wrapped to [-pi, pi]
            deltas[1] = measured_polar[i] - polar
            weights[0] = w[i] if measured_polar[i] > min_polar else 0.0  # no azimuth at the zenith
            weights[1] = w[i]
            for row in range(2):
                for a in range(3):
                    gradient[a] += weights[row] * rows[row, a] * deltas[row]
                    for b in range(3):
                        normal[a, b] += weights[row] * rows[row, a] * rows[row, b]
        # deltas are measured minus predicted, so eq. (6) adds +(H^T W H)^-1 H^T W delta (no minus sign)
        step, ok = _solve_spd(normal, gradient)
        if not ok:  # singular at the start: no fix; later: the iteration ran away, say so
            return p, iteration, False, iteration > 1
        p = p + step
        if math.sqrt(step[0] ** 2 + step[1] ** 2 + step[2] ** 2) < tolerance:
            return p, iteration, True, True
    return p, max_iterations, False, True


@njit(**_COMPILE)
def pose_epoch(beacons, m_body, w, p0, r0, max_iterations, tolerance):  # pragma: no cover - compiled
    """Levenberg-Marquardt on the 6-DoF pose from ``(p0, R0)``, tangent residuals in the body frame.

    The rotation is updated on the right, ``R <- R exp([w]x)``. The position is solved for in units of
    the mean range to the beacons, so that the normal matrix, its conditioning and ``tolerance`` (on
    the step: relative for the position, radians for the rotation) are scale-free. Returns
    ``(position, rotation, iterations, converged, valid, cost)``.

    Notes
    -----
    Levenberg-Marquardt [1]_, [2]_ with Marquardt's scaled damping ``lambda diag(N)`` of the normal
    matrix ``N``: ``lambda`` falls tenfold after an accepted step and rises tenfold after a rejected one.

    References
    ----------
    .. [1] K. Levenberg, "A method for the solution of certain non-linear problems in least squares,"
       *Q. Appl. Math.*, vol. 2, no. 2, pp. 164-168, 1944. https://doi.org/10.1090/qam/10666
    .. [2] D. W. Marquardt, "An algorithm for least-squares estimation of nonlinear parameters,"
       *J. Soc. Ind. Appl. Math.*, vol. 11, no. 2, pp. 431-441, 1963. https://doi.org/10.1137/0111030
    """
    n = beacons.shape[0]
    tangents = bases(m_body)
    scale = 0.0
    count = 0
    for i in range(n):
        if w[i] > 0.0:
            scale += math.sqrt(
                (beacons[i, 0] - p0[0]) ** 2 + (beacons[i, 1] - p0[1]) ** 2 + (beacons[i, 2] - p0[2]) ** 2
            )
            count += 1
    scale = scale / count if count and scale > 0.0 else 1.0  # no used bearing, or a start on the beacons
    p = p0.copy()
    rotation = r0.copy()
    damping = 1e-4
    cost = _pose_cost(beacons, w, tangents, p, rotation)
    previous = 0.0
    normal = np.empty((6, 6))
    gradient = np.empty(6)
    jacobian = np.empty(6)
    u = np.empty(3)
    v = np.empty(3)
    g = np.empty(3)
    for iteration in range(1, max_iterations + 1):
        normal[:] = 0.0
        gradient[:] = 0.0
        for i in range(n):
            if w[i] <= 0.0:
                continue
            d0, d1, d2 = beacons[i, 0] - p[0], beacons[i, 1] - p[1], beacons[i, 2] - p[2]
            distance = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            u[0], u[1], u[2] = d0 / distance, d1 / distance, d2 / distance
            for k in range(3):  # v = R^T u: the predicted bearing in the body frame
                v[k] = rotation[0, k] * u[0] + rotation[1, k] * u[1] + rotation[2, k] * u[2]
            for which in range(2):
                e = tangents[i, which]
                residual = e[0] * v[0] + e[1] * v[1] + e[2] * v[2]
                for k in range(3):  # e in the global frame
                    g[k] = rotation[k, 0] * e[0] + rotation[k, 1] * e[1] + rotation[k, 2] * e[2]
                gu = g[0] * u[0] + g[1] * u[1] + g[2] * u[2]
                for k in range(3):  # by p / scale
                    jacobian[k] = -(g[k] - gu * u[k]) * scale / distance
                # d(e . (v + v x w))/dw = e . (v x w) = w . (e x v)
                jacobian[3] = e[1] * v[2] - e[2] * v[1]
                jacobian[4] = e[2] * v[0] - e[0] * v[2]
                jacobian[5] = e[0] * v[1] - e[1] * v[0]
                for a in range(6):
                    gradient[a] += w[i] * jacobian[a] * residual
                    for b in range(a, 6):
                        normal[a, b] += w[i] * jacobian[a] * jacobian[b]
        for a in range(6):  # only the upper triangle was accumulated: mirror it
            for b in range(a):
                normal[a, b] = normal[b, a]
        improved = False
        settled = False
        attempts = 0
        for _attempt in range(10):
            attempts += 1
            damped = normal.copy()
            for a in range(6):
                damped[a, a] += damping * normal[a, a]
            step, ok = _solve_spd(damped, -gradient)
            if not ok:
                return p, rotation, iteration, False, False, cost
            trial_p = p + scale * step[:3]  # the position unknowns are p / scale
            trial_r = _matmul3(rotation, _exp_so3(step[3:]))  # on the right, as the Jacobian was taken
            trial_cost = _pose_cost(beacons, w, tangents, trial_p, trial_r)
            if trial_cost <= cost:
                settled = cost - trial_cost <= 1e-14 * cost  # a decrease at round-off level: nothing left to gain
                p, rotation, cost = trial_p, trial_r, trial_cost
                damping = max(damping * 0.1, 1e-12)  # floored: a damping that underflowed to 0 could not rise again
                improved = True
                break
            damping *= 10.0
        # the larger of the scaled position step and the turn: both must have settled
        moved = math.sqrt(step[0] ** 2 + step[1] ** 2 + step[2] ** 2)
        size = max(moved, math.sqrt(step[3] ** 2 + step[4] ** 2 + step[5] ** 2))
        # a step shortened by raised damping says nothing of the rate of convergence: judged on its own
        full = attempts == 1
        if not improved or settled or (_remaining(size, previous) if full else size) < tolerance:
            # no decrease even with heavy damping: a minimum to working precision
            return p, rotation, iteration, True, True, cost
        previous = size if full else 0.0
    return p, rotation, max_iterations, False, True, cost


@njit(**_COMPILE)
def _pose_cost(beacons, w, tangents, p, rotation):  # pragma: no cover - compiled
    """Weighted squared tangent residuals, plus 4 for a bearing predicted behind its measurement
    (the tangent components vanish at the antipode too)."""
    total = 0.0
    for i in range(beacons.shape[0]):
        if w[i] <= 0.0:
            continue
        d0, d1, d2 = beacons[i, 0] - p[0], beacons[i, 1] - p[1], beacons[i, 2] - p[2]
        distance = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        v0 = (rotation[0, 0] * d0 + rotation[1, 0] * d1 + rotation[2, 0] * d2) / distance
        v1 = (rotation[0, 1] * d0 + rotation[1, 1] * d1 + rotation[2, 1] * d2) / distance
        v2 = (rotation[0, 2] * d0 + rotation[1, 2] * d1 + rotation[2, 2] * d2) / distance
        a = tangents[i, 0, 0] * v0 + tangents[i, 0, 1] * v1 + tangents[i, 0, 2] * v2
        b = tangents[i, 1, 0] * v0 + tangents[i, 1, 1] * v1 + tangents[i, 1, 2] * v2
        # e1 x e2 of the right-handed basis is the measured bearing itself
        m0 = tangents[i, 0, 1] * tangents[i, 1, 2] - tangents[i, 0, 2] * tangents[i, 1, 1]
        m1 = tangents[i, 0, 2] * tangents[i, 1, 0] - tangents[i, 0, 0] * tangents[i, 1, 2]
        m2 = tangents[i, 0, 0] * tangents[i, 1, 1] - tangents[i, 0, 1] * tangents[i, 1, 0]
        behind = v0 * m0 + v1 * m1 + v2 * m2 < 0.0
        total += w[i] * (a * a + b * b + (4.0 if behind else 0.0))
    return total


@njit(**_COMPILE)
def _angle(a: np.ndarray, b: np.ndarray) -> float:  # pragma: no cover - compiled
    cx = a[1] * b[2] - a[2] * b[1]
    cy = a[2] * b[0] - a[0] * b[2]
    cz = a[0] * b[1] - a[1] * b[0]
    # atan2(|a x b|, a . b): accurate near 0 and pi, where acos is not, and needs no unit vectors
    return math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), a[0] * b[0] + a[1] * b[1] + a[2] * b[2])


@njit(**_COMPILE)
def adoa_epoch(beacons, m_body, w, first, second, p0, max_iterations, tolerance):  # pragma: no cover - compiled
    """Levenberg-Marquardt on the angle differences of all used pairs (paper 000 eq. (8)) from ``p0``.

    Pair ``(a, b)`` has weight ``1 / (sigma_a^2 + sigma_b^2)``. Returns ``(position, iterations,
    converged, valid, cost)``.

    Notes
    -----
    The angle differences of paper 000 [1]_ eq. (8), fitted by Levenberg-Marquardt [2]_, [3]_ with the
    damping of :func:`pose_epoch`.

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
    """
    pairs = first.shape[0]
    measured = np.empty(pairs)
    weights = np.empty(pairs)
    for k in range(pairs):
        a, b = first[k], second[k]
        measured[k] = _angle(m_body[a], m_body[b])
        weights[k] = 1.0 / (1.0 / w[a] + 1.0 / w[b]) if w[a] > 0.0 and w[b] > 0.0 else 0.0
    units = np.empty((beacons.shape[0], 4))  # per beacon: the unit direction from p, the inverse range
    p = p0.copy()
    damping = 1e-4
    # one pass gives the cost and the normal equations at a point: an accepted trial has already
    # linearised the next iteration
    terms = _adoa_terms(beacons, w, measured, weights, first, second, p[0], p[1], p[2], units)
    previous = 0.0
    for iteration in range(1, max_iterations + 1):
        cost, n00, n01, n02, n11, n12, n22, g0, g1, g2 = terms
        improved = False
        s0 = s1 = s2 = 0.0
        attempts = 0
        for _attempt in range(10):
            attempts += 1
            lift = 1.0 + damping  # Marquardt's damping: the diagonal scaled by 1 + lambda
            s0, s1, s2, ok = _solve3(n00 * lift, n01, n02, n11 * lift, n12, n22 * lift, -g0, -g1, -g2)
            if not ok:
                return p, iteration, False, False, cost
            trial = _adoa_terms(beacons, w, measured, weights, first, second, p[0] + s0, p[1] + s1, p[2] + s2, units)
            if trial[0] <= cost:
                p[0], p[1], p[2] = p[0] + s0, p[1] + s1, p[2] + s2
                terms = trial
                damping = max(damping * 0.1, 1e-12)
                improved = True
                break
            damping *= 10.0
        size = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
        full = attempts == 1  # as in pose_epoch: only an undamped-again step tells the rate
        if not improved or (_remaining(size, previous) if full else size) < tolerance:
            return p, iteration, True, True, terms[0]
        previous = size if full else 0.0
    return p, max_iterations, False, True, terms[0]


@njit(**_COMPILE)
def _adoa_terms(beacons, w, measured, weights, first, second, p0, p1, p2, units):  # pragma: no cover - compiled
    """At ``(p0, p1, p2)``: the weighted squared angle-difference residuals, the upper triangle of the
    Gauss-Newton normal matrix and the gradient, as scalars; ``units`` is scratch space ``(n, 4)`` for
    each beacon's unit direction and inverse range, computed once for all its pairs."""
    for i in range(beacons.shape[0]):
        if w[i] > 0.0:
            d0, d1, d2 = beacons[i, 0] - p0, beacons[i, 1] - p1, beacons[i, 2] - p2
            distance = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            inverse = 1.0 / distance
            units[i, 0], units[i, 1], units[i, 2], units[i, 3] = d0 * inverse, d1 * inverse, d2 * inverse, inverse
    cost = 0.0
    n00 = n01 = n02 = n11 = n12 = n22 = 0.0
    g0 = g1 = g2 = 0.0
    for k in range(first.shape[0]):
        weight = weights[k]
        if weight <= 0.0:
            continue
        a, b = first[k], second[k]
        a0, a1, a2, near_a = units[a, 0], units[a, 1], units[a, 2], units[a, 3]
        b0, b1, b2, near_b = units[b, 0], units[b, 1], units[b, 2], units[b, 3]
        c0, c1, c2 = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
        sine = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
        cosine = a0 * b0 + a1 * b1 + a2 * b2
        gamma = math.atan2(sine, cosine)  # accurate near 0 and pi, where acos is not
        residual = gamma - measured[k]
        cost += weight * residual * residual
        if sine < 1e-9:  # at 0 or pi the angle is not differentiable (1/sin): the pair sits this one out
            continue
        # d gamma/dp = -d(cos gamma)/dp / sin gamma, with du/dp = -(I - u u^T) / R
        scale = 1.0 / sine
        j0 = ((b0 - cosine * a0) * near_a + (a0 - cosine * b0) * near_b) * scale
        j1 = ((b1 - cosine * a1) * near_a + (a1 - cosine * b1) * near_b) * scale
        j2 = ((b2 - cosine * a2) * near_a + (a2 - cosine * b2) * near_b) * scale
        g0 += weight * j0 * residual
        g1 += weight * j1 * residual
        g2 += weight * j2 * residual
        n00 += weight * j0 * j0
        n01 += weight * j0 * j1
        n02 += weight * j0 * j2
        n11 += weight * j1 * j1
        n12 += weight * j1 * j2
        n22 += weight * j2 * j2
    return cost, n00, n01, n02, n11, n12, n22, g0, g1, g2


@njit(**_COMPILE)
def wahba(beacons, m_body, w, p):  # pragma: no cover - compiled
    """Body-to-global rotation best aligning the bearings with the directions from ``p`` (SVD).

    Notes
    -----
    Wahba's problem [1]_, ``min_R sum_i w_i |u_i - R m_i|^2``, solved by the SVD ``U S V^T`` of
    ``B = sum_i w_i u_i m_i^T``: ``R = U diag(1, 1, det(U V^T)) V^T``, a proper rotation.

    References
    ----------
    .. [1] G. Wahba, "A least squares estimate of satellite attitude," *SIAM Rev.*, vol. 7, no. 3, p. 409,
       1965. https://doi.org/10.1137/1007077
    """
    attitude = np.zeros((3, 3))
    for i in range(beacons.shape[0]):
        if w[i] <= 0.0:
            continue
        d = beacons[i] - p
        u = d / math.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2)
        for r in range(3):
            for s in range(3):
                attitude[r, s] += w[i] * u[r] * m_body[i, s]
    left, _, right = np.linalg.svd(attitude)  # ``right`` is already V^T
    fix = np.eye(3)
    fix[2, 2] = np.linalg.det(left @ right)  # -1 would make it a reflection: flip the weakest axis instead
    return left @ fix @ right


@njit(**_COMPILE)
def _add_upper(row, start, factor, q00, q01, q02, q11, q12, q22):  # pragma: no cover - compiled
    """``row[start:start + 6] += factor * (q00, q01, q02, q11, q12, q22)``, an upper triangle."""
    row[start] += factor * q00
    row[start + 1] += factor * q01
    row[start + 2] += factor * q02
    row[start + 3] += factor * q11
    row[start + 4] += factor * q12
    row[start + 5] += factor * q22


@njit(**_COMPILE)
def _symmetric3(upper):  # pragma: no cover - compiled
    """The symmetric 3x3 matrix of an upper triangle ``(a00, a01, a02, a11, a12, a22)``."""
    out = np.empty((3, 3))
    out[0, 0], out[0, 1], out[0, 2] = upper[0], upper[1], upper[2]
    out[1, 0], out[1, 1], out[1, 2] = upper[1], upper[3], upper[4]
    out[2, 0], out[2, 1], out[2, 2] = upper[2], upper[4], upper[5]
    return out


@njit(**_COMPILE)
def assess_epoch(beacons, m_body, w, p, rotation, orientation_known):  # pragma: no cover - compiled
    """Quality of one solution: angle errors, chi-square statistic, covariance, DOP.

    Returns ``(angles, statistic, rms, covariance, dop, regular)``. The covariance is the Cramer-Rao
    bound for isotropic bearing noise: ``(sum w P / R^2)^-1`` with a known orientation, the Schur
    complement ``(N_pp - N_pw N_ww^-1 N_wp)^-1`` of the 6-DoF information without one. DOP is the
    same with unit weights on the used bearings.
    """
    n = beacons.shape[0]
    angles = np.zeros(n)
    statistic = 0.0
    count = 0
    # per weighting [weighted, unit]: the upper triangles of N_pp (0-5) and N_ww (6-11), and the
    # vector k of N_pw = [k]x (12-14); the orientation blocks only without a known orientation
    sums = np.zeros((2, 15))
    v = np.empty(3)
    # with equal weights the unit-weight information is the weighted one over that weight: one sum serves
    common = 0.0
    for i in range(n):
        if w[i] > 0.0:
            common = w[i] if common == 0.0 or common == w[i] else -1.0
    weightings = 1 if common > 0.0 else 2
    for i in range(n):
        weight = w[i]
        if weight <= 0.0:
            continue
        d0, d1, d2 = beacons[i, 0] - p[0], beacons[i, 1] - p[1], beacons[i, 2] - p[2]
        distance = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        u0, u1, u2 = d0 / distance, d1 / distance, d2 / distance
        for k in range(3):  # R^T u: the predicted bearing in the body frame
            v[k] = rotation[0, k] * u0 + rotation[1, k] * u1 + rotation[2, k] * u2
        angles[i] = _angle(m_body[i], v)
        statistic += weight * angles[i] * angles[i]
        count += 1
        # the projector I - u u^T, upper triangle
        q00, q01, q02, q11, q12, q22 = 1.0 - u0 * u0, -u0 * u1, -u0 * u2, 1.0 - u1 * u1, -u1 * u2, 1.0 - u2 * u2
        inverse_square = 1.0 / (distance * distance)
        for which in range(weightings):
            scale = weight if which == 0 else 1.0
            row = sums[which]
            ranged = scale * inverse_square
            _add_upper(row, 0, ranged, q00, q01, q02, q11, q12, q22)
            if not orientation_known:
                _add_upper(row, 6, scale, q00, q01, q02, q11, q12, q22)
                # the coupling of position and rotation is the skew matrix [u]x over the range
                row[12] += scale * u0 / distance
                row[13] += scale * u1 / distance
                row[14] += scale * u2 / distance
    rms = math.sqrt(np.sum(angles * angles) / max(count, 1))
    results = np.empty((2, 3, 3))
    regular = True
    for which in range(weightings):
        block = _symmetric3(sums[which, 0:6])
        if not orientation_known:
            inverse_ww, ok = _inverse3(_symmetric3(sums[which, 6:12]))
            regular = regular and ok
            k0, k1, k2 = sums[which, 12], sums[which, 13], sums[which, 14]
            coupling = np.array([[0.0, -k2, k1], [k2, 0.0, -k0], [-k1, k0, 0.0]])
            block = block - _matmul3(_matmul3(coupling, inverse_ww), coupling.T.copy())
        inverse, ok = _inverse3(block)
        regular = regular and ok
        results[which] = inverse
    if weightings == 1:  # unit weights: the weighted covariance times the common weight
        results[1] = results[0] * common
    dop = math.sqrt(results[1, 0, 0] + results[1, 1, 1] + results[1, 2, 2]) if regular else np.nan
    return angles, statistic, rms, results[0], dop, regular


@njit(**_COMPILE)
def whitened_rows(beacons, m_body, w, p, rotation, known):  # pragma: no cover - compiled
    """Whitened tangent-plane residuals ``(n, 2)`` and their Jacobian rows ``(n, 2, 3 or 6)`` at a
    solution, for the integrity tests; zero rows for left-out bearings.

    The basis ``g_1, g_2`` is perpendicular to the predicted global direction ``u_i`` (as
    :func:`bases`); residual ``sqrt(w_i) g_k . (R m_i - u_i)``, derivative ``-sqrt(w_i) g_k / r_i`` by
    the position (``r_i`` the range) and ``sqrt(w_i) (g_k x u_i)`` by a rotation vector perturbing
    ``R`` on the left.
    """
    n = beacons.shape[0]
    residuals = np.zeros((n, 2))
    rows = np.zeros((n, 2, 3 if known else 6))
    for i in range(n):
        if w[i] <= 0.0:
            continue
        d0, d1, d2 = beacons[i, 0] - p[0], beacons[i, 1] - p[1], beacons[i, 2] - p[2]
        distance = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        u0, u1, u2 = d0 / distance, d1 / distance, d2 / distance
        if abs(u2) < 0.9:  # the helper axis of bases(): z, or x near the z axis
            a0, a1, a2 = u1, -u0, 0.0  # z x u
        else:
            a0, a1, a2 = 0.0, -u2, u1  # x x u
        norm = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        a0, a1, a2 = a0 / norm, a1 / norm, a2 / norm
        b0, b1, b2 = u1 * a2 - u2 * a1, u2 * a0 - u0 * a2, u0 * a1 - u1 * a0
        m0 = rotation[0, 0] * m_body[i, 0] + rotation[0, 1] * m_body[i, 1] + rotation[0, 2] * m_body[i, 2]
        m1 = rotation[1, 0] * m_body[i, 0] + rotation[1, 1] * m_body[i, 1] + rotation[1, 2] * m_body[i, 2]
        m2 = rotation[2, 0] * m_body[i, 0] + rotation[2, 1] * m_body[i, 1] + rotation[2, 2] * m_body[i, 2]
        scale = math.sqrt(w[i])
        residuals[i, 0] = scale * (a0 * (m0 - u0) + a1 * (m1 - u1) + a2 * (m2 - u2))
        residuals[i, 1] = scale * (b0 * (m0 - u0) + b1 * (m1 - u1) + b2 * (m2 - u2))
        ranged = -scale / distance
        rows[i, 0, 0], rows[i, 0, 1], rows[i, 0, 2] = ranged * a0, ranged * a1, ranged * a2
        rows[i, 1, 0], rows[i, 1, 1], rows[i, 1, 2] = ranged * b0, ranged * b1, ranged * b2
        if not known:  # a x u = -b and b x u = a, since b = u x a
            rows[i, 0, 3], rows[i, 0, 4], rows[i, 0, 5] = -scale * b0, -scale * b1, -scale * b2
            rows[i, 1, 3], rows[i, 1, 4], rows[i, 1, 5] = scale * a0, scale * a1, scale * a2
    return residuals, rows


@njit(**_COMPILE)
def _largest_eigenvalue3(a):  # pragma: no cover - compiled
    """Largest eigenvalue of a symmetric 3x3 matrix (the trigonometric closed form)."""
    off = a[0, 1] ** 2 + a[0, 2] ** 2 + a[1, 2] ** 2
    mean = (a[0, 0] + a[1, 1] + a[2, 2]) / 3.0
    if off == 0.0:
        return max(a[0, 0], a[1, 1], a[2, 2])
    c00, c11, c22 = a[0, 0] - mean, a[1, 1] - mean, a[2, 2] - mean
    spread = math.sqrt((c00 * c00 + c11 * c11 + c22 * c22 + 2.0 * off) / 6.0)
    if spread == 0.0:
        return mean
    # det((A - mean I) / spread) / 2, clipped to [-1, 1] against round-off
    det = (
        c00 * (c11 * c22 - a[1, 2] * a[1, 2])
        - a[0, 1] * (a[0, 1] * c22 - a[1, 2] * a[0, 2])
        + a[0, 2] * (a[0, 1] * a[1, 2] - c11 * a[0, 2])
    )
    half = min(max(det / (2.0 * spread**3), -1.0), 1.0)
    return mean + 2.0 * spread * math.cos(math.acos(half) / 3.0)


@njit(**_COMPILE)
def _fault_slope_squared(share, moves, width, lower, solved, product):  # pragma: no cover - compiled
    """The largest ``|K f|^2 / (f^T M f)`` over faults ``f`` of ``width`` (2 or 4) components:
    the largest eigenvalue of ``K M^-1 K^T``; ``inf`` when ``M`` (the fault's share left in the
    residuals, ``share[:width, :width]``) is singular, the fault then partly undetectable.
    ``lower`` (4, 4), ``solved`` (4, 3) and ``product`` (3, 3) are scratch space."""
    if not _factor(share, width, lower, _UNDETECTABLE):  # a pivot bounds the smallest eigenvalue from above
        return np.inf
    # Y = L^-1 K^T (width x 3); K M^-1 K^T = Y^T Y
    for c in range(3):
        for i in range(width):
            total = moves[c, i]
            for k in range(i):
                total -= lower[i, k] * solved[k, c]
            solved[i, c] = total / lower[i, i]
    for a in range(3):
        for b in range(a, 3):
            total = 0.0
            for k in range(width):
                total += solved[k, a] * solved[k, b]
            product[a, b] = total
            product[b, a] = total
    return _largest_eigenvalue3(product)


@njit(**_COMPILE)
def protection_level(beacons, m_body, w, p, rotation, known, bias_factors, noise_factor):  # pragma: no cover
    """Protection level [m] of one solution against undetected blunders on one or two bearings (the
    method: :func:`optiloc.solve.protection.integrity_table`), and the largest per-bearing outlier
    statistic ``w_i`` (the same Notes). The level is ``inf`` when
    such a fault would not show in the residuals (no statistic: 0), NaN when the information is
    singular.

    ``bias_factors[k]`` is ``sqrt(lambda)`` for ``k`` degrees of freedom, ``noise_factor`` the
    multiple of the covariance's largest standard deviation added for the noise.
    """
    n = beacons.shape[0]
    residuals, rows = whitened_rows(beacons, m_body, w, p, rotation, known)
    size = rows.shape[2]
    normal = np.zeros((size, size))
    used = 0
    for i in range(n):
        if w[i] <= 0.0:
            continue
        used += 1
        for k in range(2):
            for a in range(size):
                for b in range(a + 1):
                    normal[a, b] += rows[i, k, a] * rows[i, k, b]
    dof = 2 * used - size
    if dof <= 0:
        return np.inf, 0.0
    # N = L L^T, then N^-1 = L^-T L^-1
    lower, regular = _cholesky(normal)
    if not regular:
        return np.nan, 0.0
    inverse_lower = np.zeros((size, size))
    for j in range(size):
        inverse_lower[j, j] = 1.0 / lower[j, j]
        for i in range(j + 1, size):
            total = 0.0
            for k in range(j, i):
                total -= lower[i, k] * inverse_lower[k, j]
            inverse_lower[i, j] = total / lower[i, i]
    inverse = np.zeros((size, size))
    for a in range(size):
        for b in range(a, size):
            total = 0.0
            for k in range(b, size):
                total += inverse_lower[k, a] * inverse_lower[k, b]
            inverse[a, b] = total
            inverse[b, a] = total
    gains = np.zeros((n, size, 2))  # G_i = N^-1 J_i^T
    for i in range(n):
        if w[i] <= 0.0:
            continue
        for a in range(size):
            t0, t1 = 0.0, 0.0
            for b in range(size):
                t0 += inverse[a, b] * rows[i, 0, b]
                t1 += inverse[a, b] * rows[i, 1, b]
            gains[i, a, 0], gains[i, a, 1] = t0, t1
    coupling = np.zeros((n, n, 2, 2))  # J_i G_j: M_ii = I - coupling[i, i], M_ij = -coupling[i, j]
    for i in range(n):
        if w[i] <= 0.0:
            continue
        for j in range(i, n):
            if w[j] <= 0.0:
                continue
            for k in range(2):
                for c in range(2):
                    total = 0.0
                    for a in range(size):
                        total += rows[i, k, a] * gains[j, a, c]
                    coupling[i, j, k, c] = total
                    coupling[j, i, c, k] = total  # J_j G_i = (J_i G_j)^T: N^-1 is symmetric
    step = np.zeros(size)  # N^-1 J^T r: zero at a least-squares solution, not at a hypothesis
    for i in range(n):
        for a in range(size):
            step[a] += gains[i, a, 0] * residuals[i, 0] + gains[i, a, 1] * residuals[i, 1]
    worst, outlier = 0.0, 0.0
    share = np.empty((4, 4))  # M_F = I - J_F G_F of a fault set F of one or two bearings
    moves = np.empty((3, 4))  # K_F, the position rows of G_F
    lower, solved, product = np.zeros((4, 4)), np.zeros((4, 3)), np.zeros((3, 3))
    for i in range(n):
        if w[i] <= 0.0:
            continue
        for j in range(i, n):  # j == i: bearing i alone; j > i: the pair
            if w[j] <= 0.0:
                continue
            width = 2 if j == i else 4
            for x in range(width):
                bx, kx = (i, x) if x < 2 else (j, x - 2)
                for c in range(3):
                    moves[c, x] = gains[bx, c, kx]
                for y in range(width):
                    by, ky = (i, y) if y < 2 else (j, y - 2)
                    share[x, y] = (1.0 if x == y else 0.0) - coupling[bx, by, kx, ky]
            largest = _fault_slope_squared(share, moves, width, lower, solved, product)
            if largest == np.inf:
                return np.inf, 0.0
            worst = max(worst, largest)
            if width == 2:  # w_i = e_i^T M_ii^-1 e_i, e = r - J N^-1 J^T r; lower holds M_ii's factor
                e0 = residuals[i, 0] - (rows[i, 0] @ step)
                e1 = residuals[i, 1] - (rows[i, 1] @ step)
                y0 = e0 / lower[0, 0]
                y1 = (e1 - lower[1, 0] * y0) / lower[1, 1]
                outlier = max(outlier, y0 * y0 + y1 * y1)
    spread = math.sqrt(max(_largest_eigenvalue3(inverse[:3, :3]), 0.0))
    return math.sqrt(worst) * bias_factors[dof] + noise_factor * spread, outlier


# ---------------------------------------------------------------------------------------------------
# Loops over epochs. Each is compiled twice: in parallel for batches, serially for one epoch (where the
# thread pool's start-up would cost more than the work). One refinement loop serves every method, so that
# its arguments are always of the same types and it compiles once per mode.

Status = IntEnum("Status", [(status.name, status.code) for status in FixStatus])
""":class:`~optiloc.solve.fix.FixStatus` as the kernels write it (:attr:`FixStatus.code`).

Derived, so a status added there exists here too; numba freezes these values into its cached
machine code, so after editing ``FixStatus`` delete the ``__pycache__`` caches (or touch this file)."""


class Refinement(IntEnum):
    """Which local solver :func:`refine_many` runs on every epoch."""

    AOA = 0
    """:func:`aoa_epoch`: lines of position, then Gauss-Newton on tangent residuals (orientation known)."""
    PAPER = 1
    """:func:`paper_epoch`: paper 000's Gauss-Newton on azimuth and polar angles (orientation known)."""
    POSE = 2
    """:func:`pose_epoch`: Levenberg-Marquardt on the 6-DoF pose."""
    ADOA = 3
    """:func:`adoa_epoch` on the angle differences, then the rotation by :func:`wahba`."""


class Assessment(NamedTuple):
    """The verdict on ``T`` solutions (:func:`assess_many`); NaN where the status has no position."""

    status: np.ndarray
    """``(T,)`` :data:`Status` codes."""
    positions: np.ndarray
    covariance: np.ndarray
    dop: np.ndarray
    rms: np.ndarray
    angles: np.ndarray
    """``(T, n)`` angle between each measured and predicted bearing [rad]."""
    protection: np.ndarray
    """``(T,)`` protection level [m] (:func:`protection_level`)."""


class Refined(NamedTuple):
    """What :func:`refine_many` returns for ``T`` epochs."""

    positions: np.ndarray
    """``(T, 3)`` [m]."""
    rotations: np.ndarray
    """``(T, 3, 3)`` body-to-global: estimated, or the given ones for a known orientation."""
    iterations: np.ndarray
    converged: np.ndarray
    valid: np.ndarray
    """``False`` where the first linear system was singular: no solution."""
    costs: np.ndarray
    """Final weighted squared residuals (NaN for the AOA methods, which do not report them)."""
    assessment: Assessment | None
    """The verdict on each solution, when it was asked for (neither ambiguous nor out of bounds)."""


# The compiled loops hand their results over packed in three arrays, ``reals (T, REALS)``,
# ``integers (T, 4)`` and ``angles (T, n)``: each array returned from compiled code costs about half
# a microsecond to box, more than the arithmetic of a small epoch. Columns of ``reals``:
_POSITION, _ROTATION, _COST, _COVARIANCE, _DOP, _RMS, _FIXED, _PROTECTION = 0, 3, 12, 13, 22, 23, 24, 27
REALS = 28
# and of ``integers``:
_ITERATIONS, _CONVERGED, _VALID, _STATUS = 0, 1, 2, 3


def unpack(reals: np.ndarray, integers: np.ndarray, angles: np.ndarray, refined: bool, assessed: bool):
    """:class:`Refined` (with its assessment) or, with ``refined`` false, :class:`Assessment` from the
    packed arrays of :func:`refine_many` or :func:`assess_many`. Positions and rotations are copied
    (contiguous: they go to other kernels), the rest are views."""
    count = len(reals)
    assessment = None
    if assessed:
        assessment = Assessment(
            integers[:, _STATUS],
            reals[:, _FIXED : _FIXED + 3],
            reals[:, _COVARIANCE : _COVARIANCE + 9].reshape(count, 3, 3),
            reals[:, _DOP],
            reals[:, _RMS],
            angles,
            reals[:, _PROTECTION],
        )
    if not refined:
        return assessment
    return Refined(
        np.ascontiguousarray(reals[:, _POSITION : _POSITION + 3]),
        np.ascontiguousarray(reals[:, _ROTATION : _ROTATION + 9]).reshape(count, 3, 3),
        integers[:, _ITERATIONS],
        integers[:, _CONVERGED].astype(np.bool_),
        integers[:, _VALID].astype(np.bool_),
        reals[:, _COST],
        assessment,
    )


@njit(**_COMPILE)
def _collinear(beacons, w):  # pragma: no cover - compiled
    """Whether the used beacons lie on one line (to 1e-9 of their extent): then no bearings to them
    fix a pose, however many."""
    first = -1
    for i in range(beacons.shape[0]):
        if w[i] > 0.0:
            first = i
            break
    if first < 0:
        return True
    far, extent = first, 0.0
    for i in range(beacons.shape[0]):
        if w[i] > 0.0:
            d = math.sqrt(np.sum((beacons[i] - beacons[first]) ** 2))
            if d > extent:
                far, extent = i, d
    if extent == 0.0:
        return True
    axis = (beacons[far] - beacons[first]) / extent
    for i in range(beacons.shape[0]):
        if w[i] > 0.0:
            o = beacons[i] - beacons[first]
            # the distance from the line as |o x axis|: |o|^2 - (o . axis)^2 would cancel to sqrt(eps)
            c0, c1, c2 = (
                o[1] * axis[2] - o[2] * axis[1],
                o[2] * axis[0] - o[0] * axis[2],
                o[0] * axis[1] - o[1] * axis[0],
            )
            if math.sqrt(c0 * c0 + c1 * c1 + c2 * c2) > 1e-9 * extent:
                return False
    return True


@njit(**_COMPILE)
def _verdict(
    beacons, m_body, w, position, rotation, known, converged, valid, ambiguous, outside, limits, reals, integers, angles
):  # pragma: no cover - compiled
    """Write one epoch's :data:`Status` and quality into its rows ``reals``, ``integers``, ``angles``
    of the packed outputs (NaN where nothing is written). See :func:`assess_many` for the order of
    the tests."""
    n = m_body.shape[0]
    needed, unknowns = (2, 3) if known else (3, 6)  # bearings needed, unknowns
    used = 0
    for i in range(n):
        if w[i] > 0.0:
            used += 1
    finite = np.all(np.isfinite(position)) and np.all(np.isfinite(rotation))
    if used < needed:
        integers[_STATUS] = Status.TOO_FEW_BEACONS
        return
    # beacons on one line fix no pose, whatever the bearings: the receiver may turn about that line
    if not (finite and valid) or (not known and _collinear(beacons, w)):
        integers[_STATUS] = Status.DEGENERATE_GEOMETRY
        return
    a, statistic, rms, covariance, dop, regular = assess_epoch(beacons, m_body, w, position, rotation, known)
    dof = 2 * used - unknowns  # two angles per bearing, minus the position (and rotation)
    # without redundancy, noisy bearings may fit no pose exactly: the best fit then lies where two
    # solutions merge and the information is singular. It is a position, with no covariance.
    critical = not regular and converged and dof <= 0
    if not regular and not critical:
        integers[_STATUS] = Status.DEGENERATE_GEOMETRY
        return
    behind = False
    for i in range(n):
        # a used bearing more than 90 deg off its prediction: the pose is the mirror image
        if w[i] > 0.0 and a[i] >= np.pi / 2:
            behind = True
    limit = limits[0, dof] if dof > 0 else np.inf
    protection, outlier = np.inf, 0.0  # without a covariance, no protection
    if not critical:
        protection, outlier = protection_level(beacons, m_body, w, position, rotation, known, limits[1], limits[2, 0])
    if not converged:
        integers[_STATUS] = Status.NOT_CONVERGED
    elif behind or statistic > limit or outlier > limits[3, used]:
        integers[_STATUS] = Status.INCONSISTENT
    elif outside:
        integers[_STATUS] = Status.OUT_OF_BOUNDS
    elif ambiguous:
        integers[_STATUS] = Status.AMBIGUOUS
    elif critical:
        integers[_STATUS] = Status.UNVERIFIED
    else:
        integers[_STATUS] = Status.OK
    angles[:] = a
    reals[_RMS] = rms
    for r in range(3):
        reals[_FIXED + r] = position[r]
    reals[_PROTECTION] = protection
    if critical:  # the covariance stays NaN
        return
    for r in range(3):
        for c in range(3):
            reals[_COVARIANCE + 3 * r + c] = covariance[r, c]
    reals[_DOP] = dop


def refine_many(
    kind, beacons, m, w, p0, r0, refine, first, second, max_iterations, tolerance, min_polar, assess, limits
):  # pragma: no cover - compiled
    """The local solver ``kind`` (a :class:`Refinement`) on ``T`` epochs, each from its own start, and
    with ``assess`` the verdict on each (:func:`assess_many`, in the same pass).

    ``m`` are body-frame bearings; ``p0``, ``r0`` the starting positions and rotations ``(T, 3)``,
    ``(T, 3, 3)`` (AOA: ``r0`` is the known rotation, which turns the bearings into the room and is
    returned as it is; ``p0`` is only read by ``PAPER``). ``refine`` (AOA: Gauss-Newton after the
    closed form), ``first``/``second`` (ADOA: the pairs) and ``min_polar`` (PAPER: the zenith rule
    [rad]) are read only by the method they belong to; ``limits`` as in :func:`assess_many`. Returns
    the packed arrays (:func:`unpack`).
    """
    count, n = m.shape[0], m.shape[1]
    reals = np.full((count, REALS), np.nan)
    integers = np.zeros((count, 4), dtype=np.int64)
    angles = np.full((count, n if assess else 0), np.nan)
    known = kind == Refinement.AOA or kind == Refinement.PAPER
    # neither ambiguous nor outside the bounds, as elements of an array (typed bool, as assess_many
    # passes them): a constant False would compile the verdict a second time, for a literal type
    unflagged = np.zeros(count, dtype=np.bool_)
    for t in prange(count):
        rotation = r0[t]
        cost = np.nan
        if kind == Refinement.POSE:
            p, rotation, iterations, converged, valid, cost = pose_epoch(
                beacons, m[t], w[t], p0[t], r0[t], max_iterations, tolerance
            )
        elif kind == Refinement.ADOA:
            p, iterations, converged, valid, cost = adoa_epoch(
                beacons, m[t], w[t], first, second, p0[t], max_iterations, tolerance
            )
            rotation = wahba(beacons, m[t], w[t], p) if valid else np.full((3, 3), np.nan)
        else:
            # the lines of position live in the room: bearings (body) -> global, u_global = R u_body
            m_global = np.empty((n, 3))
            for i in range(n):
                for k in range(3):
                    m_global[i, k] = r0[t, k, 0] * m[t, i, 0] + r0[t, k, 1] * m[t, i, 1] + r0[t, k, 2] * m[t, i, 2]
            if kind == Refinement.PAPER:
                p, iterations, converged, valid = paper_epoch(
                    beacons, m_global, w[t], p0[t], max_iterations, tolerance, min_polar
                )
            else:
                p, iterations, converged, valid = aoa_epoch(beacons, m_global, w[t], refine, max_iterations, tolerance)
        for r in range(3):
            reals[t, _POSITION + r] = p[r]
            for c in range(3):
                reals[t, _ROTATION + 3 * r + c] = rotation[r, c]
        reals[t, _COST] = cost
        integers[t, _ITERATIONS], integers[t, _CONVERGED], integers[t, _VALID] = iterations, converged, valid
        if assess:
            _verdict(
                beacons, m[t], w[t], p, rotation, known, converged, valid, unflagged[t], unflagged[t], limits, reals[t],
                integers[t], angles[t],
            )  # fmt: skip
    return reals, integers, angles


def assess_many(
    beacons, m_body, w, positions, rotations, orientation_known, converged, valid, ambiguous, outside, limits
):  # pragma: no cover - compiled
    """:func:`assess_epoch` over ``T`` epochs, and each fix's :data:`Status`; returns the packed
    arrays (:func:`unpack`, an :class:`Assessment`).

    ``limits`` is the integrity table ``(4, K)`` (:func:`optiloc.solve.protection.integrity_table`): row
    0 the chi-square limit for ``k`` degrees of freedom (``inf`` for ``k <= 0``), row 1 the protection
    level's bias factor, row 2 (every column) its noise factor, row 3 the limit of the per-bearing
    outlier statistic for ``k`` bearings.
    The status is decided in this order: too few bearings, no finite solution or a singular
    information matrix with redundancy (degenerate), not converged, failed chi-square or outlier test
    or a bearing predicted behind the receiver (inconsistent), outside the bounds, ambiguous, a singular
    information matrix without redundancy (unverified, no covariance), ok.
    """
    count, n = m_body.shape[0], m_body.shape[1]
    reals = np.full((count, REALS), np.nan)
    integers = np.zeros((count, 4), dtype=np.int64)
    angles = np.full((count, n), np.nan)
    for t in prange(count):
        _verdict(
            beacons, m_body[t], w[t], positions[t], rotations[t], orientation_known, converged[t], valid[t],
            ambiguous[t], outside[t], limits, reals[t], integers[t], angles[t],
        )  # fmt: skip
    return reals, integers, angles


def _renamed(function, suffix: str):
    """A copy of ``function`` under another name. numba's disk cache keys a function by its name and
    signature, not by ``parallel``: compiled twice under one name, the serial and the parallel loop
    would share one cache entry, and the parallel one would load serial code."""
    copy = types.FunctionType(function.__code__, function.__globals__, function.__name__ + suffix)
    copy.__qualname__ = function.__qualname__ + suffix
    copy.__doc__ = function.__doc__
    return copy


_SERIAL = {function: njit(**_COMPILE)(function) for function in (refine_many, assess_many)}
_PARALLEL = {
    function: njit(parallel=True, **_COMPILE)(_renamed(function, "_parallel"))
    for function in (refine_many, assess_many)
}
PARALLEL_FROM = 16
"""Epochs from which a batch runs on the thread pool."""


def compiled(function, count: int):
    """The compiled :func:`refine_many` or :func:`assess_many` suited to ``count`` epochs."""
    return _PARALLEL[function] if count >= PARALLEL_FROM else _SERIAL[function]


@njit(**_COMPILE)
def quaternions(rotations):  # pragma: no cover - compiled
    """Unit quaternions ``(T, 4)``, scalar last, of rotation matrices ``(T, 3, 3)`` (Shepperd's method;
    scipy's ``from_quat`` is several times faster than its ``from_matrix``).

    Notes
    -----
    Shepperd's method [1]_: the largest of ``tr R`` and the three diagonal entries picks the largest
    quaternion component, taken from a square root; the other three are divided by it, never by a small
    number.

    References
    ----------
    .. [1] S. W. Shepperd, "Quaternion from rotation matrix," *J. Guid. Control*, vol. 1, no. 3,
       pp. 223-224, 1978. https://doi.org/10.2514/3.55767b
    """
    count = rotations.shape[0]
    out = np.empty((count, 4))
    for t in range(count):
        m = rotations[t]
        trace = m[0, 0] + m[1, 1] + m[2, 2]
        if trace > max(m[0, 0], m[1, 1], m[2, 2]):
            s = 2.0 * math.sqrt(1.0 + trace)
            out[t, 3] = s / 4.0
            out[t, 0] = (m[2, 1] - m[1, 2]) / s
            out[t, 1] = (m[0, 2] - m[2, 0]) / s
            out[t, 2] = (m[1, 0] - m[0, 1]) / s
        elif m[0, 0] >= m[1, 1] and m[0, 0] >= m[2, 2]:
            s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
            out[t, 3] = (m[2, 1] - m[1, 2]) / s
            out[t, 0] = s / 4.0
            out[t, 1] = (m[0, 1] + m[1, 0]) / s
            out[t, 2] = (m[0, 2] + m[2, 0]) / s
        elif m[1, 1] >= m[2, 2]:
            s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
            out[t, 3] = (m[0, 2] - m[2, 0]) / s
            out[t, 0] = (m[0, 1] + m[1, 0]) / s
            out[t, 1] = s / 4.0
            out[t, 2] = (m[1, 2] + m[2, 1]) / s
        else:
            s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
            out[t, 3] = (m[1, 0] - m[0, 1]) / s
            out[t, 0] = (m[0, 2] + m[2, 0]) / s
            out[t, 1] = (m[1, 2] + m[2, 1]) / s
            out[t, 2] = s / 4.0
        # a matrix that is not quite orthonormal gives a quaternion not quite of unit length
        norm = math.sqrt(out[t, 0] ** 2 + out[t, 1] ** 2 + out[t, 2] ** 2 + out[t, 3] ** 2)
        out[t] /= norm
    return out
