"""Benchmarks of the analyses: DOP maps and paper 002's TDOA solver."""

from __future__ import annotations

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
