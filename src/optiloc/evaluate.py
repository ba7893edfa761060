"""Fixes against the ground truth: error statistics, per static position and for motion, and how many
beacons in view were identified.

A fix is compared with the true position at its time (the window's centre, interpolated between
frames). Its window is *static* when the receiver held one pose through it, *moving* when it moved all
along one trajectory segment, and a *transition* when it straddles two segments (a cut between
positions: such windows are counted, not scored). A beacon is *in view* of a window when the truth
has it visible in every frame of the window.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from optiloc.errors import InputError
from optiloc.records import Fixes, Truth

__all__ = ["ErrorStats", "Evaluation", "PositionRow", "error_stats", "evaluate_fixes"]

FloatArray = NDArray[np.float64]

_CONSISTENT = frozenset(("ok", "unverified", "unavailable"))
"""Statuses of the fixes scored: :attr:`optiloc.solve.FixStatus.consistent` (spelled out: importing
the solvers would load their compiled kernels, which scoring a recording does not need)."""


@dataclass(frozen=True)
class ErrorStats:
    """3D error statistics of some fixes [m]."""

    count: int
    mean_m: float
    median_m: float
    p95_m: float
    max_m: float
    rms_m: float
    mean_axis_m: tuple[float, float, float]
    """Mean signed error per axis (bias)."""
    rms_axis_m: tuple[float, float, float]
    predicted_m: float = math.nan
    """RMS of the fixes' own stated 3D standard deviation (the DOP prediction, ``sqrt(tr C)``) [m]."""

    def as_dict(self) -> dict[str, Any]:
        return {
            "count": self.count, "mean_m": self.mean_m, "median_m": self.median_m, "p95_m": self.p95_m,
            "max_m": self.max_m, "rms_m": self.rms_m, "mean_axis_m": list(self.mean_axis_m),
            "rms_axis_m": list(self.rms_axis_m), "predicted_rms_m": self.predicted_m,
        }  # fmt: skip


def error_stats(errors_m: FloatArray, sigma_m: FloatArray | None = None) -> ErrorStats:
    """Statistics of error vectors ``(n, 3)`` [m] (NaN when there are none), with the RMS of the stated
    per-axis standard deviations ``sigma_m`` ``(n, 3)`` if given."""
    e = np.asarray(errors_m, dtype=np.float64).reshape(-1, 3)
    if len(e) == 0:
        nan3 = (math.nan, math.nan, math.nan)
        return ErrorStats(0, math.nan, math.nan, math.nan, math.nan, math.nan, nan3, nan3)
    predicted = math.nan
    if sigma_m is not None:
        s = np.asarray(sigma_m, dtype=np.float64).reshape(-1, 3)
        # nanmean: a fix without a stated covariance (NaN sigma) is left out instead of making the RMS NaN
        predicted = float(np.sqrt(np.nanmean(np.sum(s**2, axis=1))))
    norm = np.linalg.norm(e, axis=1)
    mean_axis = e.mean(axis=0)
    rms_axis = np.sqrt((e**2).mean(axis=0))
    return ErrorStats(
        len(e), float(norm.mean()), float(np.median(norm)), float(np.percentile(norm, 95)), float(norm.max()),
        float(np.sqrt((norm**2).mean())), (float(mean_axis[0]), float(mean_axis[1]), float(mean_axis[2])),
        (float(rms_axis[0]), float(rms_axis[1]), float(rms_axis[2])), predicted,
    )  # fmt: skip


@dataclass(frozen=True)
class PositionRow:
    """One static position: its true place, the mean of its fixes, and their error."""

    segment: int
    true_m: FloatArray
    mean_fix_m: FloatArray
    fixes: int
    mean_error_m: float
    """Mean of the fixes' 3D errors [m]."""


@dataclass(frozen=True)
class Evaluation:
    """What :func:`evaluate_fixes` found.

    Attributes
    ----------
    static, moving : ErrorStats
        Over the consistent fixes (``ok``, ``unverified``, ``unavailable``: one pose that passed the
        chi-square test) of static and of moving windows.
    windows : dict
        Count of windows per kind (static, moving, transition) and per status.
    positions : list of PositionRow
        Per static position (trajectory segment).
    in_view, identified : int
        Beacon-windows in view, and how many of them the decoder identified (static and moving windows).
    windows_all_identified : int
        Windows (static and moving) with every beacon in view identified.
    truth_m, estimate_m : ndarray, shape (k, 3)
        True and estimated positions of the scored ``ok`` fixes (for the plot).
    errors_m : ndarray, shape (k,)
        Their 3D errors.
    kind : tuple of str
        ``static`` or ``moving`` per scored fix.
    """

    static: ErrorStats
    moving: ErrorStats
    windows: dict[str, int]
    statuses: dict[str, int]
    positions: list[PositionRow]
    in_view: int
    identified: int
    windows_all_identified: int
    scored_windows: int
    truth_m: FloatArray
    estimate_m: FloatArray
    errors_m: FloatArray
    kind: tuple[str, ...]

    def as_dict(self) -> dict[str, Any]:
        return {
            "static": self.static.as_dict(),
            "moving": self.moving.as_dict(),
            "windows": self.windows,
            "statuses": self.statuses,
            "identification": {
                "beacon_windows_in_view": self.in_view,
                "identified": self.identified,
                "rate": self.identified / self.in_view if self.in_view else math.nan,
                "windows_with_every_beacon_identified": self.windows_all_identified,
                "windows": self.scored_windows,
            },
            "positions": [
                {
                    "segment": row.segment,
                    "true_m": row.true_m.tolist(),
                    "mean_fix_m": row.mean_fix_m.tolist(),
                    "fixes": row.fixes,
                    "mean_error_m": row.mean_error_m,
                }
                for row in self.positions
            ],
        }


def evaluate_fixes(fixes: Fixes, truth: Truth) -> Evaluation:
    """Score fixes against the truth of the clip they came from.

    Raises
    ------
    InputError
        The fixes lie outside the truth's time span (another clip's truth).
    """
    t = truth.times_s
    # 1e-9: a fix at the first or last frame's time, up to round-off, is inside
    inside = (fixes.times_s >= t[0] - 1e-9) & (fixes.times_s <= t[-1] + 1e-9)
    if not inside.any():
        raise InputError(
            f"the fixes ({fixes.times_s.min():.3f} to {fixes.times_s.max():.3f} s) are outside the truth "
            f"({t[0]:.3f} to {t[-1]:.3f} s): not the same clip"
        )
    first = np.clip(np.searchsorted(t, fixes.window_start_s - 1e-9), 0, len(t) - 1)
    last = np.clip(np.searchsorted(t, fixes.window_end_s - 1e-9), 0, len(t) - 1)
    kinds = []
    for a, b in zip(first, last, strict=True):
        segments = truth.segment[a : b + 1]
        if segments.min() != segments.max():
            kinds.append("transition")
        else:
            kinds.append("moving" if truth.moving[a : b + 1].any() else "static")
    truth_at = truth.position_at(fixes.times_s)
    errors = fixes.positions_m - truth_at
    ok = np.array([status in _CONSISTENT for status in fixes.status]) & inside
    scored = ok & np.array([kind != "transition" for kind in kinds])
    static = scored & np.array([kind == "static" for kind in kinds])
    moving = scored & np.array([kind == "moving" for kind in kinds])
    positions = []
    segment_of_fix = truth.segment[first]
    for segment in sorted(set(segment_of_fix[static].tolist())):
        chosen = static & (segment_of_fix == segment)
        positions.append(
            PositionRow(
                int(segment),
                truth_at[chosen].mean(axis=0),
                fixes.positions_m[chosen].mean(axis=0),
                int(chosen.sum()),
                float(np.linalg.norm(errors[chosen], axis=1).mean()),
            )
        )
    in_view = identified = complete = windows = 0
    for k, kind in enumerate(kinds):
        if kind == "transition" or not inside[k]:
            continue
        windows += 1
        seen = {truth.ids[b] for b in np.flatnonzero(truth.visible[first[k] : last[k] + 1].all(axis=0))}
        # an id decoded for a beacon not in view all window long is no success: only those in view count
        named = seen & set(fixes.identified_ids[k])
        in_view += len(seen)
        identified += len(named)
        complete += named == seen
    return Evaluation(
        static=error_stats(errors[static], fixes.sigma_m[static]),
        moving=error_stats(errors[moving], fixes.sigma_m[moving]),
        windows=dict(Counter(kinds)),
        statuses=dict(Counter(fixes.status)),
        positions=positions,
        in_view=in_view,
        identified=identified,
        windows_all_identified=complete,
        scored_windows=windows,
        truth_m=truth_at[scored],
        estimate_m=fixes.positions_m[scored],
        errors_m=np.linalg.norm(errors[scored], axis=1),
        kind=tuple(kind for kind, keep in zip(kinds, scored, strict=True) if keep),
    )
