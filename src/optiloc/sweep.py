"""Design sweeps: a grid over layout x density x ceiling height x field of view x angular error, each
point judged by its DOP over the floor and by a Monte Carlo of the AOA solver, run on Dask.

Every point is a tessellation of paper 001's equal-density cells over a rectangular room
(:func:`optiloc.beacons.tessellation_layout`). Its DOP row gives the mean and 95th percentile of
``sigma_p`` over a floor grid at the receiver height and the share of it with a fix; its Monte Carlo
row the RMSE and 95th-percentile error of the AOA solver (level receivers, bearings inside the field
of view) at random floor positions. A point's random numbers come from its own seed (the sweep's seed
and its index), so the table is the same run serially, on a local cluster or on any other.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from optiloc._parallel import run_tasks
from optiloc.beacons import check_cell_layout, lattice_points, ordered_layout
from optiloc.bearings import Bearings
from optiloc.errors import InputError
from optiloc.geometry import FieldOfView

__all__ = ["SWEEP_COLUMNS", "SweepPoint", "evaluate_point", "run_sweep", "sweep_grid"]

SWEEP_COLUMNS = (
    "index", "layout", "a_m", "height_m", "fov_deg", "sigma_deg", "beacons", "coverage", "mean_sigma_p_m",
    "p95_sigma_p_m", "trials", "rmse_m", "p95_error_m",
)  # fmt: skip
"""The columns of a sweep's table, in order."""


@dataclass(frozen=True)
class SweepPoint:
    """One point of a sweep: a layout and its conditions.

    Attributes
    ----------
    index : int
        Its row in the table (and its seed's offset).
    layout : str
    a_m, height_m : float
        Density (one beacon per ``a_m**2``) and ceiling height [m].
    fov_deg, sigma_deg : float
        Full field of view and angular error of one bearing [deg].
    area : tuple of float
        The room ``(x_min, y_min, x_max, y_max)`` [m].
    receiver_m : float
        Receiver height [m].
    step_m : float
        Floor grid of the DOP [m].
    trials : int
        Monte Carlo receivers (0: none).
    seed : int
    """

    index: int
    layout: str
    a_m: float
    height_m: float
    fov_deg: float
    sigma_deg: float
    area: tuple[float, float, float, float]
    receiver_m: float
    step_m: float
    trials: int
    seed: int


def sweep_grid(
    layouts: Sequence[str],
    densities_m: Sequence[float],
    heights_m: Sequence[float],
    fovs_deg: Sequence[float],
    sigmas_deg: Sequence[float],
    *,
    area: tuple[float, float, float, float],
    receiver_m: float = 1.0,
    step_m: float = 0.25,
    trials: int = 200,
    seed: int = 0,
) -> list[SweepPoint]:
    """Every combination, in the order layout, density, height, field of view, sigma.

    Raises
    ------
    InputError
        An unknown layout, a non-positive density, sigma or step, a field of view outside (0, 360],
        a ceiling at or below the receiver, negative trials, or an empty axis.
    """
    for name, axis in (("layouts", layouts), ("densities", densities_m), ("heights", heights_m),
                       ("fields of view", fovs_deg), ("sigmas", sigmas_deg)):  # fmt: skip
        if not len(axis):
            raise InputError(f"a sweep needs at least one of its {name}")
    for layout in layouts:
        check_cell_layout(layout)
    if not all(math.isfinite(a) and a > 0 for a in (*densities_m, *sigmas_deg, step_m)):
        raise InputError("densities, sigmas and the floor step must be positive numbers")
    if not all(math.isfinite(f) and 0 < f <= 360 for f in fovs_deg):
        raise InputError(f"fields of view must be in (0, 360] deg, got {list(fovs_deg)}")
    if not all(math.isfinite(h) and h > receiver_m for h in heights_m):
        raise InputError(f"ceiling heights must be above the receiver ({receiver_m:g} m), got {list(heights_m)}")
    if trials < 0 or seed < 0:
        raise InputError(f"trials and the seed must be 0 or more, got {trials} and {seed}")
    combinations = itertools.product(layouts, densities_m, heights_m, fovs_deg, sigmas_deg)
    return [
        SweepPoint(index, layout, float(a), float(h), float(f), float(s), area, receiver_m, step_m, trials, seed)
        for index, (layout, a, h, f, s) in enumerate(combinations)
    ]


def evaluate_point(point: SweepPoint) -> dict[str, Any]:
    """One row of the table (:data:`SWEEP_COLUMNS`; module notes): DOP over the floor and the AOA
    solver's Monte Carlo at ``point``. A layout that leaves fewer than 2 beacons in the room gives a
    row of zero coverage and NaN errors."""
    from optiloc.dop import dop
    from optiloc.simulate import perturb_directions
    from optiloc.solve import aoa

    row: dict[str, Any] = {key: value for key, value in asdict(point).items() if key in SWEEP_COLUMNS}
    row.update(beacons=0, coverage=0.0, mean_sigma_p_m=math.nan, p95_sigma_p_m=math.nan, trials=point.trials,
               rmse_m=math.nan, p95_error_m=math.nan)  # fmt: skip
    points = lattice_points(point.layout, point.a_m, point.area)  # more than a map holds: refused
    row["beacons"] = len(points)
    if len(points) < 2:
        return row
    beacons = ordered_layout(point.layout, points, point.height_m)
    x_min, y_min, x_max, y_max = point.area
    xs = np.arange(x_min + point.step_m / 2, x_max, point.step_m)
    ys = np.arange(y_min + point.step_m / 2, y_max, point.step_m)
    grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
    floor = np.column_stack([grid, np.full(len(grid), point.receiver_m)])
    fov = FieldOfView.from_degrees(point.fov_deg)
    sigma = math.radians(point.sigma_deg)
    result = dop(floor, beacons, convention="isotropic", fov=fov)
    sigma_p = sigma * result.dop[result.available]
    row["coverage"] = float(result.available.mean())
    if len(sigma_p):
        row["mean_sigma_p_m"] = float(sigma_p.mean())
        row["p95_sigma_p_m"] = float(np.quantile(sigma_p, 0.95))
    rng = np.random.default_rng([point.seed, point.index])
    errors: list[float] = []
    attempts = 0
    while len(errors) < point.trials and attempts < 20 * max(point.trials, 1):
        attempts += 1
        truth = np.array([rng.uniform(x_min, x_max), rng.uniform(y_min, y_max), point.receiver_m])
        offsets = beacons.positions - truth
        directions = offsets / np.linalg.norm(offsets, axis=1, keepdims=True)
        seen = np.flatnonzero(fov.contains(directions))
        if len(seen) < 2:
            continue
        bearings = Bearings([beacons.ids[k] for k in seen], perturb_directions(directions[seen], sigma, rng), sigma)
        fix = aoa(bearings, beacons)
        errors.append(float(np.linalg.norm(fix.position_m - truth)) if fix.status.consistent else math.inf)
    if errors:
        values = np.array(errors)
        finite = values[np.isfinite(values)]
        row["trials"] = len(errors)
        row["rmse_m"] = float(np.sqrt(np.mean(finite**2))) if len(finite) else math.nan
        row["p95_error_m"] = float(np.quantile(values, 0.95, method="higher"))
    return row


def run_sweep(
    points: Iterable[SweepPoint],
    *,
    workers: int = 1,
    scheduler: str | None = None,
    on_row: Callable[[dict[str, Any]], None] | None = None,
    on_progress: Callable[[int, int], None] | None = None,
) -> list[dict[str, Any]]:
    """Evaluate every point (:func:`evaluate_point`) and return the rows in the points' order.

    Parameters
    ----------
    points : iterable of SweepPoint
    workers : int
        Processes of a local Dask cluster started for the sweep; 1 runs in this process.
    scheduler : str, optional
        The address of a running Dask scheduler (``tcp://host:8786``) to use instead.
    on_row : callable, optional
        Called with each row as it finishes (in the order they finish): a sweep interrupted keeps
        what it handed over.
    on_progress : callable, optional
        Called with ``(rows done, rows in all)``.

    Raises
    ------
    InputError
        ``workers`` below 1, or no scheduler answering at ``scheduler`` within a few seconds.

    Notes
    -----
    Each point is one task of :func:`optiloc._parallel.run_tasks` (Dask's distributed scheduler).
    """
    todo = list(points)
    done = 0

    def finished(index: int, row: dict[str, Any]) -> None:
        nonlocal done
        done += 1
        if on_row is not None:
            on_row(row)
        if on_progress is not None:
            on_progress(done, len(todo))

    return run_tasks(evaluate_point, todo, workers=workers, scheduler=scheduler, on_result=finished)
