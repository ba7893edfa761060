"""The solvers' compiled kernels, compiled ahead of their first use (``optiloc compile``).

numba compiles a kernel the first time it is called and caches the machine code on disk; in a fresh
environment the first fix therefore waits about half a minute. :func:`compile_kernels` pays that once,
at install time (``make`` runs it), by solving a small problem with every public solver, one epoch and
a batch (and an RSS epoch), so that the signatures compiled are the ones real calls use.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np
from scipy.spatial.transform import Rotation

from optiloc.beacons import grid_layout
from optiloc.rss import simulate_rss
from optiloc.simulate import body_directions, simulate_bearings
from optiloc.solve import BEARING_METHODS, rss
from optiloc.solve._kernels import PARALLEL_FROM

__all__ = ["compile_kernels"]


def compile_kernels(progress: Callable[[str], None] | None = None) -> dict[str, float]:
    """Compile (or load from the cache) every solver kernel; seconds per step by its name."""
    beacons = grid_layout(3, 3, 0.5, 1.25, center=(0.5, 0.5))
    turn = Rotation.from_euler("xyz", [3.0, -2.0, 30.0], degrees=True)
    position = np.array([0.4, 0.6, 0.3])
    epoch = simulate_bearings(position, beacons, orientation=turn, rng=0)
    points = np.random.default_rng(0).uniform([0.1, 0.1, 0.1], [0.9, 0.9, 0.6], (PARALLEL_FROM, 3))
    batch = body_directions(points, beacons.positions)
    sigma = np.full(batch.shape[:2], math.radians(1.0))
    steps: list[tuple[str, Callable[[], object]]] = [
        ("one epoch", lambda: [m.single(epoch, beacons, **({"orientation": turn} if m.needs_orientation else {}))
                               for name, m in BEARING_METHODS.items() if name != "adoa-grid"]),
        ("batches", lambda: [m.batch(beacons.positions, batch, sigma) for name, m in BEARING_METHODS.items()
                             if name != "adoa-grid"]),
        ("rss", lambda: [(rss(epoch, beacons), rss(epoch, beacons, height_m=0.3, estimate_tilt=True))
                         for epoch in simulate_rss(beacons, points[:1])]),
    ]  # fmt: skip
    seconds = {}
    for name, step in steps:
        if progress is not None:
            progress(f"compiling the solvers: {name}")
        start = time.perf_counter()
        step()
        seconds[name] = time.perf_counter() - start
    return seconds
