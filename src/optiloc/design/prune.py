"""Free placement: a design pruned beacon by beacon while it still meets the requirement.

The positions a free design may use are its starting design's (a lattice on the ceiling, clipped to
the room): greedy backward elimination removes, one at a time, the beacon whose removal costs the
least (first the fewest floor points that stop meeting the requirement, then the smallest rise of
the error there), and keeps a removal only when the requirement still holds on the required share
of the floor. Each removal subtracts the beacon's pair terms from the points that see it
(:mod:`optiloc.design.information`) and re-judges those points alone, so a pass over 1,600
beacons takes seconds.

Why greedy rather than an integer programme (e.g. scipy's ``milp``): the requirement at a floor
point is an inverse of a sum over the installed beacons, not a linear function of which are
installed; a linear programme would have to replace it by a proxy such as "k beacons in view" (a set
cover) and lose the geometry that the requirement is about. Greedy elimination keeps the exact
requirement, so what it returns meets it by construction; it is not guaranteed to be the fewest.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from optiloc.beacons import BeaconMap
from optiloc.design.information import floor_information, pair_count, point_errors
from optiloc.design.search import (
    Design,
    evaluate_layout,
    floor_receivers,
    judged,
    receiver_heights,
    worst_over_heights,
)
from optiloc.design.spec import DesignProblem, polygon_area

__all__ = ["MAX_PRUNE_PASSES", "prune_design"]

FloatArray = NDArray[np.float64]

MAX_PRUNE_PASSES = 4
"""Passes over the beacons at most; a pass that removes none ends the pruning."""
MAX_PRUNE_BYTES = 2**30
"""Memory the pruning's pair terms may take; a design with more pairs (a view to the horizon over a
large room) is not pruned."""


_Change = tuple[NDArray[np.int64], FloatArray, NDArray[np.int64], FloatArray]
"""What removing a beacon changes: receiver points, their sums, beacons seen and errors."""


class _Pruning:
    """The state of a pruning: per receiver point its information sums, beacons seen and error."""

    def __init__(self, problem: DesignProblem, receivers: FloatArray, start: Design) -> None:
        self.problem = problem
        self.heights = len(receiver_heights(problem))
        self.points = len(receivers) // self.heights
        self.information = floor_information(problem.method, receivers, start.beacons.positions,
                                             problem.guaranteed_fov, problem.bearing_weights)  # fmt: skip
        self.sums = self.information.sums.copy()
        self.n_visible = self.information.n_visible.copy()
        errors = self._errors(self.sums, self.n_visible)
        self.errors = errors.reshape(self.heights, -1)
        self.visible = self.n_visible.reshape(self.heights, -1)
        worst, in_view = worst_over_heights(problem, errors, self.n_visible)
        self.met = (worst <= problem.required_m) & in_view
        self.needed = math.ceil(problem.coverage * self.points - 1e-9)
        order = np.argsort(self.information.pair_beacon, kind="stable")
        self.rows_of = np.split(order, np.searchsorted(self.information.pair_beacon[order],
                                                       np.arange(1, len(start.beacons))))  # fmt: skip

    def _errors(self, sums: FloatArray, n_visible: NDArray[np.int64]) -> FloatArray:
        problem = self.problem
        return point_errors(problem.method, sums, n_visible, problem.min_in_view, problem.sigma_rad, problem.measure)

    def trial(self, beacon: int) -> tuple[int, float, _Change]:
        """What removing ``beacon`` costs: floor points that stop meeting the requirement, the summed
        rise of their error (relative to the requirement), and the state to apply."""
        rows = self.rows_of[beacon]
        receivers = self.information.pair_point[rows]
        sums = self.sums[receivers] - self.information.terms[rows]
        n_visible = self.n_visible[receivers] - 1
        errors = self._errors(sums, n_visible)
        floor_points, column = np.unique(receivers % self.points, return_inverse=True)
        height = receivers // self.points
        worst_errors = self.errors[:, floor_points].copy()
        worst_visible = self.visible[:, floor_points].copy()
        worst_errors[height, column] = errors
        worst_visible[height, column] = n_visible
        worst = worst_errors.max(axis=0)
        met = (worst <= self.problem.required_m) & np.all(worst_visible >= self.problem.min_in_view, axis=0)
        before = self.errors[:, floor_points].max(axis=0)
        cap = 1e3 * self.problem.required_m  # no fix counts as a large finite error
        rise = np.minimum(worst, cap) - np.minimum(before, cap)
        lost = int(np.count_nonzero(self.met[floor_points]) - np.count_nonzero(met))
        return lost, float(rise.sum() / self.problem.required_m), (receivers, sums, n_visible, errors)

    def remove(self, change: _Change) -> None:
        """Apply a :meth:`trial`'s change."""
        receivers, sums, n_visible, errors = change
        self.sums[receivers] = sums
        self.n_visible[receivers] = n_visible
        self.errors.reshape(-1)[receivers] = errors
        self.visible.reshape(-1)[receivers] = n_visible
        floor_points = np.unique(receivers % self.points)
        worst = self.errors[:, floor_points].max(axis=0)
        in_view = np.all(self.visible[:, floor_points] >= self.problem.min_in_view, axis=0)
        self.met[floor_points] = (worst <= self.problem.required_m) & in_view


def prune_design(problem: DesignProblem, floor: FloatArray, start: Design) -> Design:
    """``start`` with every beacon removed that the requirement can spare (module notes); the
    fixtures stay. ``start`` itself when its pair terms would take more than
    :data:`MAX_PRUNE_BYTES`.

    Parameters
    ----------
    problem : DesignProblem
    floor : ndarray, shape (m, 2)
        The floor points the requirement is judged on [m] (:meth:`DesignProblem.floor_points`).
    start : Design
        A design that meets the requirement; one that does not is returned as it is.

    Returns
    -------
    Design
        Layout ``"free"``, its beacons a subset of ``start``'s (same ids), judged as every candidate;
        ``a_m`` its mean density over the room, the other placement fields ``start``'s.
    """
    if not start.meets:
        return start
    receivers = floor_receivers(problem, floor)
    terms = 6 if problem.method == "aoa" else 21
    if pair_count(receivers, start.beacons.positions, problem.guaranteed_fov) * (terms + 5) * 8 > MAX_PRUNE_BYTES:
        return start
    state = _Pruning(problem, receivers, start)
    kept = np.ones(len(start.beacons), dtype=bool)
    removable = list(range(start.fixtures, len(start.beacons)))
    for _ in range(MAX_PRUNE_PASSES):
        costs = {beacon: state.trial(beacon)[:2] for beacon in removable}
        removed = 0
        for beacon in sorted(removable, key=costs.__getitem__):
            if np.count_nonzero(kept) <= problem.min_in_view:
                break
            lost, _, change = state.trial(beacon)
            if np.count_nonzero(state.met) - lost >= state.needed:
                state.remove(change)
                kept[beacon] = False
                removed += 1
        removable = [beacon for beacon in removable if kept[beacon]]
        if not removed:
            break
    positions = start.beacons.positions[kept]
    beacons = BeaconMap([name for name, keep in zip(start.beacons.ids, kept, strict=True) if keep], positions)
    errors, in_view = evaluate_layout(problem, beacons, floor)  # judged afresh, as every candidate
    coverage, reached, _ = judged(problem, errors, in_view)
    density = math.sqrt(polygon_area(problem.polygon_m) / len(beacons))
    return replace(start, layout="free", a_m=density, beacons=beacons, coverage=coverage, error_at_coverage_m=reached,
                   in_view_share=float(in_view.mean()), meets=coverage >= problem.coverage)  # fmt: skip
