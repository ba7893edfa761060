"""``optiloc dop``: paper 001's cells, Table I, h/a sweeps, minimum h/a, room maps."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from rich.table import Table

from optiloc.beacons import LAYOUTS, load_beacons
from optiloc.cli._common import (
    ConventionOption,
    FovOption,
    JsonOption,
    LayoutName,
    MinPolarOption,
    PlotOption,
    RuleName,
    SigmaOption,
    StepOption,
    cm,
    emit,
    fov_option,
    parse_area,
    parse_floats,
    print_written,
    progress,
    save_plot,
    sigma_option,
    stdout,
)
from optiloc.dop import Convention
from optiloc.errors import FileFormatError, InputError
from optiloc.geometry import FieldOfView

__all__ = ["dop_app", "table_i_table"]

dop_app = typer.Typer(
    rich_markup_mode=None,
    help="Dilution of precision: paper 001's cells, Table I, h/a sweeps, room maps.",
    no_args_is_help=True,
)


def table_i_table(rows: Sequence[Any], min_ratios: dict[str, float] | None = None) -> Table:
    """Rich table of reproduced Table I rows beside the paper's values."""
    table = Table(title="Paper 001 Table I: sigma_p [cm], h = a = 1 m, sigma_a = 1 deg")
    columns = [
        "cell",
        "mean [cm]",
        "paper",
        "diff",
        "std [cm]",
        "paper",
        "diff",
        "array mean",
        "array std",
    ]
    if min_ratios is not None:
        columns.append("min h/a, 120 deg")
    for column in columns:
        table.add_column(column, justify="right")
    for row in rows:
        cells = [
            row.layout,
            cm(row.mean_sigma_p_m),
            cm(row.paper_mean_m),
            f"{100 * row.mean_relative_difference:+.2f}%",
            cm(row.std_sigma_p_m),
            cm(row.paper_std_m),
            f"{100 * row.std_relative_difference:+.1f}%",
            cm(row.array_mean_sigma_p_m),
            cm(row.array_std_sigma_p_m),
        ]
        if min_ratios is not None:
            cells.append(f"{min_ratios[row.layout]:.2f}")
        table.add_row(*cells)
    return table


@dop_app.command("cell")
def dop_cell(
    layout: Annotated[
        LayoutName, typer.Option("--layout", help="Equal-density cell (paper 001 Fig. 4).")
    ] = LayoutName.SQUARE,
    a_m: Annotated[float, typer.Option("--a", help="Density parameter a [m]: one beacon per a^2.")] = 1.0,
    height_m: Annotated[float, typer.Option("--height", help="Beacon height above the receiver plane [m].")] = 1.0,
    sigma_deg: SigmaOption = 1.0,
    step_m: StepOption = None,
    convention: ConventionOption = Convention.AZIMUTH_POLAR,
    fov_deg: FovOption = None,
    min_polar_deg: MinPolarOption = 0.0,
    tessellated: Annotated[bool, typer.Option("--tessellated", help="Surround the cell by its tessellation.")] = False,
    plot: PlotOption = None,
    as_json: JsonOption = False,
) -> None:
    """DOP and sigma_p statistics over one cell (paper 001 section III)."""
    from optiloc.planning import cell_map, cell_statistics

    sigma = sigma_option(sigma_deg)
    fov = fov_option(fov_deg, min_polar_deg)
    options: dict[str, Any] = {
        "a_m": a_m,
        "height_m": height_m,
        "sigma_rad": sigma,
        "step_m": step_m,
        "convention": convention,
        "fov": fov,
        "tessellated": tessellated,
    }
    stats = cell_statistics(layout.value, **options)

    def draw() -> Any:
        from optiloc.plot import room_map_figure

        title = f"{layout.value}, a = {a_m:g} m, h = {height_m:g} m"
        return room_map_figure(cell_map(layout.value, **options), title, width_in=5.6, height_in=4.6)

    document = {
        **stats.as_dict(),
        "sigma_deg": sigma_deg,
        "fov_deg": fov_deg,
        "min_polar_deg": min_polar_deg,
    }
    document["plot"] = save_plot(plot, draw)

    def render() -> None:
        table = Table(
            title=f"{layout.value} cell: a = {a_m:g} m, h = {height_m:g} m, "
            f"sigma_a = {sigma_deg:g} deg, {convention.value}"
        )
        for column in (
            "points",
            "coverage",
            "mean sigma_p [cm]",
            "std sigma_p [cm]",
            "max sigma_p [cm]",
            "mean DOP",
            "std DOP",
        ):
            table.add_column(column, justify="right")
        table.add_row(
            str(stats.n_points),
            f"{100 * stats.coverage:.1f}%",
            cm(stats.mean_sigma_p_m),
            cm(stats.std_sigma_p_m),
            cm(stats.max_sigma_p_m),
            f"{stats.mean_dop:.4f}",
            f"{stats.std_dop:.4f}",
        )
        stdout.print(table)
        print_written(document)

    emit(as_json, document, render)


@dop_app.command("table")
def dop_table(
    step_m: StepOption = None,
    convention: ConventionOption = Convention.AZIMUTH_POLAR,
    as_json: JsonOption = False,
) -> None:
    """Paper 001 Table I (h = a = 1 m, sigma_a = 1 deg) beside the published values."""
    from optiloc.planning import table_i

    rows = table_i(step_m, convention)

    emit(as_json, [row.as_dict() for row in rows], lambda: stdout.print(table_i_table(rows)))


def _ratios(text: str) -> np.ndarray:
    start, stop, step = parse_floats(text, 3, ":", "--ratios")
    if step <= 0.0 or stop < start or start <= 0.0:
        raise InputError(f"--ratios: expected start:stop:step with 0 < start <= stop and step > 0, got {text!r}")
    # arange stops short of its end (+ a sliver keeps ``stop``); rounding cleans 0.30000000000000004-style sums
    return np.round(np.arange(start, stop + step * 1e-6, step), 12)


@dop_app.command("sweep")
def dop_sweep(
    layouts: Annotated[
        list[LayoutName] | None,
        typer.Option("--layout", help="Cell(s) to sweep; repeat the option. Default: all three."),
    ] = None,
    ratios: Annotated[str, typer.Option("--ratios", help="h/a values as start:stop:step.")] = "0.25:3:0.05",
    a_m: Annotated[float, typer.Option("--a", help="Density parameter a [m].")] = 1.0,
    sigma_deg: SigmaOption = 1.0,
    step_m: StepOption = None,
    convention: ConventionOption = Convention.AZIMUTH_POLAR,
    fov_deg: FovOption = None,
    min_polar_deg: MinPolarOption = 0.0,
    marker_fov_deg: Annotated[
        float | None,
        typer.Option("--marker-fov-deg", help="FOV [deg] whose minimum h/a is marked; default --fov-deg, else 120."),
    ] = None,
    plot: PlotOption = None,
    as_json: JsonOption = False,
) -> None:
    """Paper 001 Fig. 6: mean and std of DOP and sigma_p against h/a."""
    from optiloc.planning import height_ratio_sweep, min_height_ratio

    values = _ratios(ratios)
    chosen = [layout.value for layout in layouts] if layouts else list(LAYOUTS)
    sigma = sigma_option(sigma_deg)
    fov = fov_option(fov_deg, min_polar_deg)
    marker_deg = marker_fov_deg if marker_fov_deg is not None else (fov_deg if fov_deg is not None else 120.0)
    marker_fov = FieldOfView.from_degrees(marker_deg)
    with progress(not as_json) as step:
        sweeps = []
        for layout in chosen:
            step(f"sweeping {layout}")
            sweeps.append(
                height_ratio_sweep(
                    layout,
                    values,
                    a_m=a_m,
                    sigma_rad=sigma,
                    step_m=step_m,
                    convention=convention,
                    fov=fov,
                )
            )
    minimum = {layout: min_height_ratio(layout, marker_fov) for layout in chosen}

    def draw() -> Any:
        from optiloc.plot import height_ratio_sweep_figure

        label = f" for a {marker_deg:g} deg FOV (paper's formulas)"
        return height_ratio_sweep_figure(sweeps, min_ratios=minimum, fov_label=label)

    document = {
        "sweeps": [{**sweep.as_dict(), "min_ratio": minimum[sweep.layout]} for sweep in sweeps],
        "step_m": step_m,
        "fov_deg": fov_deg,
        "min_polar_deg": min_polar_deg,
        "marker_fov_deg": marker_deg,
        "plot": save_plot(plot, draw),
    }

    def render() -> None:
        table = Table(title=f"mean / std of sigma_p [cm] against h/a (a = {a_m:g} m, sigma_a = {sigma_deg:g} deg)")
        table.add_column("h/a", justify="right")
        for sweep in sweeps:
            table.add_column(f"{sweep.layout} mean", justify="right")
            table.add_column("std", justify="right")
        for index, ratio in enumerate(values):
            cells = [f"{ratio:g}"]
            for sweep in sweeps:
                cells += [cm(sweep.mean_sigma_p_m[index]), cm(sweep.std_sigma_p_m[index])]
            table.add_row(*cells)
        stdout.print(table)
        print_written(document)

    emit(as_json, document, render)


@dop_app.command("min-ratio")
def dop_min_ratio(
    fov_deg: Annotated[float, typer.Option("--fov-deg", help="Receiver FOV, full angle [deg].")] = 120.0,
    rule: Annotated[
        RuleName,
        typer.Option(
            "--rule",
            help="paper: paper 001's formulas; geometric: the equal-density cells' corners.",
        ),
    ] = RuleName.PAPER,
    as_json: JsonOption = False,
) -> None:
    """Minimum beacon height over side length h/a for a receiver FOV (paper 001 section III).

    Beside each ratio: the mean and standard deviation of sigma_p over the cell at that ratio
    (a = 1 m, sigma_a = 1 deg); paper 001 reports about 1.8 cm and 0.05 cm for all three at 120 deg.
    """
    from optiloc.planning import minimum_ratios

    other = RuleName.GEOMETRIC if rule is RuleName.PAPER else RuleName.PAPER
    found = {(row.rule, row.layout): row for row in minimum_ratios(FieldOfView.from_degrees(fov_deg))}

    def by_rule(name: RuleName) -> dict[str, Any]:
        rows = [found[name.value, layout] for layout in LAYOUTS]
        return {
            **{row.layout: row.ratio for row in rows},
            **{
                key: {row.layout: getattr(row.statistics, key) for row in rows if row.statistics is not None}
                for key in ("mean_sigma_p_m", "std_sigma_p_m")
            },
        }

    document: dict[str, Any] = {"fov_deg": fov_deg, "rule": rule.value, **by_rule(rule), other.value: by_rule(other)}

    def render() -> None:
        table = Table(title=f"minimum h/a for a {fov_deg:g} deg FOV; sigma_p there (a = 1 m, sigma_a = 1 deg)")
        for column in (
            "cell",
            f"{rule.value} rule",
            "mean [cm]",
            "std [cm]",
            f"{other.value} rule",
            "mean [cm]",
            "std [cm]",
        ):
            table.add_column(column, justify="right")
        for layout in LAYOUTS:
            cells: list[str] = [layout]
            for name in (rule, other):
                row = found[name.value, layout]
                cells += [
                    f"{row.ratio:.3f}",
                    cm(row.statistics.mean_sigma_p_m) if row.statistics is not None else "n/a",
                    cm(row.statistics.std_sigma_p_m) if row.statistics is not None else "n/a",
                ]
            table.add_row(*cells)
        stdout.print(table)

    emit(as_json, document, render)


@dop_app.command("map")
def dop_map(
    beacons: Annotated[Path, typer.Option("--beacons", help="Beacon map (.yaml, .json, .csv).")],
    height_m: Annotated[float, typer.Option("--height-m", help="Height of the receiver plane z [m].")] = 0.0,
    area: Annotated[str | None, typer.Option("--area", help="x0,y0,x1,y1 [m]; default: the beacons' extent.")] = None,
    step_m: Annotated[float | None, typer.Option("--step", help="Grid step [m]; default 1/200 of the area.")] = None,
    sigma_deg: Annotated[
        float | None, typer.Option("--sigma-deg", help="Angular error sigma_a [deg]; default 1.")
    ] = None,
    convention: Annotated[
        Convention | None,
        typer.Option("--convention", help="Noise convention: the papers' azimuth-polar (default), or isotropic."),
    ] = None,
    fov_deg: FovOption = None,
    min_polar_deg: MinPolarOption = 0.0,
    min_beacons: Annotated[int, typer.Option("--min-beacons", help="Beacons a fix needs (AOA: 2).")] = 2,
    camera: Annotated[
        Path | None,
        typer.Option(
            "--camera",
            help="A camera file: its FOV and per-bearing angular error replace --fov-deg, --sigma-deg.",
        ),
    ] = None,
    sigma_px: Annotated[
        float | None, typer.Option("--sigma-px", help="With --camera: centroid noise [px]; default 0.3.")
    ] = None,
    plot: PlotOption = None,
    csv: Annotated[Path | None, typer.Option("--csv", help="Write x_m,y_m,dop,sigma_p_m per grid point.")] = None,
    as_json: JsonOption = False,
) -> None:
    """DOP / sigma_p map of any beacon map over a plane of a room, with coverage.

    With --camera, a real camera sets the field of view and each bearing's angular error (from its
    projection and --sigma-px); the DOP column is then relative to the camera's on-axis error.
    """
    from optiloc.camera import load_camera
    from optiloc.planning import camera_room_map, room_map, save_room_map_csv

    beacon_map = load_beacons(beacons)
    # what the map itself lacks is said of the map's file
    if len(beacon_map) < min_beacons:
        raise FileFormatError(
            beacons, "beacons", f"a fix needs at least {min_beacons} beacons; the map has {len(beacon_map)}"
        )
    extent = np.ptp(beacon_map.positions[:, :2], axis=0)
    if area is None and not np.all(extent > 0.0):
        raise FileFormatError(
            beacons, "beacons", "the beacons span no area on the floor; give the area to map (--area)"
        )
    if camera is not None:
        if fov_deg is not None or min_polar_deg:
            raise InputError("--camera sets the field of view; leave out --fov-deg and --min-polar-deg")
        if sigma_deg is not None or convention is not None:
            raise InputError("--camera sets each bearing's error (--sigma-px); leave out --sigma-deg, --convention")
        convention = Convention.ISOTROPIC
        room = camera_room_map(
            beacon_map, load_camera(camera), sigma_px=0.3 if sigma_px is None else sigma_px,
            receiver_height_m=height_m, area=parse_area(area), step_m=step_m, min_beacons=min_beacons,
        )  # fmt: skip
        sigma_deg = math.degrees(room.sigma_rad)  # the camera's on-axis error, which its map is relative to
    else:
        if sigma_px is not None:
            raise InputError("--sigma-px is the centroid noise of a --camera; without one give --sigma-deg")
        sigma_deg = 1.0 if sigma_deg is None else sigma_deg
        convention = Convention.AZIMUTH_POLAR if convention is None else convention
        room = room_map(
            beacon_map,
            receiver_height_m=height_m,
            area=parse_area(area),
            step_m=step_m,
            sigma_rad=sigma_option(sigma_deg),
            convention=convention,
            fov=fov_option(fov_deg, min_polar_deg),
            min_beacons=min_beacons,
        )
    if csv is not None:
        save_room_map_csv(room, csv)

    def draw() -> Any:
        from optiloc.plot import room_map_figure

        return room_map_figure(room, f"{beacons.name}: receiver plane z = {height_m:g} m")

    stats = room.statistics
    document = {
        "beacons": str(beacons),
        "n_beacons": len(beacon_map),
        "height_m": height_m,
        "area": list(room.area),
        "grid": [len(room.y_m), len(room.x_m)],
        "sigma_deg": sigma_deg,
        "convention": convention.value,
        "fov_deg": fov_deg,
        "min_polar_deg": min_polar_deg,
        **{
            key: getattr(stats, key)
            for key in (
                "n_points",
                "coverage",
                "n_undefined",
                "mean_dop",
                "std_dop",
                "mean_sigma_p_m",
                "std_sigma_p_m",
                "max_sigma_p_m",
            )
        },
        "csv": str(csv) if csv else None,
        "plot": save_plot(plot, draw),
    }

    def render() -> None:
        table = Table(title=f"{beacons.name}: {len(beacon_map)} beacons, plane z = {height_m:g} m, {convention.value}")
        for column in ("grid", "coverage", "mean sigma_p [cm]", "std [cm]", "max [cm]", "mean DOP"):
            table.add_column(column, justify="right")
        table.add_row(
            f"{len(room.y_m)} x {len(room.x_m)}",
            f"{100 * stats.coverage:.1f}%",
            cm(stats.mean_sigma_p_m),
            cm(stats.std_sigma_p_m),
            cm(stats.max_sigma_p_m),
            f"{stats.mean_dop:.4f}",
        )
        stdout.print(table)
        if stats.n_undefined:
            stdout.print(
                f"{stats.n_undefined} grid points lie directly below a beacon, where the azimuth-polar DOP "
                "is undefined; they are left out (--convention isotropic has a value there)"
            )
        print_written(document)

    emit(as_json, document, render)
