"""Solver benchmarks on realistic distributions of epochs (:mod:`optiloc.bench.epochs`), against the
baselines a user would pick instead (:mod:`optiloc.bench.baselines`), and paper 000's own methods."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping

import numpy as np
from numpy.typing import NDArray

from optiloc.bench.baselines import (
    lines_of_position,
    lines_of_position_batch,
    opencv_pose,
    opencv_ransac_pose,
    scipy_aoa,
    sqpnp_then_scipy,
)
from optiloc.bench.epochs import DISTRIBUTIONS, EpochSet, draw_epochs
from optiloc.bench.registry import BenchRow, Spread, benchmark, median_seconds, one_core_seconds, per_call_seconds
from optiloc.solve import Fix, adoa, aoa, aoa_batch, pose
from optiloc.solve.core import Problem, assess_solutions

__all__ = ["EPOCHS", "crb_rms_m", "rms_error_m"]

FloatArray = NDArray[np.float64]
EPOCHS = 200
"""Epochs drawn per distribution."""
BLUNDER_SHARE = 0.2
"""Share of the epochs with reflection ghosts in the blunder distributions."""
TWO_GHOSTS = ("room",)
"""Rooms also benchmarked with two ghosts in an epoch (enough beacons in view to reject both)."""


def rms_error_m(estimates: list[FloatArray | None], truth: FloatArray) -> tuple[float, float]:
    """RMS position error [m] over the epochs with a (finite) estimate, and the share without one."""
    errors = [
        float(np.sum((e - p) ** 2))
        for e, p in zip(estimates, truth, strict=True)
        if e is not None and np.isfinite(e).all()
    ]
    return (math.sqrt(float(np.mean(errors))) if errors else math.nan), 1.0 - len(errors) / len(truth)


def crb_rms_m(epochs: EpochSet, known: bool, subset: NDArray[np.intp]) -> float:
    """RMS of the Cramer-Rao bound of the position at the true poses [m] over the epochs ``subset``,
    their ghosts left out: the best any unbiased solver can do with the true bearings (known
    orientation or not)."""
    directions, sigma = epochs.padded()
    for t in np.flatnonzero(epochs.haunted):
        sigma[t, epochs.rows(int(t))[epochs.ghost[t]]] = np.inf
    directions, sigma = directions[subset], sigma[subset]
    count = len(subset)
    rotations = np.ascontiguousarray(epochs.orientations.as_matrix()[subset])
    problem = Problem(epochs.room.beacons.positions, directions, 1.0 / sigma**2, rotations if known else None)
    yes, no = np.ones(count, dtype=bool), np.zeros(count, dtype=bool)
    assessed = assess_solutions(
        problem, epochs.positions_m[subset], rotations, known=known, converged=yes, valid=yes, ambiguous=no,
        outside=no,
    )  # fmt: skip
    return math.sqrt(float(np.nanmean(np.trace(assessed.covariance, axis1=1, axis2=2))))


def _position(fix: Fix) -> FloatArray | None:
    return fix.position_m if fix.status.has_position else None


def _latency_rows(
    label: str,
    optiloc_name: str,
    solver: Callable[[int], Fix],
    baselines: Mapping[str, Callable[[int], FloatArray | None]],
    epochs: EpochSet,
    subset: NDArray[np.intp],
    repeats: int,
    crb_m: float,
) -> list[BenchRow]:
    """Per-fix time of ``solver`` and each baseline over the epochs ``subset`` (medians, p95, max), and
    their RMS errors against the CRB."""
    functions: list[Callable[[int], object]] = [lambda k: solver(int(subset[k]))]
    functions += [lambda k, b=b: b(int(subset[k])) for b in baselines.values()]
    times = per_call_seconds(functions, len(subset), repeats)
    mine = Spread.of(times[0], 1e6)
    fixes = [solver(int(t)) for t in subset]
    truth = epochs.positions_m[subset]
    error, missing = rms_error_m([_position(f) for f in fixes], truth)
    rows = []
    for (name, baseline), spent in zip(baselines.items(), times[1:], strict=True):
        rows.append(BenchRow.latency(f"{optiloc_name} per fix, {label}", mine, Spread.of(spent, 1e6), name))
        theirs, their_missing = rms_error_m([baseline(int(t)) for t in subset], truth)
        rows.append(
            BenchRow.better_when_lower(f"{optiloc_name} RMS error / CRB, {label}", error / crb_m, "x CRB",
                                       theirs / crb_m, name)
        )  # fmt: skip
        # shares with a fix, not without: a share of 0 would make the ratio infinite
        rows.append(BenchRow(f"{optiloc_name} fixes, {label}", 1.0 - missing, "share", 1.0 - their_missing, name,
                             (1.0 - missing) / max(1.0 - their_missing, 1e-9)))  # fmt: skip
    return rows


def _ghost_rows(optiloc_name: str, solver: Callable[[int], Fix], epochs: EpochSet, label: str) -> list[BenchRow]:
    """How often every ghost of an epoch is rejected."""
    haunted = np.flatnonzero(epochs.haunted)
    caught = 0
    for t in haunted:
        rejected = solver(int(t)).rejected_ids
        caught += all(epochs.bearings[t].ids[row] in rejected for row in epochs.ghost[t])
    share = caught / max(len(haunted), 1)
    return [BenchRow.rate(f"{optiloc_name} ghosts rejected, {label}", share, "share", 1.0, "every ghost")]


def _distribution_rows(name: str, repeats: int) -> list[BenchRow]:
    """Every solver on the room ``name``: clean epochs, then epochs of which some carry a ghost (two in
    the rooms of :data:`TWO_GHOSTS`)."""
    rows = _set_rows(draw_epochs(name, EPOCHS, seed=7), repeats)
    rows += _set_rows(draw_epochs(name, EPOCHS, blunder_share=BLUNDER_SHARE, seed=11), repeats)
    if name in TWO_GHOSTS:
        rows += _set_rows(draw_epochs(name, EPOCHS, blunder_share=BLUNDER_SHARE, ghosts=2, seed=13), repeats)
    return rows


def _set_rows(epochs: EpochSet, repeats: int) -> list[BenchRow]:
    beacons = epochs.room.beacons
    sigma = math.radians(epochs.room.sigma_deg)
    rotations = [epochs.orientations[t] for t in range(len(epochs))]
    world = [beacons.positions[epochs.rows(t)] for t in range(len(epochs))]
    body = [b.directions for b in epochs.bearings]
    room_frame = [np.ascontiguousarray(d @ r.as_matrix().T) for r, d in zip(rotations, body, strict=True)]
    ghosts, clean = np.flatnonzero(epochs.haunted), np.flatnonzero(~epochs.haunted)
    label = f"{epochs.name} ({int(np.median(epochs.in_view))} in view)"

    def aoa_fix(t: int) -> Fix:
        return aoa(epochs.bearings[t], beacons, orientation=rotations[t])

    def pose_fix(t: int) -> Fix:
        return pose(epochs.bearings[t], beacons)

    def adoa_fix(t: int) -> Fix:
        return adoa(epochs.bearings[t], beacons)

    def numpy_aoa(t: int) -> FloatArray:
        return lines_of_position(world[t], room_frame[t])

    def least_squares_aoa(t: int) -> FloatArray:
        return scipy_aoa(world[t], room_frame[t])

    def sqpnp(t: int) -> FloatArray | None:
        return opencv_pose(world[t], body[t])

    def ransac(t: int) -> FloatArray | None:
        return opencv_ransac_pose(world[t], body[t], sigma)

    def least_squares_pose(t: int) -> FloatArray | None:
        return sqpnp_then_scipy(world[t], body[t])

    def crbs(subset: NDArray[np.intp]) -> tuple[float, float]:
        return crb_rms_m(epochs, True, subset), crb_rms_m(epochs, False, subset)

    free = (("pose", pose_fix), ("adoa", adoa_fix))
    rows: list[BenchRow] = []
    clean_known, clean_free = crbs(clean)
    if not len(ghosts):
        closed_forms = {
            "numpy closed form (lines of position)": numpy_aoa,
            "scipy least_squares (LM)": least_squares_aoa,
        }
        rows += _latency_rows(label, "aoa", aoa_fix, closed_forms, epochs, clean, repeats, clean_known)
        pnp = {"OpenCV SQPnP + LM": sqpnp, "OpenCV SQPnP + scipy least_squares": least_squares_pose}
        for method, solver in free:
            rows += _latency_rows(label, method, solver, pnp, epochs, clean, repeats, clean_free)
        return rows + _batch_rows(label, epochs, repeats)
    count = epochs.ghost.shape[1]
    ghost_label = f"{label}, {count} ghost{'s' if count > 1 else ''}"
    spared = f"{label}, clean epochs beside {count} ghost{'s' if count > 1 else ''}"
    ghost_known, ghost_free = crbs(ghosts)
    numpy_only = {"numpy closed form": numpy_aoa}
    rows += _latency_rows(ghost_label, "aoa", aoa_fix, numpy_only, epochs, ghosts, repeats, ghost_known)
    rows += _ghost_rows("aoa", aoa_fix, epochs, ghost_label)
    for method, solver in free:
        ransacs = {"OpenCV solvePnPRansac": ransac}
        rows += _latency_rows(ghost_label, method, solver, ransacs, epochs, ghosts, repeats, ghost_free)
        rows += _latency_rows(spared, method, solver, {"OpenCV SQPnP + LM": sqpnp}, epochs, clean, 1, clean_free)
        rows += _ghost_rows(method, solver, epochs, ghost_label)
    return rows


def _batch_rows(label: str, epochs: EpochSet, repeats: int) -> list[BenchRow]:
    """``aoa_batch`` against numpy's vectorised closed form on the same epochs (repeated to 20,000),
    and on both cores against one."""
    directions, sigma = epochs.padded()
    copies = math.ceil(20_000 / len(epochs))
    body = np.tile(directions, (copies, 1, 1))
    sigmas = np.tile(sigma, (copies, 1))
    rotations = np.tile(epochs.orientations.as_matrix(), (copies, 1, 1))
    from scipy.spatial.transform import Rotation

    orientation = Rotation.from_matrix(rotations)
    room_frame = np.einsum("tij,tnj->tni", rotations, body)
    used = np.isfinite(sigmas)
    beacons = epochs.room.beacons.positions
    count = len(body)

    def optiloc_batch() -> object:
        return aoa_batch(beacons, body, sigmas, orientation=orientation)

    def numpy_batch() -> object:
        return lines_of_position_batch(beacons, room_frame, used)

    both = median_seconds(optiloc_batch, repeats)
    baseline = median_seconds(numpy_batch, repeats)
    one, threads = one_core_seconds(optiloc_batch, repeats)
    vectorised = "numpy closed form, vectorised"
    return [
        BenchRow.rate(f"aoa batch, {label}", count / both, "fixes/s", count / baseline, vectorised),
        BenchRow.rate(f"aoa batch on {threads} cores, {label}", count / both, "fixes/s", count / one, "1 core"),
    ]


@benchmark("solve")
def _bench_solve(repeats: int) -> list[BenchRow]:
    """Every solver on each realistic distribution, with and without blunders."""
    return [row for name in DISTRIBUTIONS for row in _distribution_rows(name, repeats)]


@benchmark("paper")
def _bench_paper(repeats: int) -> list[BenchRow]:
    """optiloc's solvers against paper 000's own methods on its geometry (9 beacons, 1 m^3, 1 deg)."""
    from scipy.spatial.transform import Rotation

    from optiloc.montecarlo import EXPERIMENT_BOUNDS, experiment_beacons
    from optiloc.simulate import body_directions, perturb_directions, simulate_bearings
    from optiloc.solve import adoa_batch, adoa_grid, adoa_grid_batch, aoa_gauss_newton

    beacons = experiment_beacons()
    sigma = math.radians(1.0)
    tilt = Rotation.from_euler("xyz", [5.0, -3.0, 40.0], degrees=True)
    position = np.array([0.3, 0.6, 0.2])
    epoch = simulate_bearings(position, beacons, orientation=tilt, rng=1)
    # a single fix takes microseconds: many more repeats steady its median
    single = median_seconds(lambda: aoa(epoch, beacons, orientation=tilt), repeats * 40)
    paper = median_seconds(lambda: aoa_gauss_newton(epoch, beacons, orientation=tilt), repeats * 40)
    grid_fixes = 3  # the exhaustive search takes seconds per fix
    start = time.perf_counter()
    for k in range(grid_fixes):
        adoa_grid(simulate_bearings(position, beacons, orientation=tilt, rng=10 + k), beacons, bounds=EXPERIMENT_BOUNDS)
    grid = (time.perf_counter() - start) / grid_fixes
    fast = median_seconds(lambda: adoa(epoch, beacons), repeats * 20)
    # the same noisy fixes for both, away from the search box's faces (where clipping to the box
    # would favour the grid)
    count = 300
    rng = np.random.default_rng(3)
    points = rng.uniform(0.1, 0.9, size=(count, 3))
    free = perturb_directions(body_directions(points, beacons.positions, tilt), sigma, rng)
    fast_error = np.linalg.norm(adoa_batch(beacons.positions, free, sigma).positions_m - points, axis=1)
    grid_error = np.linalg.norm(
        adoa_grid_batch(beacons.positions, free, sigma, bounds=EXPERIMENT_BOUNDS).positions_m - points, axis=1
    )
    return [
        BenchRow.better_when_lower("aoa single fix, 9 beacons", 1e6 * single, "us", 1e6 * paper,
                                   "aoa-gauss-newton (paper 000)"),
        BenchRow.better_when_lower("adoa single fix, 9 beacons", 1e6 * fast, "us", 1e6 * grid,
                                   "adoa-grid 1 cm over 1 m^3 (paper 000)"),
        BenchRow.better_when_lower(f"adoa mean error, {count} fixes", float(np.nanmean(fast_error)), "m",
                                   float(np.nanmean(grid_error)), "adoa-grid 1 cm, the same fixes"),
    ]  # fmt: skip
