"""The benchmark suite behind ``optiloc bench``.

Each benchmark measures optiloc's way and a baseline in the same process and reports their ratio, so
the numbers mean the same on any machine: the solvers on realistic distributions of epochs against
OpenCV, numpy and scipy (``solve``) and against paper 000's methods (``paper``), DOP maps (``dop``),
the TDOA solver (``tdoa``), the video pipeline against decoding alone (``video``) and its memory
(``memory``), and random phone photos located as a user would (``photo``). Runs can be saved and
compared (:mod:`optiloc.bench.history`). Areas register their benchmarks with :func:`benchmark`.
"""

from optiloc.bench import analyses, photos, pipeline, solvers, tracking  # noqa: F401  (each registers its benchmarks)
from optiloc.bench.history import compare_runs, load_run, save_run
from optiloc.bench.registry import BENCHMARKS, BenchRow, Spread, benchmark, median_seconds, run_benchmarks

__all__ = [
    "BENCHMARKS",
    "BenchRow",
    "Spread",
    "benchmark",
    "compare_runs",
    "load_run",
    "median_seconds",
    "run_benchmarks",
    "save_run",
]
