"""Benchmark rows, the registry of benchmarks, and the timers they share."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from optiloc.errors import InputError

__all__ = [
    "BENCHMARKS",
    "BenchRow",
    "Spread",
    "benchmark",
    "median_seconds",
    "one_core_seconds",
    "per_call_seconds",
    "run_benchmarks",
]


@dataclass(frozen=True)
class Spread:
    """Median, 95th percentile and maximum of a distribution of per-call values."""

    median: float
    p95: float
    max: float

    @classmethod
    def of(cls, values: NDArray[np.float64], scale: float = 1.0) -> Spread:
        """The spread of ``values`` times ``scale`` (e.g. 1e6 for seconds -> microseconds)."""
        scaled = np.asarray(values, dtype=np.float64) * scale
        return cls(float(np.median(scaled)), float(np.percentile(scaled, 95)), float(scaled.max()))


@dataclass(frozen=True)
class BenchRow:
    """One measurement: ``value`` of optiloc and ``baseline`` of the reference, in ``unit``.

    ``ratio`` is how many times better optiloc is: ``value / baseline`` for rates (``.../s``),
    ``baseline / value`` for times and errors (:meth:`better_when_lower`). Rows timed per call over a
    distribution of inputs carry the spread of both (``value`` and ``baseline`` are then medians).
    """

    name: str
    value: float
    unit: str
    baseline: float
    baseline_name: str
    ratio: float
    spread: Spread | None = None
    baseline_spread: Spread | None = None

    @classmethod
    def rate(cls, name: str, value: float, unit: str, baseline: float, baseline_name: str) -> BenchRow:
        """A row where more is better (throughput)."""
        return cls(name, value, unit, baseline, baseline_name, value / baseline)

    @classmethod
    def better_when_lower(cls, name: str, value: float, unit: str, baseline: float, baseline_name: str) -> BenchRow:
        """A row where less is better (latency, error)."""
        return cls(name, value, unit, baseline, baseline_name, baseline / value)

    @classmethod
    def latency(cls, name: str, spread: Spread, baseline: Spread, baseline_name: str, unit: str = "us") -> BenchRow:
        """A per-call time over a distribution of inputs: the ratio of the medians."""
        return cls(name, spread.median, unit, baseline.median, baseline_name, baseline.median / spread.median,
                   spread, baseline)  # fmt: skip

    def as_dict(self) -> dict[str, Any]:
        """Plain dict (JSON-ready)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, document: dict[str, Any]) -> BenchRow:
        """The row of :meth:`as_dict` (a saved run)."""
        fields = dict(document)
        for key in ("spread", "baseline_spread"):
            if fields.get(key) is not None:
                fields[key] = Spread(**fields[key])
        return cls(**fields)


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
    function()  # not timed: numba compilation, caches, lazy imports
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def one_core_seconds(function: Callable[[], object], repeats: int) -> tuple[float, int]:
    """:func:`median_seconds` of ``function`` with numba's thread pool cut to one thread, and the
    number of threads it had (the cores the parallel loops use)."""
    import numba

    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        return median_seconds(function, repeats), threads
    finally:
        numba.set_num_threads(threads)


def per_call_seconds(
    functions: Sequence[Callable[[int], object]], count: int, repeats: int
) -> list[NDArray[np.float64]]:
    """Seconds per call of each ``function(k)`` for ``k < count``: the median over ``repeats`` rounds.

    The functions take turns on each input, so that all of them see the same state of the machine;
    each is called once on every input before timing (compilation, caches).
    """
    for function in functions:
        for k in range(count):
            function(k)
    times = np.empty((len(functions), repeats, count))
    clock = time.perf_counter
    for round_ in range(repeats):
        for k in range(count):
            for which, function in enumerate(functions):
                start = clock()
                function(k)
                times[which, round_, k] = clock() - start
    return [np.median(times[which], axis=0) for which in range(len(functions))]


def run_benchmarks(repeats: int = 5, only: Iterable[str] | None = None) -> list[BenchRow]:
    """Run the registered benchmarks (all, or those named in ``only``) and return their rows."""
    if repeats < 1:
        raise InputError(f"repeats must be at least 1, got {repeats}")
    names = list(BENCHMARKS) if only is None else list(only)
    unknown = [name for name in names if name not in BENCHMARKS]
    if unknown:
        raise InputError(f"unknown benchmark(s) {', '.join(unknown)}; expected some of {', '.join(BENCHMARKS)}")
    return [row for name in names for row in BENCHMARKS[name](repeats)]
