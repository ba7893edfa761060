"""Integrity Monte Carlo: how often a fix that says ``ok`` is wrong beyond what it states, with and
without blunders.

Epochs are drawn in a room (receiver position, yaw free, tilt up to a limit, the beacons in a
camera's field of view, isotropic angular noise); each keeps a random number of the beacons in view
(3 to 12), and a case may replace one or two of its bearings by blunders: *reflections* (the bearing
of a point 0.5-1 m from the beacon, :func:`optiloc.simulate.reflection_points`) or *random* ones (a
direction drawn uniformly over the field of view, as a misidentified light). Every epoch is solved
by the single-epoch solver with blunder rejection, and the fixes are counted by beacon count:

* *misleading*: ``ok`` fixes whose error exceeds five times their own sigma (``sqrt(tr C)``) and
  their protection level;
* blunder epochs whose blunders were all rejected, or whose fix is not ``ok`` (flagged), also among
  those whose blunders exceed their minimal detectable bias (the tests detect them with probability
  ``1 - p_md``, :func:`optiloc.solve.protection.fault_detectable`);
* good bearings rejected, and on clean epochs the alarms (a rejection or ``inconsistent``), whose
  rate the chi-square test's false-alarm probability sets.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from optiloc._files import parse_document, provenance, read_text
from optiloc.beacons import BeaconMap, tessellation_layout
from optiloc.bearings import Bearings
from optiloc.errors import FileFormatError, InputError
from optiloc.geometry import FieldOfView
from optiloc.simulate import body_directions, perturb_directions, reflection_points, tilted_orientations
from optiloc.solve import aoa, pose
from optiloc.solve.core import CONSISTENCY_ALPHA
from optiloc.solve.fix import Fix, FixStatus
from optiloc.solve.protection import fault_detectable

__all__ = [
    "BLUNDER_KINDS",
    "INTEGRITY_ROOM",
    "INTEGRITY_SOLVERS",
    "IntegrityCase",
    "IntegrityRoom",
    "IntegrityRow",
    "integrity_monte_carlo",
    "load_integrity",
    "run_document",
]

FloatArray = NDArray[np.float64]

BLUNDER_KINDS = ("reflection", "random")
"""What a blunder is: the bearing of a reflection near its beacon, or a random direction in view."""
MISLEADING_SIGMAS = 5.0
"""An ``ok`` fix is misleading when its error exceeds this many of its own sigma (and its protection level)."""
FORMAT = "optiloc-integrity/2"
"""The ``format`` of a saved run (:func:`run_document`)."""
_CHUNK = 500
"""Epochs per task of the worker pool."""


@dataclass(frozen=True)
class IntegrityRoom:
    """Where the integrity epochs are drawn.

    Attributes
    ----------
    beacons : BeaconMap
    low_m, high_m : tuple of float
        Box of the receiver positions [m].
    max_tilt_deg, fov_deg, sigma_deg : float
        Largest tilt of the optical axis, full field of view, angular noise per component [deg].
    beacon_counts : tuple of int
        Smallest and largest number of beacons an epoch keeps of those in view.
    """

    beacons: BeaconMap
    low_m: tuple[float, float, float]
    high_m: tuple[float, float, float]
    max_tilt_deg: float = 15.0
    fov_deg: float = 120.0
    sigma_deg: float = 1.0
    beacon_counts: tuple[int, int] = (3, 12)


INTEGRITY_ROOM = IntegrityRoom(
    tessellation_layout("hexagon", 1.0, 2.8, (0.0, 0.0, 6.0, 4.0)), (0.0, 0.0, 0.0), (6.0, 4.0, 1.2)
)
"""A 6 x 4 m room under a hexagon ceiling of 20 beacons at 2.8 m, receivers 0-1.2 m high, tilt up to
15 deg, 120 deg field of view, 1 deg noise."""

INTEGRITY_SOLVERS: dict[str, Callable[[Bearings, BeaconMap, Rotation], Fix]] = {
    "aoa": lambda bearings, beacons, turn: aoa(bearings, beacons, orientation=turn),
    "pose": lambda bearings, beacons, turn: pose(bearings, beacons),
}
"""The solvers the Monte Carlo runs, each given the true orientation (used by AOA only)."""


@dataclass(frozen=True)
class IntegrityCase:
    """One case: a solver, how many blunders per epoch (0, 1 or 2) and of which kind."""

    solver: str
    blunders: int = 0
    kind: str = "reflection"

    def __post_init__(self) -> None:
        if self.solver not in INTEGRITY_SOLVERS:
            raise InputError(f"integrity solver must be one of {', '.join(INTEGRITY_SOLVERS)}, got {self.solver!r}")
        if self.blunders not in (0, 1, 2):
            raise InputError(f"blunders per epoch must be 0, 1 or 2, got {self.blunders}")
        if self.kind not in BLUNDER_KINDS:
            raise InputError(f"blunder kind must be one of {', '.join(BLUNDER_KINDS)}, got {self.kind!r}")

    @property
    def label(self) -> str:
        """``pose, 1 reflection`` and the like."""
        if not self.blunders:
            return f"{self.solver}, clean"
        return f"{self.solver}, {self.blunders} {self.kind}{'s' if self.blunders > 1 else ''}"


_COUNTERS = (
    "epochs", "ok", "unverified", "ambiguous", "unavailable", "other", "misleading", "ok_beyond_5_sigma",
    "unverified_beyond_5_sigma", "blunder_epochs", "blunders_rejected", "blunders_flagged", "blunders_missed",
    "missed_beyond_5_sigma", "detectable_epochs", "detectable_caught", "good_bearings", "good_rejected", "alarms",
)  # fmt: skip


@dataclass(frozen=True)
class IntegrityRow:
    """Counts of one case at one beacon count (``beacons = 0``: all counts together).

    Attributes
    ----------
    case : str
        :attr:`IntegrityCase.label`.
    beacons : int
    epochs, ok, unverified, ambiguous, unavailable, other : int
        Epochs, and their fixes by status (``other``: inconsistent, not converged, no position...).
    misleading : int
        ``ok`` fixes whose error exceeds 5 of their sigma and their protection level.
    ok_beyond_5_sigma, unverified_beyond_5_sigma : int
        ``ok`` and ``unverified`` fixes whose error exceeds 5 of their sigma (protection level aside).
    blunder_epochs, blunders_rejected, blunders_flagged, blunders_missed : int
        Epochs with blunders; of those, every blunder rejected; not all rejected but the fix not
        ``ok``; an ``ok`` fix with a blunder used.
    missed_beyond_5_sigma : int
        Of the missed ones, those whose error exceeds 5 of their sigma.
    detectable_epochs, detectable_caught : int
        Blunder epochs whose blunders the tests detect with probability ``1 - p_md`` (linearised at
        the truth: :func:`~optiloc.solve.protection.fault_detectable`), and those of them rejected or
        flagged (a reflection seen nearly along its beacon's line of sight is no blunder a test
        could see).
    good_bearings, good_rejected : int
        Bearings that are not blunders, and those of them rejected.
    alarms : int
        Clean epochs whose fix rejected a bearing or is ``inconsistent``.
    """

    case: str
    beacons: int
    epochs: int
    ok: int
    unverified: int
    ambiguous: int
    unavailable: int
    other: int
    misleading: int
    ok_beyond_5_sigma: int
    unverified_beyond_5_sigma: int
    blunder_epochs: int
    blunders_rejected: int
    blunders_flagged: int
    blunders_missed: int
    missed_beyond_5_sigma: int
    detectable_epochs: int
    detectable_caught: int
    good_bearings: int
    good_rejected: int
    alarms: int

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the counts, with the rates: ``misleading_per_10k``,
        ``blunders_caught_share`` (rejected or flagged), ``detectable_caught_share``, ``good_rejected_share``,
        ``alarm_rate``."""
        document = asdict(self)
        document["misleading_per_10k"] = 1e4 * self.misleading / max(self.epochs, 1)
        caught = self.blunders_rejected + self.blunders_flagged
        document["blunders_caught_share"] = caught / self.blunder_epochs if self.blunder_epochs else math.nan
        document["detectable_caught_share"] = (
            self.detectable_caught / self.detectable_epochs if self.detectable_epochs else math.nan
        )
        document["good_rejected_share"] = self.good_rejected / max(self.good_bearings, 1)
        clean = self.epochs - self.blunder_epochs
        document["alarm_rate"] = self.alarms / clean if clean else math.nan
        return document


def _directions_in_view(fov: FieldOfView, count: int, rng: np.random.Generator) -> FloatArray:
    """``count`` body-frame unit directions uniform over the field of view's cap."""
    widest, _ = fov.cosine_limits()
    cosine = rng.uniform(max(widest, -1.0), 1.0, count)
    azimuth = rng.uniform(0.0, 2.0 * math.pi, count)
    sine = np.sqrt(1.0 - cosine**2)
    return np.column_stack([sine * np.cos(azimuth), sine * np.sin(azimuth), cosine])


def _epochs(
    room: IntegrityRoom, case: IntegrityCase, count: int, rng: np.random.Generator
) -> Iterator[tuple[Bearings, FloatArray, Rotation, frozenset[str], bool]]:
    """``count`` epochs: bearings, true position, true rotation, the ids whose bearings are blunders,
    and whether the tests would detect them (:func:`~optiloc.solve.protection.fault_detectable`;
    false without blunders)."""
    fov = FieldOfView.from_degrees(room.fov_deg)
    sigma = math.radians(room.sigma_deg)
    low, high = np.array(room.low_m), np.array(room.high_m)
    fewest, most = room.beacon_counts
    drawn = 0
    while drawn < count:
        point = rng.uniform(low, high)
        turn = tilted_orientations(1, math.radians(room.max_tilt_deg), rng)[0]
        exact = body_directions(point, room.beacons.positions, turn)
        rows = np.flatnonzero(fov.contains(exact))
        wanted = int(rng.integers(max(fewest, case.blunders + 1), most + 1))
        if len(rows) < wanted:
            continue
        rows = np.sort(rng.choice(rows, wanted, replace=False))
        directions = perturb_directions(exact[rows], sigma, rng)
        bad = rng.choice(wanted, case.blunders, replace=False) if case.blunders else np.zeros(0, dtype=np.intp)
        faulty = exact[rows].copy()  # noise-free, blunders in
        if case.kind == "reflection" and len(bad):
            ghosts = reflection_points(room.beacons.positions[rows[bad]], rng)
            faulty[bad] = body_directions(point, ghosts, turn)
            directions[bad] = perturb_directions(faulty[bad], sigma, rng)
        elif len(bad):
            directions[bad] = faulty[bad] = _directions_in_view(fov, len(bad), rng)
        ids = [room.beacons.ids[k] for k in rows]
        drawn += 1
        detectable = len(bad) > 0 and fault_detectable(
            room.beacons.positions[rows], faulty, np.full(wanted, sigma**-2), point, turn.as_matrix(),
            known=case.solver == "aoa", false_alarm=CONSISTENCY_ALPHA,
        )  # fmt: skip
        yield Bearings(ids, directions, sigma), point, turn, frozenset(ids[k] for k in bad), detectable


def _count_chunk(room: IntegrityRoom, case: IntegrityCase, count: int, seed: int) -> NDArray[np.int64]:
    """Counters ``(most + 1, len(_COUNTERS))`` of ``count`` epochs, row ``k`` for ``k`` beacons."""
    rng = np.random.default_rng(seed)
    solver = INTEGRITY_SOLVERS[case.solver]
    counts = np.zeros((room.beacon_counts[1] + 1, len(_COUNTERS)), dtype=np.int64)
    column = {name: k for k, name in enumerate(_COUNTERS)}
    for bearings, truth, turn, blunders, detectable in _epochs(room, case, count, rng):
        fix = solver(bearings, room.beacons, turn)
        row = counts[len(bearings.ids)]
        row[column["epochs"]] += 1
        status = fix.status.value
        row[column[status if status in column else "other"]] += 1
        error = float(np.linalg.norm(fix.position_m - truth)) if fix.status.has_position else math.nan
        sigma = math.sqrt(float(np.trace(fix.covariance_m2))) if fix.status.has_position else math.nan
        beyond = error > MISLEADING_SIGMAS * sigma
        if fix.ok:
            row[column["ok_beyond_5_sigma"]] += beyond
            row[column["misleading"]] += beyond and error > fix.protection_level_m
        elif fix.status is FixStatus.UNVERIFIED:
            row[column["unverified_beyond_5_sigma"]] += beyond
        rejected = set(fix.rejected_ids)
        good = len(bearings.ids) - len(blunders)
        row[column["good_bearings"]] += good
        row[column["good_rejected"]] += len(rejected - blunders)
        if blunders:
            row[column["blunder_epochs"]] += 1
            row[column["detectable_epochs"]] += detectable
            if blunders <= rejected or not fix.ok:
                row[column["blunders_rejected" if blunders <= rejected else "blunders_flagged"]] += 1
                row[column["detectable_caught"]] += detectable
            else:
                row[column["blunders_missed"]] += 1
                row[column["missed_beyond_5_sigma"]] += beyond
        elif rejected or fix.status is FixStatus.INCONSISTENT:
            row[column["alarms"]] += 1
    return counts


def integrity_monte_carlo(
    cases: list[IntegrityCase],
    epochs: int,
    *,
    room: IntegrityRoom = INTEGRITY_ROOM,
    seed: int = 0,
    workers: int | None = None,
    on_progress: Callable[[int, int], None] | None = None,
) -> list[IntegrityRow]:
    """Run every case over ``epochs`` epochs and count its fixes (module docstring).

    Parameters
    ----------
    cases : list of IntegrityCase
    epochs : int
        Epochs per case.
    room : IntegrityRoom
    seed : int
        The same seed gives the same counts, whatever the number of workers.
    workers : int, optional
        Processes (default: the CPUs); 1 runs in this process.
    on_progress : callable, optional
        Called with ``(epochs done, epochs in all)`` as chunks finish.

    Returns
    -------
    list of IntegrityRow
        Per case: one row per beacon count with epochs, then the total (``beacons = 0``).
    """
    if epochs < 1:
        raise InputError(f"epochs per case must be at least 1, got {epochs}")
    tasks = [
        (index, room, case, min(_CHUNK, epochs - start), seed + 7919 * index + start)
        for index, case in enumerate(cases)
        for start in range(0, epochs, _CHUNK)
    ]
    totals = [np.zeros((room.beacon_counts[1] + 1, len(_COUNTERS)), dtype=np.int64) for _ in cases]
    done, everything = 0, epochs * len(cases)
    pool_size = workers or os.cpu_count() or 1

    def collect(index: int, count: int, counts: NDArray[np.int64]) -> None:
        nonlocal done
        totals[index] += counts
        done += count
        if on_progress is not None:
            on_progress(done, everything)

    if pool_size == 1:
        for index, chosen_room, case, count, task_seed in tasks:
            collect(index, count, _count_chunk(chosen_room, case, count, task_seed))
    else:
        # spawned, not forked: the solvers' compiled thread pool does not survive a fork
        with ProcessPoolExecutor(pool_size, mp_context=get_context("spawn")) as pool:
            futures = [
                (index, count, pool.submit(_count_chunk, r, case, count, s)) for index, r, case, count, s in tasks
            ]
            for index, count, future in futures:
                collect(index, count, future.result())
    rows: list[IntegrityRow] = []
    for case, counts in zip(cases, totals, strict=True):
        for beacons in range(len(counts)):
            if counts[beacons, 0]:
                rows.append(IntegrityRow(case.label, beacons, *(int(v) for v in counts[beacons])))
        rows.append(IntegrityRow(case.label, 0, *(int(v) for v in counts.sum(axis=0))))
    return rows


def run_document(rows: list[IntegrityRow], epochs: int, seed: int) -> dict[str, Any]:
    """A run as JSON: its rows (:meth:`IntegrityRow.as_dict`), the epochs per case and the seed, and
    when, where and with what it ran."""
    return {"format": FORMAT, **provenance(), "epochs_per_case": epochs, "seed": seed,
            "rows": [row.as_dict() for row in rows]}  # fmt: skip


def load_integrity(path: str | Path) -> tuple[dict[str, Any], list[IntegrityRow]]:
    """A saved run (``optiloc integrity --save``): its document and its rows.

    Raises
    ------
    FileFormatError
        Not a saved integrity run, naming the field.
    """
    file_path = Path(path)
    document = parse_document(file_path, read_text(file_path), "json")
    if not isinstance(document, dict) or document.get("format") != FORMAT:
        raise FileFormatError(file_path, "format", f"expected {FORMAT!r}: a file saved by optiloc integrity --save")
    entries = document.get("rows")
    if not isinstance(entries, list) or not entries:
        raise FileFormatError(file_path, "rows", "expected a list of rows")
    fields = IntegrityRow.__dataclass_fields__
    rows = []
    for index, entry in enumerate(entries):
        if not isinstance(entry, dict):
            raise FileFormatError(file_path, f"rows[{index}]", "expected a mapping")
        missing = [name for name in fields if name not in entry]
        if missing:
            raise FileFormatError(file_path, f"rows[{index}]", f"missing {', '.join(missing)}")
        values = {name: entry[name] for name in fields}
        if not isinstance(values["case"], str) or not all(
            isinstance(values[name], int) and not isinstance(values[name], bool) and values[name] >= 0
            for name in fields if name != "case"
        ):  # fmt: skip
            raise FileFormatError(file_path, f"rows[{index}]", "expected a case name and counts (whole numbers >= 0)")
        rows.append(IntegrityRow(**values))
    return document, rows
