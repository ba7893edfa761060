"""``optiloc solve`` and ``optiloc montecarlo``: bearings to fixes, and solvers against the bound."""

from __future__ import annotations

import json
import math
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from rich.table import Table
from scipy.spatial.transform import Rotation

from optiloc._files import jsonable, write_text
from optiloc.beacons import load_beacons
from optiloc.cli._common import (
    JsonOption,
    LayoutName,
    PlotOption,
    SigmaOption,
    check_seed,
    cm,
    emit,
    parse_bounds,
    parse_floats,
    print_written,
    progress,
    save_plot,
    sigma_option,
    stdout,
)
from optiloc.errors import InputError, OptilocError
from optiloc.records import load_bearings
from optiloc.solve import BEARING_METHODS, Fix
from optiloc.solve.fix import apply_alert_limit, check_alert_limit

__all__ = ["integrity", "montecarlo", "solve_app"]

MethodName = StrEnum("MethodName", {name.replace("-", "_").upper(): name for name in BEARING_METHODS})  # type: ignore[misc]

solve_app = typer.Typer(
    rich_markup_mode=None,
    help="Bearings to fixes (AOA, ADOA, pose); 'solve experiment' reruns paper 000's experiment, simulated.",
)


def _orientation(text: str) -> Rotation | None:
    if text == "level":
        return None
    x, y, z, w = parse_floats(text, 4, ",", "--orientation")
    if x * x + y * y + z * z + w * w == 0.0:
        raise InputError("--orientation: the quaternion x,y,z,w is zero")
    return Rotation.from_quat([x, y, z, w])


@solve_app.callback(invoke_without_command=True)
def solve(
    context: typer.Context,
    beacons: Annotated[Path | None, typer.Option("--beacons", help="Beacon map (.yaml, .json, .csv).")] = None,
    bearings: Annotated[
        Path | None, typer.Option("--bearings", help="CSV: t_s,id,ux,uy,uz or t_s,id,azimuth_deg,polar_deg.")
    ] = None,
    method_name: Annotated[MethodName, typer.Option("--method", help="Solver.")] = MethodName.AOA,  # type: ignore[attr-defined]
    orientation: Annotated[
        str, typer.Option("--orientation", help="AOA: receiver rotation, 'level' or a quaternion x,y,z,w.")
    ] = "level",
    sigma_deg: Annotated[
        float | None, typer.Option("--sigma-deg", help="Bearing sigma [deg]; default the file's, else 1.")
    ] = None,
    bounds: Annotated[
        str | None,
        typer.Option("--bounds", help="Orientation-free: x0,y0,z0,x1,y1,z1 [m] the receiver is in."),
    ] = None,
    prior: Annotated[
        str | None,
        typer.Option("--prior", help="Orientation-free: x,y,z [m] where the receiver probably is."),
    ] = None,
    grid_step_m: Annotated[float, typer.Option("--grid-step", help="adoa-grid: search step [m].")] = 0.01,
    keep_blunders: Annotated[
        bool, typer.Option("--keep-blunders", help="Do not search for and reject blunders.")
    ] = False,
    alert_limit_m: Annotated[
        float | None,
        typer.Option("--alert-limit", help="Fixes whose protection level exceeds this [m] become 'unavailable'."),
    ] = None,
    up: Annotated[
        str | None,
        typer.Option("--up", help="pose: the body's up direction x,y,z (an accelerometer at rest); the tilt known."),
    ] = None,
    as_json: JsonOption = False,
) -> None:
    """Solve one fix per epoch of a bearings file.

    Fixes come out in epoch order; if solving fails part-way, the fixes computed so far are printed
    before the error.
    """
    if context.invoked_subcommand is not None:
        return
    if beacons is None or bearings is None:
        raise InputError("solve needs --beacons and --bearings (or a subcommand: experiment)")
    check_alert_limit(alert_limit_m)  # before the work, not after it
    entry = BEARING_METHODS[method_name.value]
    beacon_map = load_beacons(beacons)
    epochs = load_bearings(bearings, None if sigma_deg is None else sigma_option(sigma_deg))
    options: dict[str, Any] = {"reject_blunders": not keep_blunders}
    if entry.needs_orientation:
        if bounds is not None or prior is not None:
            raise InputError(f"--bounds and --prior are for the orientation-free methods, not {entry.name}")
        options["orientation"] = _orientation(orientation)
    else:
        if orientation != "level":
            raise InputError(f"--method {entry.name} estimates the orientation; --orientation is for the AOA methods")
        options["bounds"] = parse_bounds(bounds)
        if entry.name == "adoa-grid":
            options["step_m"] = grid_step_m
        else:
            options["prior_m"] = None if prior is None else parse_floats(prior, 3, ",", "--prior")
    single = entry.single
    if up is not None:
        if entry.name != "pose":
            raise InputError(f"--up is for --method pose (the tilt known, yaw and position found), not {entry.name}")
        from optiloc.solve.gravity import pose_with_gravity

        direction = parse_floats(up, 3, ",", "--up")

        def single(epoch: Any, beacon_map: Any, **_: Any) -> Fix:
            return pose_with_gravity(epoch, beacon_map, direction)

    fixes: list[Fix] = []
    try:
        with progress(not as_json and len(epochs) > 1) as step:
            for number, epoch in enumerate(epochs, start=1):
                step(f"{entry.name}: epoch {number}/{len(epochs)}")
                fixes.append(apply_alert_limit(single(epoch, beacon_map, **options), alert_limit_m))
    except OptilocError:
        if fixes:  # keep what was computed
            _report(fixes, entry.name, entry.summary, as_json)
        raise
    _report(fixes, entry.name, entry.summary, as_json)


def _report(fixes: list[Fix], name: str, summary: str, as_json: bool) -> None:
    """Print fixes: a table, or a JSON list of :meth:`Fix.as_dict`."""

    def render() -> None:
        table = Table(title=f"{len(fixes)} fixes by {name} ({summary})")
        for column in (
            "t [s]",
            "status",
            "x [m]",
            "y [m]",
            "z [m]",
            "sigma [cm]",
            "DOP",
            "rms [deg]",
            "PL [cm]",
            "used",
            "rejected",
        ):
            table.add_column(column, justify="right")
        for fix in fixes:
            spread = math.sqrt(float(np.trace(fix.covariance_m2))) if fix.status.has_position else math.nan
            table.add_row(
                f"{fix.time_s:g}",
                fix.status.value,
                *(f"{value:.4f}" for value in fix.position_m),
                cm(spread),
                f"{fix.dop:.3f}",
                f"{math.degrees(fix.residual_rms_rad):.3f}",
                cm(fix.protection_level_m),
                str(len(fix.used_ids)),
                ",".join(fix.rejected_ids) or "-",
            )
        stdout.print(table)

    emit(as_json, [fix.as_dict() for fix in fixes], render)


@solve_app.command("simulate")
def simulate(
    beacons: Annotated[Path, typer.Option("--beacons", help="Beacon map (.yaml, .json, .csv).")],
    position: Annotated[str, typer.Option("--position", help="The receiver's position x,y,z [m].")],
    output: Annotated[Path, typer.Option("-o", "--output", help="The bearings CSV to write.")],
    rotation_deg: Annotated[
        str, typer.Option("--rotation-deg", help="Roll, pitch, yaw [deg] (body to global, Rz Ry Rx).")
    ] = "0,0,0",
    fov_deg: Annotated[float, typer.Option("--fov-deg", help="Full field of view [deg].")] = 120.0,
    sigma_deg: Annotated[float, typer.Option("--sigma-deg", help="Angular noise [deg]; 0 for exact bearings.")] = 0.0,
    epochs: Annotated[int, typer.Option("--epochs", help="Epochs, 1 s apart (fresh noise each).")] = 1,
    seed: Annotated[int, typer.Option("--seed", help="Random seed.")] = 0,
    as_json: JsonOption = False,
) -> None:
    """Bearings a receiver at a known pose would measure: a bearings CSV to solve, or to test with."""
    from optiloc.geometry import FieldOfView
    from optiloc.records import save_bearings
    from optiloc.simulate import simulate_bearings

    beacon_map = load_beacons(beacons)
    point = np.array(parse_floats(position, 3, ",", "--position"))
    turn = Rotation.from_euler("xyz", parse_floats(rotation_deg, 3, ",", "--rotation-deg"), degrees=True)
    if not (math.isfinite(fov_deg) and 0 < fov_deg <= 360):
        raise InputError(f"--fov-deg must be in (0, 360], got {fov_deg:g}")
    if not (math.isfinite(sigma_deg) and 0 <= sigma_deg <= 90):
        raise InputError(f"--sigma-deg must be 0 to 90 deg, got {sigma_deg:g}")
    if not 1 <= epochs <= 100_000:
        raise InputError(f"--epochs must be 1 to 100000, got {epochs}")
    check_seed(seed)
    rng = np.random.default_rng(seed)
    field = FieldOfView(math.radians(fov_deg / 2.0))
    sigma = math.radians(sigma_deg)
    simulated = [
        simulate_bearings(point, beacon_map, orientation=turn, sigma_rad=sigma, fov=field, rng=rng, time_s=float(k))
        for k in range(epochs)
    ]
    written = save_bearings(simulated, output)
    document = {"written": str(written), "epochs": epochs, "bearings": sum(len(b.ids) for b in simulated)}
    emit(as_json, document, lambda: stdout.print(
        f"wrote {written}: {document['bearings']} bearings in {epochs} epoch(s) from {tuple(point.tolist())}"
    ))  # fmt: skip


@solve_app.command("experiment")
def experiment(
    positions: Annotated[int, typer.Option("--positions", help="Random receiver positions (paper: 12).")] = 12,
    repetitions: Annotated[int, typer.Option("--repetitions", help="Noise draws of those positions.")] = 20,
    sigma_deg: SigmaOption = 1.0,
    grid_step_m: Annotated[float, typer.Option("--grid-step", help="adoa-grid step [m] (paper: 0.01).")] = 0.01,
    seed: Annotated[int, typer.Option("--seed", help="Random seed.")] = 2017,
    as_json: JsonOption = False,
) -> None:
    """Paper 000's experiment in simulation: 9 beacons, 1 m^3, sigma 1 deg; every method, same bearings."""
    from optiloc.montecarlo import EXPERIMENT_BEACON_HEIGHT_M, paper_experiment

    if positions < 1 or repetitions < 1:
        raise InputError("--positions and --repetitions must be at least 1")
    with progress(not as_json) as step:
        points, rows = paper_experiment(
            positions=positions,
            repetitions=repetitions,
            sigma_rad=sigma_option(sigma_deg),
            grid_step_m=grid_step_m,
            seed=seed,
            on_method=lambda name: step(f"solving with {name}"),
        )
    document = {
        "beacon_height_m": EXPERIMENT_BEACON_HEIGHT_M,
        "positions_m": points.tolist(),
        "repetitions": repetitions,
        "sigma_deg": sigma_deg,
        "methods": [row.as_dict() for row in rows],
    }

    def render() -> None:
        table = Table(
            title=f"Paper 000's experiment, simulated: 3x3 beacons at {EXPERIMENT_BEACON_HEIGHT_M} m, "
            f"{positions} positions in 1 m^3, sigma {sigma_deg:g} deg, {repetitions} noise draws"
        )
        columns = (
            "method",
            "mean error [cm]",
            "+- (draws)",
            "RMS error [cm]",
            "CRB (RMS) [cm]",
            "paper [cm]",
        )
        for column in (*columns, "failures"):
            table.add_column(column, justify="right")
        for row in rows:
            table.add_row(
                row.method,
                cm(row.mean_error_m),
                cm(row.std_of_mean_m),
                cm(row.rms_error_m),
                cm(row.rms_crb_m),
                cm(row.paper_m) if row.paper_m is not None else "-",
                str(row.failures),
            )
        stdout.print(table)
        stdout.print("paper: mean errors measured with a GoPro (AOA 1.4 cm; ADOA 3.9 cm without its one blunder)")

    emit(as_json, document, render)


def montecarlo(
    layout: Annotated[LayoutName, typer.Option("--layout", help="Equal-density cell.")] = LayoutName.SQUARE,
    a_m: Annotated[float, typer.Option("--a", help="Density parameter a [m].")] = 1.0,
    height_m: Annotated[float, typer.Option("--height", help="Beacon height above the receiver plane [m].")] = 1.0,
    sigma_deg: SigmaOption = 1.0,
    method_names: Annotated[
        list[MethodName] | None, typer.Option("--method", help="Solver(s); repeat the option. Default: aoa.")
    ] = None,
    trials: Annotated[int, typer.Option("--trials", help="Noisy epochs per receiver position.")] = 200,
    step_m: Annotated[float | None, typer.Option("--step", help="Receiver grid step [m]; default a/10.")] = None,
    bounds: Annotated[
        str | None,
        typer.Option("--bounds", help="Orientation-free: x0,y0,z0,x1,y1,z1 [m] the receiver is in."),
    ] = None,
    seed: Annotated[int, typer.Option("--seed", help="Random seed.")] = 0,
    plot: PlotOption = None,
    as_json: JsonOption = False,
) -> None:
    """Empirical RMSE of solvers over a cell against the Cramer-Rao bound sigma_a * DOP."""
    from optiloc.montecarlo import cell_monte_carlo

    names = [name.value for name in method_names] if method_names else ["aoa"]
    box = parse_bounds(bounds)
    results = []
    with progress(not as_json) as step:
        for name in names:

            def report(done: int, total: int, name: str = name) -> None:
                step(f"{name}: position {done}/{total}")

            results.append(
                cell_monte_carlo(
                    layout.value,
                    a_m=a_m,
                    height_m=height_m,
                    sigma_rad=sigma_option(sigma_deg),
                    method_name=name,
                    trials=trials,
                    step_m=step_m,
                    seed=seed,
                    bounds=box,
                    on_point=report,
                )
            )

    def draw() -> Any:
        from optiloc.plot import new_figure, plot_monte_carlo

        figure, axes = new_figure(2, width_in=5.2)
        plot_monte_carlo(results, axes)
        return figure

    document = {"results": [result.summary() for result in results], "plot": save_plot(plot, draw)}

    def render() -> None:
        table = Table(
            title=f"{layout.value} cell (a = {a_m:g} m, h = {height_m:g} m), sigma {sigma_deg:g} deg, "
            f"{trials} trials x {len(results[0].points_m)} positions"
        )
        for column in ("method", "mean RMSE [cm]", "mean CRB [cm]", "RMSE / CRB", "no position", "not ok"):
            table.add_column(column, justify="right")
        for result in results:
            total = result.trials * len(result.points_m)
            not_ok = total - result.status_counts.get("ok", 0)
            table.add_row(
                result.method,
                cm(result.mean_rmse_m),
                cm(result.mean_crb_m),
                f"{result.ratio:.4f}",
                f"{100 * result.failures.sum() / total:.2f}%",
                f"{100 * not_ok / total:.2f}%",
            )
        stdout.print(table)
        print_written(document)

    emit(as_json, document, render)


class IntegritySolver(StrEnum):
    AOA = "aoa"
    POSE = "pose"


class BlunderKind(StrEnum):
    REFLECTION = "reflection"
    RANDOM = "random"


def integrity(
    solvers: Annotated[
        list[IntegritySolver] | None, typer.Option("--solver", help="Solver(s); repeat. Default: aoa and pose.")
    ] = None,
    blunders: Annotated[
        list[int] | None, typer.Option("--blunders", help="Blunders per epoch, 0-2; repeat. Default: 0, 1 and 2.")
    ] = None,
    kinds: Annotated[
        list[BlunderKind] | None, typer.Option("--kind", help="Blunder kind(s); repeat. Default: both.")
    ] = None,
    epochs: Annotated[int, typer.Option("--epochs", help="Epochs per case.")] = 2000,
    workers: Annotated[int | None, typer.Option("--workers", help="Processes; default: the CPUs.")] = None,
    seed: Annotated[int, typer.Option("--seed", help="Random seed.")] = 0,
    save: Annotated[Path | None, typer.Option("--save", help="Write the run to this JSON file.")] = None,
    saved: Annotated[
        list[Path] | None, typer.Option("--from", help="Show saved runs (repeat) instead of running.")
    ] = None,
    as_json: JsonOption = False,
) -> None:
    """Integrity Monte Carlo: misleading fixes, blunders caught, good bearings rejected, alarms.

    Epochs in a 6 x 4 m room under a hexagon ceiling (20 beacons at 2.8 m, 120 deg field of view,
    1 deg, tilt up to 15 deg), 3-12 beacons each, with 0, 1 or 2 blunders (reflections 0.5-1 m from
    their beacon, or random directions in view); per case and beacon count.
    """
    from optiloc.integrity import IntegrityCase, integrity_monte_carlo, load_integrity, run_document

    if saved:
        documents = [load_integrity(path) for path in saved]
        rows = [row for _, loaded in documents for row in loaded]
        shown = {"runs": [{k: v for k, v in d.items() if k != "rows"} for d, _ in documents]}
        _report_integrity(rows, "saved runs", {**shown, "rows": [row.as_dict() for row in rows]}, as_json)
        return
    if epochs < 1:
        raise InputError(f"--epochs must be at least 1, got {epochs}")
    if workers is not None and workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    counts = sorted(set(blunders)) if blunders else [0, 1, 2]
    cases = [
        IntegrityCase(solver.value, count, kind.value)
        for solver in (solvers or list(IntegritySolver))
        for count in counts
        for kind in ((kinds or list(BlunderKind))[:1] if count == 0 else (kinds or list(BlunderKind)))
    ]
    with progress(not as_json) as step:
        rows = integrity_monte_carlo(
            cases, epochs, seed=seed, workers=workers, on_progress=lambda done, total: step(f"epoch {done}/{total}")
        )
    document = run_document(rows, epochs, seed)
    if save is not None:
        write_text(save, json.dumps(jsonable(document), indent=1) + "\n")
    _report_integrity(rows, f"{epochs} epochs per case", document, as_json)


def _report_integrity(rows: list[Any], title: str, document: dict[str, Any], as_json: bool) -> None:
    """Print integrity rows: a table per case and beacon count, or the JSON ``document``."""

    def render() -> None:
        table = Table(title=f"Integrity: {title}, counts by beacons in the epoch (all: every count)")
        columns = ("case", "beacons", "epochs", "ok", "unverified", "misleading /1e4", "blunders caught",
                   "detectable caught", "good rejected", "alarms")  # fmt: skip
        for column in columns:
            table.add_column(column, justify="right")
        for row in rows:
            values = row.as_dict()
            caught, detectable = values["blunders_caught_share"], values["detectable_caught_share"]
            alarm = values["alarm_rate"]
            table.add_row(
                row.case,
                str(row.beacons) if row.beacons else "all",
                str(row.epochs),
                f"{100 * row.ok / row.epochs:.1f}%",
                f"{100 * row.unverified / row.epochs:.1f}%",
                f"{values['misleading_per_10k']:.1f}",
                "-" if math.isnan(caught) else f"{100 * caught:.2f}%",
                "-" if math.isnan(detectable) else f"{100 * detectable:.2f}%",
                f"{100 * values['good_rejected_share']:.2f}%",
                "-" if math.isnan(alarm) else f"{100 * alarm:.2f}%",
            )
        stdout.print(table)

    emit(as_json, document, render)
