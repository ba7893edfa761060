"""The compiled kernels a common run uses, compiled ahead of their first use (``optiloc compile``).

numba compiles a kernel the first time it is called and caches the machine code on disk; in a fresh
environment the first fix would wait half a minute, the first exhaustive ADOA search another, and the
first DOP map or video a few seconds each. :func:`compile_kernels` pays that once, at install time
(``make`` runs it): it solves a small problem with every public solver (one epoch, one with a blunder,
a batch), an RSS epoch, the integrity test, a DOP map and a short video, so that the signatures
compiled are the ones real calls use. The tasks run in parallel processes (numba compiles in one
thread), in two phases (:data:`PHASES`); their results are the cache on disk. Not covered: the spot
kernels of 16-bit, float and colour planes (a second or two each, on first use).
"""

from __future__ import annotations

import math
import os
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from optiloc.errors import InputError

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation

    from optiloc.beacons import BeaconMap
    from optiloc.bearings import Bearings

__all__ = ["COARSE", "PHASES", "TASKS", "compile_kernels"]


def _problem() -> tuple[BeaconMap, Rotation, Bearings, NDArray[np.float64], NDArray[np.float64]]:
    """A 3 x 3 grid, a tilted receiver's bearings, and ``PARALLEL_FROM`` receiver points and their
    noise-free level bearings."""
    from scipy.spatial.transform import Rotation

    from optiloc.beacons import grid_layout
    from optiloc.simulate import body_directions, simulate_bearings
    from optiloc.solve._kernels import PARALLEL_FROM

    beacons = grid_layout(3, 3, 0.5, 1.25, center=(0.5, 0.5))
    turn = Rotation.from_euler("xyz", [3.0, -2.0, 30.0], degrees=True)
    epoch = simulate_bearings(np.array([0.4, 0.6, 0.3]), beacons, orientation=turn, rng=0)
    points = np.random.default_rng(0).uniform([0.1, 0.1, 0.1], [0.9, 0.9, 0.6], (PARALLEL_FROM, 3))
    return beacons, turn, epoch, points, body_directions(points, beacons.positions)


COARSE: dict[str, dict[str, float]] = {"adoa-grid": {"step_m": 0.1}}
"""Options by solver: the exhaustive search on a 10 cm grid, whose cost is the search, not its kernels
(10^3 times fewer points than its 1 cm default)."""


def _one_epoch(name: str) -> None:
    """Solver ``name`` on a clean epoch and on one with a blunder, which takes the fault-exclusion path."""
    from optiloc.bearings import Bearings
    from optiloc.solve import BEARING_METHODS

    beacons, turn, epoch, _, _ = _problem()
    method = BEARING_METHODS[name]
    options: dict[str, object] = {"orientation": turn} if method.needs_orientation else {}
    options |= COARSE.get(name, {})
    method.single(epoch, beacons, **options)
    directions = epoch.directions.copy()
    directions[0] = directions[1]  # one bearing points at another beacon: a misidentified light
    method.single(Bearings(epoch.ids, directions, epoch.sigma_rad), beacons, **options)


def _batch(name: str) -> None:
    """Solver ``name``'s batch form on ``PARALLEL_FROM`` epochs (its parallel kernels)."""
    from optiloc.solve import BEARING_METHODS

    beacons, _, _, _, batch = _problem()
    sigma = np.full(batch.shape[:2], math.radians(1.0))
    BEARING_METHODS[name].batch(beacons.positions, batch, sigma, **COARSE.get(name, {}))  # level receivers


def _rss() -> None:
    """The RSS solver, with its height known and with the tilt estimated."""
    from optiloc.rss import simulate_rss
    from optiloc.solve import rss

    beacons, _, _, points, _ = _problem()
    for epoch in simulate_rss(beacons, points[:1]):
        rss(epoch, beacons)
        rss(epoch, beacons, height_m=0.3, estimate_tilt=True)


def _integrity() -> None:
    """Whether a blunder is detectable (the internal reliability), orientation known and not."""
    from optiloc.solve.protection import fault_detectable

    beacons, _, _, points, batch = _problem()
    weights = np.ones(len(beacons.positions))
    for known in (True, False):
        fault_detectable(beacons.positions, batch[0], weights, points[0], np.eye(3), known=known, false_alarm=1e-3)


def _dop() -> None:
    """A DOP map in both noise conventions."""
    from optiloc.dop import dop

    beacons, _, _, points, _ = _problem()
    for convention in ("azimuth-polar", "isotropic"):
        dop(points, beacons, convention=convention)


def _video() -> None:
    """The default scene rendered (its noise) to one window of H.264 and located (spots and tracks)."""
    from optiloc.locate import locate_video
    from optiloc.render import render_clip
    from optiloc.scene import default_scene

    scene = default_scene()
    plan = scene.temporal_plan
    with tempfile.TemporaryDirectory() as folder:
        clip = render_clip(scene, Path(folder) / "warm.mp4", plan.frames)
        for _ in locate_video(clip, scene.beacons, scene.camera, plan, hop_s=scene.hop_s):
            pass


def _tasks() -> dict[str, tuple[Callable[..., None], tuple[str, ...]]]:
    from optiloc.solve import BEARING_METHODS

    tasks: dict[str, tuple[Callable[..., None], tuple[str, ...]]] = {
        "aoa epoch": (_one_epoch, ("aoa",)),
        "dop": (_dop, ()),
        "rss": (_rss, ()),
        "integrity": (_integrity, ()),
        "aoa batch": (_batch, ("aoa",)),
        "adoa-grid batch": (_batch, ("adoa-grid",)),
        "adoa-grid epoch": (_one_epoch, ("adoa-grid",)),
        "video": (_video, ()),
    }
    for name in BEARING_METHODS:
        tasks.setdefault(f"{name} epoch", (_one_epoch, (name,)))
        tasks.setdefault(f"{name} batch", (_batch, (name,)))
    return tasks


_FIRST = ("aoa epoch", "dop", "rss")
PHASES = (_FIRST, tuple(name for name in _tasks() if name not in _FIRST))
"""The compilation tasks by name, in two phases run one after the other, each task in the order it
starts: the first AOA epoch (clean and with a blunder) compiles the verdict and the exclusion every
solver shares, beside the DOP and RSS kernels, which share nothing with it; then the two parallel
kernels (the solvers' batches and the exhaustive search's) compile side by side, the rest loading the
shared kernels from the cache (tasks of one phase that share a kernel may both compile it)."""
TASKS = PHASES[0] + PHASES[1]


def _timed(name: str) -> tuple[str, float]:
    function, arguments = _tasks()[name]
    start = time.perf_counter()
    function(*arguments)
    return name, time.perf_counter() - start


def compile_kernels(progress: Callable[[str], None] | None = None, processes: int | None = None) -> dict[str, float]:
    """Compile (or load from the cache) every kernel; seconds per task by its name, and ``"wall"``.

    ``processes`` (default: up to two, one per core) run the tasks; 1 runs them in this process.
    """
    if processes is None:
        processes = min(2, os.cpu_count() or 1)
    if processes < 1:
        raise InputError(f"processes must be at least 1, got {processes}")
    start = time.perf_counter()
    seconds: dict[str, float] = {}
    if progress is not None:
        progress(f"compiling the kernels: {len(TASKS)} tasks in {processes} process{'es' if processes > 1 else ''}")

    def done(name: str, took: float) -> None:
        seconds[name] = took
        if progress is not None:
            progress(f"compiling the kernels: {len(seconds)} of {len(TASKS)} tasks ({name} took {took:.0f} s)")

    if processes == 1:
        for name in TASKS:
            done(*_timed(name))
    else:  # spawned: numba's threads do not survive a fork
        with ProcessPoolExecutor(processes, mp_context=get_context("spawn")) as pool:
            try:
                for phase in PHASES:
                    for future in as_completed([pool.submit(_timed, name) for name in phase]):
                        done(*future.result())
            except BaseException:
                pool.shutdown(cancel_futures=True)  # a failed task (or ^C) stops the queued ones
                raise
    seconds["wall"] = time.perf_counter() - start
    return seconds
