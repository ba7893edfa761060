"""Compiled information sums of the DOP (numba), one pass over the beacons per receiver position.

Measured first: the same sums in numpy, over (beacons, positions) arrays in blocks on two threads,
reached 3-9e6 positions/s for six beacons, bound by the temporaries' memory traffic; this loop keeps
every intermediate in registers and runs on all cores.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True, parallel=True, error_model="numpy")
def information_sums(
    points, beacons, azimuth_polar, level_hemisphere, axis, widest, narrowest, sin2_min_polar
):  # pragma: no cover - compiled
    """Upper triangle ``(xx, yy, zz, xy, xz, yz)`` of ``H^T H`` per point ``(P, 6)``, the beacons used
    ``(P,)`` and whether a used beacon is at the point's zenith ``(P,)`` (azimuth-polar convention).

    A beacon is used when it is not at the point, inside the field of view (``level_hemisphere``: not
    below the point; otherwise the cosine of its angle from ``axis`` in ``[widest, narrowest]``) and,
    azimuth-polar, more than the minimum polar angle from the zenith (``r^2 > sin2_min_polar R^2``).
    See :func:`optiloc.dop._information_blocks` for the closed forms.
    """
    count, n = points.shape[0], beacons.shape[0]
    sums = np.zeros((count, 6))
    used_count = np.zeros(count, dtype=np.int64)
    undefined = np.zeros(count, dtype=np.bool_)
    for t in prange(count):
        xx = yy = zz = xy = xz = yz = 0.0
        used = 0
        zenith = False
        for i in range(n):
            dx, dy, dz = beacons[i, 0] - points[t, 0], beacons[i, 1] - points[t, 1], beacons[i, 2] - points[t, 2]
            r2 = dx * dx + dy * dy
            range2 = r2 + dz * dz
            if not range2 > 0.0:  # a beacon at the receiver's position gives no bearing
                continue
            if level_hemisphere:
                if dz < 0.0:
                    continue
            else:
                cosine = (axis[0] * dx + axis[1] * dy + axis[2] * dz) / np.sqrt(range2)
                if not (widest <= cosine <= narrowest):
                    continue
            inv_range4 = 1.0 / (range2 * range2)
            if azimuth_polar:
                if not r2 > sin2_min_polar * range2:
                    zenith = True
                    continue
                inv_r2 = 1.0 / r2
                azimuth_weight = inv_r2 * inv_r2
                polar_weight = dz * dz * inv_r2 * inv_range4
                xx += dy * dy * azimuth_weight + dx * dx * polar_weight
                yy += dx * dx * azimuth_weight + dy * dy * polar_weight
                xy += dx * dy * (polar_weight - azimuth_weight)
                height_weight = dz * inv_range4  # the azimuth rows have no z entry
                xz -= dx * height_weight
                yz -= dy * height_weight
                zz += r2 * inv_range4
            else:  # (I - u u^T) / R^2 with u = d / R is (R^2 I - d d^T) / R^4
                xx += (range2 - dx * dx) * inv_range4
                yy += (range2 - dy * dy) * inv_range4
                zz += (range2 - dz * dz) * inv_range4
                xy -= dx * dy * inv_range4
                xz -= dx * dz * inv_range4
                yz -= dy * dz * inv_range4
            used += 1
        sums[t, 0], sums[t, 1], sums[t, 2], sums[t, 3], sums[t, 4], sums[t, 5] = xx, yy, zz, xy, xz, yz
        used_count[t] = used
        undefined[t] = zenith
    return sums, used_count, undefined


@njit(cache=True, parallel=True, error_model="numpy")
def dop_from_sums(sums, n_used, undefined, min_beacons, max_condition):  # pragma: no cover - compiled
    """DOP ``sqrt(tr(N^-1))`` ``(P,)`` (NaN where unavailable) and its availability from the upper
    triangles ``(xx, yy, zz, xy, xz, yz)`` of ``N`` ``(P, 6)``: the inverse's diagonal by cofactors; a
    DOP exists with ``min_beacons`` used, no zenith beacon (``undefined``) and a regular ``N``
    (``det > 0`` and ``tr(N) tr(N^-1) < max_condition``, which bounds the condition number)."""
    count = sums.shape[0]
    dop = np.full(count, np.nan)
    available = np.zeros(count, dtype=np.bool_)
    for t in prange(count):
        xx, yy, zz, xy, xz, yz = sums[t, 0], sums[t, 1], sums[t, 2], sums[t, 3], sums[t, 4], sums[t, 5]
        c_xx = yy * zz - yz * yz
        c_yy = xx * zz - xz * xz
        c_zz = xx * yy - xy * xy
        det = xx * c_xx + xy * (xz * yz - xy * zz) + xz * (xy * yz - yy * xz)
        if not det > 0.0 or n_used[t] < min_beacons or undefined[t]:  # written so that NaN fails too
            continue
        trace = (c_xx + c_yy + c_zz) / det
        if trace * (xx + yy + zz) < max_condition:
            dop[t] = np.sqrt(trace)
            available[t] = True
    return dop, available
