"""Identifying a design's beacons: codes reused across the room, distinct wherever one view holds two.

A camera identifies a beacon by its code (:func:`optiloc.ids.plan_frequencies`); a large room needs
no more codes than the most beacons any receiver sees together. Two beacons can share a code when no
receiver can see both: when they are more than twice the radius of the widest view's footprint apart
(the lowest receiver, tilted as far as allowed). A greedy colouring of the graph of beacons closer
than that (largest degree first) gives every beacon a code group; the planner then chooses codes for
that many groups (temporal codes, :func:`optiloc.ids.plan_frequencies`), or one stripe frequency per
group for a rolling-shutter camera (:func:`optiloc.scene.stripe_frequencies`). The decoder of
``optiloc locate`` tells beacons apart by their codes alone: only a plan without reuse (a room small
enough that every receiver may see every beacon) goes into the beacon map it reads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from optiloc.beacons import BeaconMap
from optiloc.design.spec import DesignProblem, IdentificationSpec
from optiloc.ids.planner import Plan, PlanError, plan_frequencies
from optiloc.scene import stripe_frequencies

__all__ = ["IdentificationPlan", "code_groups", "identification_plan"]


@dataclass(frozen=True, eq=False)
class IdentificationPlan:
    """Codes for a design.

    Attributes
    ----------
    groups : ndarray of int, shape (n,)
        Each beacon's code group; beacons of one group share a code.
    group_count : int
    reuse_distance_m : float
        Beacons closer than this have distinct groups [m].
    plan : Plan or None
        The planner's codes for the groups; ``None`` when it cannot give that many (``reason`` says why).
    reason : str
    unique : bool
        Every beacon has a code of its own (one group per beacon): :meth:`coded` can write them.
    stripes_hz : tuple of float
        Stripes: each group's frequency [Hz] (empty for temporal codes).
    """

    groups: NDArray[np.int64]
    group_count: int
    reuse_distance_m: float
    plan: Plan | None
    reason: str
    unique: bool = False
    stripes_hz: tuple[float, ...] = ()

    @property
    def planned(self) -> bool:
        return self.plan is not None or bool(self.stripes_hz)

    def coded(self, beacons: BeaconMap) -> BeaconMap | None:
        """``beacons`` with their codes, for the decoder; ``None`` when codes are reused (or unplanned)."""
        if not self.unique:
            return None
        if self.stripes_hz:
            codes = {b: {"luma": [self.stripes_hz[g]]} for b, g in zip(beacons.ids, self.groups.tolist(), strict=True)}
            return BeaconMap(beacons.ids, beacons.positions, codes)
        return self.plan.assign(beacons) if self.plan is not None else None

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready summary (the frequencies and codes when there is a plan)."""
        document: dict[str, Any] = {"groups": self.group_count, "reuse_distance_m": self.reuse_distance_m,
                                    "planned": self.planned, "reason": self.reason, "unique": self.unique,
                                    "method": "stripes" if self.stripes_hz else "temporal"}  # fmt: skip
        if self.stripes_hz:
            document.update(stripes_hz=list(self.stripes_hz))
        if self.plan is not None:
            document.update(fps=self.plan.fps, frequencies_hz=list(self.plan.frequencies),
                            colours=list(self.plan.colours), codes=len(self.plan.codes))  # fmt: skip
        return document


def code_groups(positions: NDArray[np.float64], distance_m: float) -> NDArray[np.int64]:
    """Greedy colouring (largest degree first) of the beacons ``(n, 3)`` closer than ``distance_m``
    [m] to each other: the smallest group not used by a neighbour, for each beacon in turn."""
    pairs = cKDTree(positions[:, :2]).query_pairs(distance_m, output_type="ndarray")
    neighbours: list[list[int]] = [[] for _ in range(len(positions))]
    for a, b in pairs.tolist():
        neighbours[a].append(b)
        neighbours[b].append(a)
    groups = np.full(len(positions), -1, dtype=np.int64)
    for beacon in sorted(range(len(positions)), key=lambda k: -len(neighbours[k])):
        taken = {int(groups[k]) for k in neighbours[beacon] if groups[k] >= 0}
        groups[beacon] = next(g for g in range(len(taken) + 1) if g not in taken)
    return groups


def identification_plan(
    problem: DesignProblem, beacons: BeaconMap, spec: IdentificationSpec | None = None
) -> IdentificationPlan:
    """Code groups for ``beacons`` (module notes) and the codes for them: as ``spec`` asks (default:
    the problem's, else temporal codes at 240 fps in 3 colours)."""
    spec = spec or problem.identification or IdentificationSpec()
    depth = problem.highest_ceiling_m - problem.heights_m[0]  # the widest footprint: the highest beacon
    widest = problem.fov.max_polar_rad + problem.max_tilt_rad
    if widest < math.radians(89.0):
        distance = 2.0 * depth * math.tan(widest)
        groups = code_groups(beacons.positions, distance)
    else:  # a view to the horizon holds every beacon: no code is reused
        distance = math.inf
        groups = np.arange(len(beacons), dtype=np.int64)
    count = int(groups.max()) + 1 if len(groups) else 0
    unique = count == len(beacons)
    if spec.method == "stripes":
        stripes = stripe_frequencies(count, spec.row_rate_hz, spec.psf_sigma_px, spec.min_stripes)
        return IdentificationPlan(groups, count, distance, None, "", unique, tuple(stripes))
    assert spec.fps is not None  # a temporal spec has its frame rate (optiloc.design.spec)
    try:
        plan = plan_frequencies(spec.fps, count, colours=spec.colours, window_s=spec.window_s)
        reason = ""
    except PlanError as error:
        plan, reason = None, str(error)
    return IdentificationPlan(groups, count, distance, plan, reason, unique)
