"""Benchmarks of the analyses: DOP maps and paper 002's TDOA solver."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from optiloc.beacons import cell_layout, cell_vertices
from optiloc.bench.registry import BenchRow, benchmark, median_seconds, one_core_seconds
from optiloc.dop import Convention, dop, dop_per_point_loop

__all__: list[str] = []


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
            BenchRow.rate(
                f"dop {convention.value}, 1e6 points x 6 beacons",
                value,
                "points/s",
                baseline,
                "per-point loop, numpy.linalg.inv",
            )
        )
    isotropic = next(row.value for row in rows if row.name.startswith("dop isotropic"))
    one, threads = one_core_seconds(lambda: dop(points, beacons, convention=Convention.ISOTROPIC), repeats)
    rows.append(
        BenchRow.rate(f"dop isotropic on {threads} cores, 1e6 points x 6 beacons", isotropic, "points/s",
                      n_points / one, "1 core")
    )  # fmt: skip
    return rows


@benchmark("tdoa")
def _bench_tdoa(repeats: int) -> list[BenchRow]:
    """Paper 002's two-photodiode TDOA: the exact conic intersection against a general least-squares
    solver started at the room's centre (what one would write without it), on the same 100 points."""
    from scipy.optimize import least_squares

    from optiloc.photodiode import paper_scenario
    from optiloc.solve.tdoa import distance_differences, solve_tdoa

    scenario = paper_scenario()
    leds, receiver = scenario.leds_m, scenario.receiver
    rng = np.random.default_rng(5)
    points = rng.uniform(0.05, 4.95, (100, 2))
    measured = distance_differences(points, leds, receiver)

    def exact() -> list[Any]:
        return [solve_tdoa(d, leds, receiver, room_m=scenario.bounds, prior_m=(2.5, 2.5)) for d in measured]

    def residual(point: Any, target: Any) -> Any:
        return distance_differences(point, leds, receiver) - target

    def general() -> list[Any]:
        return [least_squares(residual, (2.5, 2.5), args=(d,)).x for d in measured]

    fixed, searched = exact(), general()
    exact_s = median_seconds(exact, repeats) / len(points)
    general_s = median_seconds(general, repeats) / len(points)
    right_exact = np.mean([f.status.has_position and np.linalg.norm(f.position_m[:2] - p) < 1e-6
                           for f, p in zip(fixed, points, strict=True)])  # fmt: skip
    right_general = np.mean([np.linalg.norm(x - p) < 1e-6 for x, p in zip(searched, points, strict=True)])
    seen = np.mean([
        f.status.has_position and min(np.linalg.norm(c[:2] - p) for c in (f.position_m, *f.alternatives)) < 1e-6
        for f, p in zip(fixed, points, strict=True)
    ])  # fmt: skip
    return [
        BenchRow.better_when_lower(
            "tdoa single fix, 2 LEDs", 1e6 * exact_s, "us", 1e6 * general_s, "scipy least_squares from the centre"
        ),
        BenchRow.rate(
            "tdoa true crossing among the answers, 100 points", float(seen), "share", float(right_general),
            "least_squares: the true crossing found",
        ),
        BenchRow.rate(
            "tdoa true crossing chosen (prior: room centre)", float(right_exact), "share", float(right_general),
            "least_squares from the centre",
        ),
    ]  # fmt: skip


@benchmark("rss")
def _bench_rss(repeats: int) -> list[BenchRow]:
    """RSS positioning: the multi-start maximum likelihood against scipy's ``least_squares`` started at
    the LEDs' centroid 1.5 m below them (what one would write without it), on the same 100 noisy epochs
    of six LEDs (1 % per reading, the height unknown); and with three LEDs, where two positions often fit,
    how often the true one is among the answers."""
    from scipy.optimize import least_squares

    from optiloc.beacons import BeaconMap
    from optiloc.rss import RssEpoch, RssModel, rss_prediction, simulate_rss
    from optiloc.solve import rss

    rng = np.random.default_rng(9)
    leds = np.array([[x, y, 2.8] for x in (1.0, 3.0, 5.0) for y in (1.0, 3.0)])
    ids = tuple(f"L{k + 1}" for k in range(len(leds)))
    beacons = BeaconMap(ids, leds)
    gains = rng.uniform(0.8, 1.2, len(leds))
    model = RssModel(gains=dict(zip(ids, gains, strict=True)), relative_sigma=0.01)
    points = rng.uniform([0.0, 0.0, 0.0], [6.0, 4.0, 1.2], (100, 3))
    epochs = simulate_rss(beacons, points, model, rng=rng)
    orders = np.ones(len(leds))
    start = np.array([*leds[:, :2].mean(axis=0), leds[:, 2].min() - 1.5])

    def residual(position: Any, epoch: Any, rows: Any) -> Any:
        predicted = rss_prediction(leds[rows], position, gains[rows], orders[rows])
        return (epoch.rss - predicted) / (0.01 * epoch.rss)

    def ours(subset: Any = epochs) -> list[Any]:
        return [rss(epoch, beacons, model=model) for epoch in subset]

    def general(subset: Any = epochs, rows: Any = slice(None)) -> list[Any]:
        return [least_squares(residual, start, args=(epoch, rows)).x for epoch in subset]

    fixes, found = ours(), general()
    ours_s = median_seconds(ours, repeats) / len(epochs)
    general_s = median_seconds(general, repeats) / len(epochs)
    bound = float(np.mean([np.trace(f.covariance_m2) for f in fixes]))
    ours_rms = float(np.sqrt(np.mean([np.sum((f.position_m - p) ** 2) for f, p in zip(fixes, points, strict=True)])))
    general_rms = float(np.sqrt(np.mean(np.sum((np.array(found) - points) ** 2, axis=1))))
    few = [RssEpoch(ids[:3], e.rss[:3], np.nan, truth_m=e.truth_m) for e in simulate_rss(beacons, points, model,
                                                                                          noise=False)]  # fmt: skip
    three = [rss(epoch, beacons, model=model) for epoch in few]
    among = float(np.mean([
        bool(f.status.has_position and min(np.linalg.norm(c - p) for c in (f.position_m, *f.alternatives)) < 1e-6)
        for f, p in zip(three, points, strict=True)
    ]))  # fmt: skip
    single = float(
        np.mean([np.linalg.norm(x - p) < 1e-6 for x, p in zip(general(few, slice(0, 3)), points, strict=True)])
    )
    return [
        BenchRow.better_when_lower(
            "rss single fix, 6 LEDs, height unknown", 1e6 * ours_s, "us", 1e6 * general_s,
            "scipy least_squares from the centroid",
        ),
        BenchRow.better_when_lower(
            "rss RMS error / CRB, 6 LEDs", ours_rms / math.sqrt(bound), "x CRB", general_rms / math.sqrt(bound),
            "least_squares",
        ),
        BenchRow.rate(
            "rss true position among the answers, 3 LEDs, noise-free", among, "share", single,
            "least_squares: the true position found",
        ),
    ]  # fmt: skip


@benchmark("sweep")
def _bench_sweep(repeats: int) -> list[BenchRow]:
    """A design sweep of 200 points (2 layouts x 5 densities x 2 ceiling heights x 10 fields of view
    over an 8 x 6 m room, 400 Monte Carlo receivers a point) on two Dask workers against the same sweep
    in one process, single-threaded as each worker is (one worker's work, without Dask; numba's two
    threads measured no faster on these 400-epoch batches); the three tables must be identical. Two
    ways: a local cluster started for the sweep and shut down after it (what ``optiloc sweep --workers
    2`` costs), and a cluster already running in processes of its own (``dask scheduler`` and ``dask
    worker``, as ``--scheduler`` uses: the scaling alone). Five rounds, each running all three in turn
    (a slow spell of the machine hits all; this machine's speed wanders by 30 % over minutes), the
    fastest of each."""
    import json
    import time

    import numba

    from optiloc.sweep import run_sweep, sweep_grid

    points = sweep_grid(["square", "hexagon"], [0.8, 1.0, 1.2, 1.4, 1.6], [2.6, 3.0],
                        [90, 100, 110, 120, 130, 140, 150, 160, 170, 180], [1.0], area=(0.0, 0.0, 8.0, 6.0),
                        trials=400)  # fmt: skip
    seconds: dict[str, list[float]] = {"serial": [], "started": [], "running": []}
    tables: dict[str, str] = {}

    def timed(name: str, **options: Any) -> None:
        threads = numba.get_num_threads()
        if name == "serial":
            numba.set_num_threads(1)
        try:
            started = time.perf_counter()
            rows = run_sweep(points, **options)
            seconds[name].append(time.perf_counter() - started)
        finally:
            numba.set_num_threads(threads)
        tables[name] = json.dumps(rows)  # NaN rows compare equal as JSON text

    from optiloc._parallel import separate_cluster

    with separate_cluster(2) as address:
        run_sweep(points[:2])  # not timed: compilation and caches of this process
        run_sweep(points[:4], scheduler=address)  # not timed: the running workers' imports and caches
        for _ in range(5):
            timed("serial")
            timed("started", workers=2)
            timed("running", scheduler=address)
    if len(set(tables.values())) != 1:
        raise RuntimeError("the sweep on Dask gave another table than the serial one")
    serial_s, parallel_s, running_s = (min(seconds[name]) for name in ("serial", "started", "running"))
    return [
        BenchRow.rate(f"sweep on 2 Dask workers, {len(points)} design points", len(points) / parallel_s, "points/s",
                      len(points) / serial_s, "the same sweep in 1 process, 1 thread"),
        BenchRow.rate(f"sweep on a running 2-worker cluster, {len(points)} design points", len(points) / running_s,
                      "points/s", len(points) / serial_s, "the same sweep in 1 process, 1 thread"),
    ]  # fmt: skip
