"""The ``optiloc`` command. Thin: parse, call one public function, print.

Every command that reports numbers takes ``--json`` and then prints one JSON document on stdout and
nothing else. Bad input prints one line on stderr and exits with code 2.
"""

from __future__ import annotations

import io
import json
import math
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from rich.console import Console
from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn
from rich.table import Table

from optiloc import __version__
from optiloc._files import write_text
from optiloc.beacons import (
    LAYOUTS,
    BeaconMap,
    cell_layout,
    grid_layout,
    load_beacons,
    save_beacons,
    tessellation_layout,
)
from optiloc.dop import Convention
from optiloc.errors import InputError, OptilocError
from optiloc.geometry import FieldOfView

__all__ = ["app", "main"]

# Piped or redirected output gets 120 columns so that tables are not truncated at rich's default 80.
stdout = Console(
    highlight=False, markup=False, width=None if sys.stdout.isatty() or "COLUMNS" in os.environ else 120
)
stderr = Console(stderr=True, highlight=False, markup=False)

app = typer.Typer(
    name="optiloc",
    help="Optical (visible-light) indoor positioning: beacons, DOP and room design.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)
dop_app = typer.Typer(
    help="Dilution of precision: paper 001's cells, Table I, h/a sweeps, room maps.",
    no_args_is_help=True,
)
beacons_app = typer.Typer(help="Beacon maps: generate layouts, check files.", no_args_is_help=True)
app.add_typer(dop_app, name="dop")
app.add_typer(beacons_app, name="beacons")


class LayoutName(StrEnum):
    """Cell layouts on the command line."""

    TRIANGLE = "triangle"
    SQUARE = "square"
    HEXAGON = "hexagon"


class RuleName(StrEnum):
    """Minimum-h/a rules on the command line."""

    PAPER = "paper"
    GEOMETRIC = "geometric"


JsonOption = Annotated[bool, typer.Option("--json", help="Print one JSON document on stdout.")]
PlotOption = Annotated[Path | None, typer.Option("--plot", help="Write a figure (.png, .pdf, .svg).")]
SigmaOption = Annotated[float, typer.Option("--sigma-deg", help="Angular error sigma_a [deg].")]
StepOption = Annotated[float | None, typer.Option("--step", help="Grid step [m]; default a/100 (cells).")]
ConventionOption = Annotated[
    Convention,
    typer.Option("--convention", help="Noise convention: the papers' azimuth-polar, or isotropic."),
]
FovOption = Annotated[
    float | None,
    typer.Option("--fov-deg", help="Receiver FOV, full angle [deg]; default: sees every beacon."),
]
MinPolarOption = Annotated[
    float, typer.Option("--min-polar-deg", help="Smallest usable polar angle [deg] (paper 001: 3).")
]


def _version(value: bool) -> None:
    if value:
        stdout.print(f"optiloc {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option("--version", callback=_version, is_eager=True, help="Print the version and exit."),
    ] = False,
) -> None:
    """Optical (visible-light) indoor positioning."""


def _jsonable(value: Any) -> Any:
    """``value`` with numpy types made plain and NaN / infinity made ``null``."""
    if isinstance(value, dict):
        return {str(key): _jsonable(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(item) for item in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.generic):
        return _jsonable(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Path):
        return str(value)
    return value


def _emit(as_json: bool, document: Any, render: Callable[[], None]) -> None:
    if as_json:
        sys.stdout.write(json.dumps(_jsonable(document)) + "\n")
    else:
        render()


@contextmanager
def _progress(enabled: bool = True) -> Iterator[Callable[[str], None]]:
    """A spinner on stderr; yields ``step(description)``."""
    with Progress(
        SpinnerColumn(),
        TextColumn("{task.description}"),
        TimeElapsedColumn(),
        console=stderr,
        transient=True,
        disable=not enabled,
    ) as progress:
        task = progress.add_task("starting", total=None)
        yield lambda description: progress.update(task, description=description)


def _fov(fov_deg: float | None, min_polar_deg: float) -> FieldOfView | None:
    if fov_deg is None:
        return None if min_polar_deg == 0.0 else FieldOfView(math.pi / 2.0, math.radians(min_polar_deg))
    return FieldOfView.from_degrees(fov_deg, min_polar_deg)


def _sigma_rad(sigma_deg: float) -> float:
    if not math.isfinite(sigma_deg) or sigma_deg <= 0.0:
        raise InputError(f"--sigma-deg must be a positive number of degrees, got {sigma_deg:g}")
    return math.radians(sigma_deg)


def _floats(text: str, count: int, separator: str, option: str) -> list[float]:
    parts = text.split(separator)
    try:
        values = [float(part) for part in parts]
    except ValueError:
        values = []
    if len(values) != count or not all(map(math.isfinite, values)):
        raise InputError(f"{option}: expected {count} numbers separated by {separator!r}, got {text!r}")
    return values


def _area(text: str | None) -> tuple[float, float, float, float] | None:
    if text is None:
        return None
    x_min, y_min, x_max, y_max = _floats(text, 4, ",", "--area")
    return x_min, y_min, x_max, y_max


def _save_plot(path: Path | None, draw: Callable[[], Any]) -> str | None:
    if path is None:
        return None
    from optiloc.plot import save_figure

    return str(save_figure(draw(), path))


def _print_written(document: dict[str, Any]) -> None:
    """Name the files a command wrote (its ``csv`` and ``plot`` entries)."""
    for key in ("csv", "plot"):
        if document.get(key):
            stdout.print(f"{key}: {document[key]}")


def _cm(metres: float) -> str:
    return "n/a" if not math.isfinite(metres) else f"{100.0 * metres:.3f}"


def _table_i(rows: Sequence[Any], min_ratios: dict[str, float] | None = None) -> Table:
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
            _cm(row.mean_sigma_p_m),
            _cm(row.paper_mean_m),
            f"{100 * row.mean_relative_difference:+.2f}%",
            _cm(row.std_sigma_p_m),
            _cm(row.paper_std_m),
            f"{100 * row.std_relative_difference:+.1f}%",
            _cm(row.array_mean_sigma_p_m),
            _cm(row.array_std_sigma_p_m),
        ]
        if min_ratios is not None:
            cells.append(f"{min_ratios[row.layout]:.2f}")
        table.add_row(*cells)
    return table


# --------------------------------------------------------------------------------------------- dop


@dop_app.command("cell")
def dop_cell(
    layout: Annotated[
        LayoutName, typer.Option("--layout", help="Equal-density cell (paper 001 Fig. 4).")
    ] = LayoutName.SQUARE,
    a_m: Annotated[float, typer.Option("--a", help="Density parameter a [m]: one beacon per a^2.")] = 1.0,
    height_m: Annotated[
        float, typer.Option("--height", help="Beacon height above the receiver plane [m].")
    ] = 1.0,
    sigma_deg: SigmaOption = 1.0,
    step_m: StepOption = None,
    convention: ConventionOption = Convention.AZIMUTH_POLAR,
    fov_deg: FovOption = None,
    min_polar_deg: MinPolarOption = 0.0,
    tessellated: Annotated[
        bool, typer.Option("--tessellated", help="Surround the cell by its tessellation.")
    ] = False,
    plot: PlotOption = None,
    as_json: JsonOption = False,
) -> None:
    """DOP and sigma_p statistics over one cell (paper 001 section III)."""
    from optiloc.planning import cell_map, cell_statistics

    sigma = _sigma_rad(sigma_deg)
    fov = _fov(fov_deg, min_polar_deg)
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
        from optiloc.plot import new_figure, plot_room_map

        figure, axes = new_figure(1, width_in=5.6, height_in=4.6)
        plot_room_map(
            cell_map(layout.value, **options),
            axes[0],
            title=f"{layout.value}, a = {a_m:g} m, h = {height_m:g} m",
        )
        return figure

    document = {
        **stats.as_dict(),
        "sigma_deg": sigma_deg,
        "fov_deg": fov_deg,
        "min_polar_deg": min_polar_deg,
    }
    document["plot"] = _save_plot(plot, draw)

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
            _cm(stats.mean_sigma_p_m),
            _cm(stats.std_sigma_p_m),
            _cm(stats.max_sigma_p_m),
            f"{stats.mean_dop:.4f}",
            f"{stats.std_dop:.4f}",
        )
        stdout.print(table)
        _print_written(document)

    _emit(as_json, document, render)


@dop_app.command("table")
def dop_table(
    step_m: StepOption = None,
    convention: ConventionOption = Convention.AZIMUTH_POLAR,
    as_json: JsonOption = False,
) -> None:
    """Paper 001 Table I (h = a = 1 m, sigma_a = 1 deg) beside the published values."""
    from optiloc.planning import table_i

    rows = table_i(step_m, convention)

    _emit(as_json, [row.as_dict() for row in rows], lambda: stdout.print(_table_i(rows)))


def _ratios(text: str) -> np.ndarray:
    start, stop, step = _floats(text, 3, ":", "--ratios")
    if step <= 0.0 or stop < start or start <= 0.0:
        raise InputError(
            f"--ratios: expected start:stop:step with 0 < start <= stop and step > 0, got {text!r}"
        )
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
        typer.Option(
            "--marker-fov-deg", help="FOV [deg] whose minimum h/a is marked; default --fov-deg, else 120."
        ),
    ] = None,
    plot: PlotOption = None,
    as_json: JsonOption = False,
) -> None:
    """Paper 001 Fig. 6: mean and std of DOP and sigma_p against h/a."""
    from optiloc.planning import height_ratio_sweep, min_height_ratio

    values = _ratios(ratios)
    chosen = [layout.value for layout in layouts] if layouts else list(LAYOUTS)
    sigma = _sigma_rad(sigma_deg)
    fov = _fov(fov_deg, min_polar_deg)
    marker_deg = marker_fov_deg if marker_fov_deg is not None else (fov_deg if fov_deg is not None else 120.0)
    marker_fov = FieldOfView.from_degrees(marker_deg)
    with _progress(not as_json) as step:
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
        from optiloc.plot import new_figure, plot_height_ratio_sweep

        figure, axes = new_figure(2, width_in=5.4)
        plot_height_ratio_sweep(
            sweeps, axes, min_ratios=minimum, fov_label=f" for a {marker_deg:g} deg FOV (paper's formulas)"
        )
        return figure

    document = {
        "sweeps": [{**sweep.as_dict(), "min_ratio": minimum[sweep.layout]} for sweep in sweeps],
        "step_m": step_m,
        "fov_deg": fov_deg,
        "min_polar_deg": min_polar_deg,
        "marker_fov_deg": marker_deg,
        "plot": _save_plot(plot, draw),
    }

    def render() -> None:
        table = Table(
            title=f"mean / std of sigma_p [cm] against h/a (a = {a_m:g} m, sigma_a = {sigma_deg:g} deg)"
        )
        table.add_column("h/a", justify="right")
        for sweep in sweeps:
            table.add_column(f"{sweep.layout} mean", justify="right")
            table.add_column("std", justify="right")
        for index, ratio in enumerate(values):
            cells = [f"{ratio:g}"]
            for sweep in sweeps:
                cells += [_cm(sweep.mean_sigma_p_m[index]), _cm(sweep.std_sigma_p_m[index])]
            table.add_row(*cells)
        stdout.print(table)
        _print_written(document)

    _emit(as_json, document, render)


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
    from optiloc.planning import cell_statistics, min_height_ratio

    fov = FieldOfView.from_degrees(fov_deg)
    other = RuleName.GEOMETRIC if rule is RuleName.PAPER else RuleName.PAPER
    ratios: dict[RuleName, dict[str, float]] = {
        name: {layout: min_height_ratio(layout, fov, name.value) for layout in LAYOUTS} for name in RuleName
    }
    stats: dict[RuleName, dict[str, Any]] = {
        name: {layout: cell_statistics(layout, height_m=ratios[name][layout]) for layout in LAYOUTS}
        if ratios[name]["triangle"] > 0.0
        else {}
        for name in RuleName
    }

    def at_minimum(name: RuleName, key: str) -> dict[str, float]:
        return {layout: getattr(stats[name][layout], key) for layout in stats[name]}

    document: dict[str, Any] = {
        "fov_deg": fov_deg,
        "rule": rule.value,
        **ratios[rule],
        "mean_sigma_p_m": at_minimum(rule, "mean_sigma_p_m"),
        "std_sigma_p_m": at_minimum(rule, "std_sigma_p_m"),
        other.value: {
            **ratios[other],
            "mean_sigma_p_m": at_minimum(other, "mean_sigma_p_m"),
            "std_sigma_p_m": at_minimum(other, "std_sigma_p_m"),
        },
    }

    def render() -> None:
        table = Table(
            title=f"minimum h/a for a {fov_deg:g} deg FOV; sigma_p there (a = 1 m, sigma_a = 1 deg)"
        )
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
                found = stats[name].get(layout)
                cells += [
                    f"{ratios[name][layout]:.3f}",
                    _cm(found.mean_sigma_p_m) if found else "n/a",
                    _cm(found.std_sigma_p_m) if found else "n/a",
                ]
            table.add_row(*cells)
        stdout.print(table)

    _emit(as_json, document, render)


@dop_app.command("map")
def dop_map(
    beacons: Annotated[Path, typer.Option("--beacons", help="Beacon map (.yaml, .json, .csv).")],
    height_m: Annotated[float, typer.Option("--height-m", help="Height of the receiver plane z [m].")] = 0.0,
    area: Annotated[
        str | None, typer.Option("--area", help="x0,y0,x1,y1 [m]; default: the beacons' extent.")
    ] = None,
    step_m: Annotated[
        float | None, typer.Option("--step", help="Grid step [m]; default 1/200 of the area.")
    ] = None,
    sigma_deg: SigmaOption = 1.0,
    convention: ConventionOption = Convention.AZIMUTH_POLAR,
    fov_deg: FovOption = None,
    min_polar_deg: MinPolarOption = 0.0,
    min_beacons: Annotated[int, typer.Option("--min-beacons", help="Beacons a fix needs (AOA: 2).")] = 2,
    plot: PlotOption = None,
    csv: Annotated[
        Path | None, typer.Option("--csv", help="Write x_m,y_m,dop,sigma_p_m per grid point.")
    ] = None,
    as_json: JsonOption = False,
) -> None:
    """DOP / sigma_p map of any beacon map over a plane of a room, with coverage."""
    from optiloc.planning import room_map

    beacon_map = load_beacons(beacons)
    room = room_map(
        beacon_map,
        receiver_height_m=height_m,
        area=_area(area),
        step_m=step_m,
        sigma_rad=_sigma_rad(sigma_deg),
        convention=convention,
        fov=_fov(fov_deg, min_polar_deg),
        min_beacons=min_beacons,
    )
    if csv is not None:
        gx, gy = np.meshgrid(room.x_m, room.y_m)
        columns = np.column_stack([gx.ravel(), gy.ravel(), room.result.dop.ravel(), room.sigma_p_m().ravel()])
        buffer = io.StringIO()
        np.savetxt(buffer, columns, delimiter=",", header="x_m,y_m,dop,sigma_p_m", comments="", fmt="%.9g")
        write_text(csv, buffer.getvalue())

    def draw() -> Any:
        from optiloc.plot import new_figure, plot_room_map

        figure, axes = new_figure(1, width_in=6.4, height_in=5.0)
        plot_room_map(room, axes[0], title=f"{beacons.name}: receiver plane z = {height_m:g} m")
        return figure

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
        "plot": _save_plot(plot, draw),
    }

    def render() -> None:
        table = Table(
            title=f"{beacons.name}: {len(beacon_map)} beacons, plane z = {height_m:g} m, {convention.value}"
        )
        for column in ("grid", "coverage", "mean sigma_p [cm]", "std [cm]", "max [cm]", "mean DOP"):
            table.add_column(column, justify="right")
        table.add_row(
            f"{len(room.y_m)} x {len(room.x_m)}",
            f"{100 * stats.coverage:.1f}%",
            _cm(stats.mean_sigma_p_m),
            _cm(stats.std_sigma_p_m),
            _cm(stats.max_sigma_p_m),
            f"{stats.mean_dop:.4f}",
        )
        stdout.print(table)
        if stats.n_undefined:
            stdout.print(
                f"{stats.n_undefined} grid points lie directly below a beacon, where the azimuth-polar DOP "
                "is undefined; they are left out (--convention isotropic has a value there)"
            )
        _print_written(document)

    _emit(as_json, document, render)


# ----------------------------------------------------------------------------------------- beacons


def _report_map(beacon_map: BeaconMap, path: Path, as_json: bool, verb: str) -> None:
    positions = beacon_map.positions
    low, high = positions.min(axis=0), positions.max(axis=0)
    document = {
        "path": str(path),
        "n_beacons": len(beacon_map),
        "ids": list(beacon_map.ids),
        "min_m": low.tolist(),
        "max_m": high.tolist(),
        "with_codes": len(beacon_map.codes),
    }

    def render() -> None:
        stdout.print(
            f"{verb} {path}: {len(beacon_map)} beacons, x {low[0]:g}..{high[0]:g} m, "
            f"y {low[1]:g}..{high[1]:g} m, "
            f"z {low[2]:g}..{high[2]:g} m, {len(beacon_map.codes)} with codes"
        )

    _emit(as_json, document, render)


OutputOption = Annotated[
    Path, typer.Option("-o", "--output", help="Beacon file to write (.yaml, .json, .csv).")
]


@beacons_app.command("cell")
def beacons_cell(
    output: OutputOption,
    layout: Annotated[LayoutName, typer.Option("--layout", help="Equal-density cell.")] = LayoutName.SQUARE,
    a_m: Annotated[float, typer.Option("--a", help="Density parameter a [m].")] = 1.0,
    height_m: Annotated[float, typer.Option("--height", help="Beacon height z [m].")] = 1.0,
    as_json: JsonOption = False,
) -> None:
    """Write one equal-density cell of paper 001 Fig. 4, centred on the origin."""
    beacon_map = cell_layout(layout.value, a_m, height_m)
    _report_map(beacon_map, save_beacons(beacon_map, output), as_json, "wrote")


@beacons_app.command("tessellate")
def beacons_tessellate(
    output: OutputOption,
    area: Annotated[str, typer.Option("--area", help="Room rectangle x0,y0,x1,y1 [m].")],
    layout: Annotated[
        LayoutName, typer.Option("--layout", help="Cell to tile the room with.")
    ] = LayoutName.HEXAGON,
    a_m: Annotated[float, typer.Option("--a", help="Density parameter a [m].")] = 1.0,
    height_m: Annotated[float, typer.Option("--height", help="Beacon height z [m].")] = 1.0,
    as_json: JsonOption = False,
) -> None:
    """Write the periodic tessellation of a cell over a rectangular room (one cell at its centre)."""
    rectangle = _area(area)
    assert rectangle is not None
    beacon_map = tessellation_layout(layout.value, a_m, height_m, rectangle)
    _report_map(beacon_map, save_beacons(beacon_map, output), as_json, "wrote")


@beacons_app.command("grid")
def beacons_grid(
    output: OutputOption,
    n_x: Annotated[int, typer.Option("--nx", help="Beacons along x.")] = 3,
    n_y: Annotated[int, typer.Option("--ny", help="Beacons along y.")] = 3,
    spacing_m: Annotated[float, typer.Option("--spacing", help="Grid spacing [m].")] = 0.5,
    height_m: Annotated[float, typer.Option("--height", help="Beacon height z [m].")] = 1.0,
    center: Annotated[str, typer.Option("--center", help="Grid centre x,y [m].")] = "0,0",
    as_json: JsonOption = False,
) -> None:
    """Write a rectangular grid of beacons (paper 000's experiment is 3 x 3)."""
    cx, cy = _floats(center, 2, ",", "--center")
    beacon_map = grid_layout(n_x, n_y, spacing_m, height_m, (cx, cy))
    _report_map(beacon_map, save_beacons(beacon_map, output), as_json, "wrote")


@beacons_app.command("check")
def beacons_check(
    path: Annotated[Path, typer.Argument(help="Beacon file (.yaml, .json, .csv).")],
    as_json: JsonOption = False,
) -> None:
    """Validate a beacon file and summarise it."""
    _report_map(load_beacons(path), path, as_json, "ok")


# ------------------------------------------------------------------------------------ demo, bench


@app.command("demo")
def demo(
    out: Annotated[Path, typer.Option("--out", help="Folder for the table and figures.")] = Path(
        "demo-output"
    ),
    as_json: JsonOption = False,
) -> None:
    """Reproduce paper 001's DOP analysis (Table I, Figs. 5 and 6) and map a tessellated room."""
    from optiloc.demo import run_dop_demo

    with _progress(not as_json) as step:
        report = run_dop_demo(out, on_step=step)
    document = {
        "out_dir": str(report.out_dir),
        "table": [row.as_dict() for row in report.table],
        "min_ratios_120deg": report.min_ratios,
        "room_coverage": report.room_coverage,
        "room_mean_sigma_p_m": report.room_mean_sigma_p_m,
        "files": [str(path) for path in report.files],
    }

    def render() -> None:
        stdout.print(_table_i(report.table, report.min_ratios))
        stdout.print(
            f"4 x 3 m room of hexagon cells, h = 1.2 m, FOV 3-60 deg, isotropic convention: "
            f"coverage {100 * report.room_coverage:.1f}%, "
            f"mean sigma_p {_cm(report.room_mean_sigma_p_m)} cm"
        )
        stdout.print(
            f"wrote {len(report.files)} files to {report.out_dir}/: "
            + ", ".join(p.name for p in report.files)
        )

    _emit(as_json, document, render)


@app.command("bench")
def bench(
    repeats: Annotated[int, typer.Option("--repeats", help="Repeats per measurement (median).")] = 5,
    only: Annotated[list[str] | None, typer.Option("--only", help="Run only these benchmarks.")] = None,
    as_json: JsonOption = False,
) -> None:
    """Speed of optiloc against baselines measured in the same run."""
    from optiloc.bench import BENCHMARKS, run_benchmarks

    names = only or list(BENCHMARKS)
    rows = []
    with _progress(not as_json) as step:
        for name in names:
            step(f"benchmark {name}")
            rows += run_benchmarks(repeats, [name])

    def render() -> None:
        table = Table(title=f"optiloc bench (median of {repeats} repeats)")
        for column in ("benchmark", "value", "baseline", "unit", "ratio", "baseline is"):
            table.add_column(column, justify="left" if column in ("benchmark", "baseline is") else "right")
        for row in rows:
            table.add_row(
                row.name,
                f"{row.value:.4g}",
                f"{row.baseline:.4g}",
                row.unit,
                f"{row.ratio:.1f}x",
                row.baseline_name,
            )
        stdout.print(table)

    _emit(as_json, [row.as_dict() for row in rows], render)


def main(argv: Sequence[str] | None = None) -> None:
    """Entry point of the ``optiloc`` console script.

    optiloc errors and usage errors become one line on stderr and exit code 2 (usage errors keep
    click's own code); nothing is printed on stdout then.
    """
    try:
        code = app(args=list(argv) if argv is not None else None, prog_name="optiloc", standalone_mode=False)
    except OptilocError as error:
        stderr.print(f"optiloc: error: {error}", soft_wrap=True)
        raise SystemExit(2) from None
    except typer.TyperException as error:  # click's usage errors: bad option, missing argument
        if error.format_message():  # an empty one follows the help shown for a bare group
            stderr.print(f"optiloc: error: {error.format_message()} (see --help)", soft_wrap=True)
        raise SystemExit(error.exit_code) from None
    except typer.Abort:
        stderr.print("optiloc: aborted")
        raise SystemExit(130) from None
    raise SystemExit(code if isinstance(code, int) else 0)
