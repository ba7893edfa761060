"""The benchmark suite behind ``optiloc bench``.

Each benchmark measures optiloc's way and a baseline in the same process (median of several
repeats) and reports their ratio, so the numbers mean the same on any machine. Later areas register
their own benchmarks with :func:`benchmark`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from optiloc.beacons import cell_layout, cell_vertices
from optiloc.dop import Convention, dop, dop_per_point_loop
from optiloc.errors import InputError

__all__ = ["BENCHMARKS", "BenchRow", "benchmark", "median_seconds", "run_benchmarks"]


@dataclass(frozen=True)
class BenchRow:
    """One measurement: ``value`` of optiloc, ``baseline`` of the reference, ``ratio = value / baseline``
    (larger is better for rates)."""

    name: str
    value: float
    unit: str
    baseline: float
    baseline_name: str
    ratio: float

    def as_dict(self) -> dict[str, Any]:
        """Plain dict (JSON-ready)."""
        return asdict(self)


Benchmark = Callable[[int], list[BenchRow]]
BENCHMARKS: dict[str, Benchmark] = {}
"""Registered benchmarks by name; each takes the number of repeats."""


def benchmark(name: str) -> Callable[[Benchmark], Benchmark]:
    """Register a benchmark function under ``name``."""

    def register(function: Benchmark) -> Benchmark:
        BENCHMARKS[name] = function
        return function

    return register


def median_seconds(function: Callable[[], object], repeats: int) -> float:
    """Median wall-clock time [s] of ``repeats`` calls of ``function`` (after one warm-up call)."""
    function()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


@benchmark("dop")
def _bench_dop(repeats: int) -> list[BenchRow]:
    """DOP over 10^6 receiver points x 6 beacons (hexagon cell) against a per-point ``inv`` loop."""
    rng = np.random.default_rng(7)
    beacons = cell_layout("hexagon", 1.0, 1.0).positions
    low, high = cell_vertices("hexagon", 1.0).min(axis=0), cell_vertices("hexagon", 1.0).max(axis=0)
    n_points, n_loop = 1_000_000, 2_000
    points = np.column_stack([rng.uniform(low, high, size=(n_points, 2)), np.zeros(n_points)])
    rows = []
    for convention in Convention:

        def vectorized(c: Convention = convention) -> object:
            return dop(points, beacons, convention=c)

        def loop(c: Convention = convention) -> object:
            return dop_per_point_loop(points[:n_loop], beacons, c)

        fast = median_seconds(vectorized, repeats)
        slow = median_seconds(loop, max(1, repeats // 2))
        check = dop(points[:n_loop], beacons, convention=convention).dop
        if not np.allclose(check, dop_per_point_loop(points[:n_loop], beacons, convention), rtol=1e-9):
            raise RuntimeError(f"dop ({convention}) disagrees with the per-point loop")
        value, baseline = n_points / fast, n_loop / slow
        rows.append(
            BenchRow(
                name=f"dop {convention.value}, 1e6 points x 6 beacons",
                value=value,
                unit="points/s",
                baseline=baseline,
                baseline_name="per-point loop, numpy.linalg.inv",
                ratio=value / baseline,
            )
        )
    return rows


def run_benchmarks(repeats: int = 5, only: Iterable[str] | None = None) -> list[BenchRow]:
    """Run the registered benchmarks (all, or those named in ``only``) and return their rows."""
    if repeats < 1:
        raise InputError(f"repeats must be at least 1, got {repeats}")
    names = list(BENCHMARKS) if only is None else list(only)
    unknown = [name for name in names if name not in BENCHMARKS]
    if unknown:
        raise InputError(
            f"unknown benchmark(s) {', '.join(unknown)}; expected some of {', '.join(BENCHMARKS)}"
        )
    return [row for name in names for row in BENCHMARKS[name](repeats)]
