"""``optiloc sweep``: a grid of designs (layout x density x height x field of view x sigma), on Dask."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from rich.table import Table

from optiloc.cli._common import JsonOption, emit, parse_area, progress_bar, stdout
from optiloc.errors import InputError

__all__ = ["sweep"]


def _values(text: str, option: str) -> list[float]:
    """``a,b,c`` or ``start:stop:step`` (both ends included where the step divides them)."""
    try:
        if ":" in text:
            start, stop, step = (float(part) for part in text.split(":"))
            if not (step > 0 and stop >= start and (stop - start) / step <= 10_000):
                raise ValueError
            return [float(v) for v in start + step * np.arange(math.floor((stop - start) / step + 1e-9) + 1)]
        values = [float(part) for part in text.split(",")]
    except ValueError:
        raise InputError(f"{option}: expected numbers a,b,c or start:stop:step, got {text!r}") from None
    if not all(map(math.isfinite, values)):
        raise InputError(f"{option}: expected finite numbers, got {text!r}")
    return values


def sweep(
    output: Annotated[Path, typer.Option("-o", "--output", help="The table to write (CSV).")] = Path("sweep.csv"),
    parquet: Annotated[
        Path | None, typer.Option("--parquet", help="Also write the table as Parquet, when it is complete.")
    ] = None,
    layouts: Annotated[str, typer.Option("--layouts", help="Comma-separated cells.")] = "triangle,square,hexagon",
    densities: Annotated[str, typer.Option("--a", help="Densities a [m]: a,b,c or start:stop:step.")] = "0.8:2.0:0.4",
    heights: Annotated[str, typer.Option("--height", help="Ceiling heights [m].")] = "2.4,2.8,3.2",
    fovs: Annotated[str, typer.Option("--fov-deg", help="Full fields of view [deg].")] = "90,120",
    sigmas: Annotated[str, typer.Option("--sigma-deg", help="Angular errors [deg].")] = "0.5,1",
    area_text: Annotated[str, typer.Option("--area", help="Room x0,y0,x1,y1 [m].")] = "0,0,6,4",
    receiver_m: Annotated[float, typer.Option("--receiver-height", help="Receiver height [m].")] = 1.0,
    step_m: Annotated[float, typer.Option("--step", help="Floor grid of the DOP [m].")] = 0.25,
    trials: Annotated[int, typer.Option("--trials", help="Monte Carlo receivers per point.")] = 200,
    seed: Annotated[int, typer.Option("--seed", help="Random seed.")] = 0,
    workers: Annotated[int, typer.Option("--workers", help="Processes of a local Dask cluster; 1: serial.")] = 1,
    scheduler: Annotated[
        str | None, typer.Option("--scheduler", help="Address of a running Dask scheduler (tcp://host:8786).")
    ] = None,
    as_json: JsonOption = False,
) -> None:
    """Sweep designs over a room: per layout, density, ceiling height, field of view and angular
    error, the DOP over the floor (mean and 95th-percentile sigma_p, coverage) and a Monte Carlo of
    the AOA solver (RMSE, 95th-percentile error). Rows are written as they finish; the same table
    comes out serially, on a local Dask cluster (--workers) or on another (--scheduler)."""
    from optiloc._files import CsvStream, write_parquet
    from optiloc.sweep import SWEEP_COLUMNS, run_sweep, sweep_grid

    area = parse_area(area_text)
    assert area is not None
    points = sweep_grid(
        [name.strip() for name in layouts.split(",")], _values(densities, "--a"), _values(heights, "--height"),
        _values(fovs, "--fov-deg"), _values(sigmas, "--sigma-deg"), area=area, receiver_m=receiver_m, step_m=step_m,
        trials=trials, seed=seed,
    )  # fmt: skip
    # rows as they finish first (an interrupted sweep keeps them), then the whole table in order
    with CsvStream(output, SWEEP_COLUMNS) as stream, progress_bar("sweep", not as_json) as advance:
        rows = run_sweep(
            points, workers=workers, scheduler=scheduler,
            on_row=lambda row: stream.write_row(row[c] for c in SWEEP_COLUMNS), on_progress=advance,
        )  # fmt: skip
    with CsvStream(output, SWEEP_COLUMNS) as stream:
        for row in rows:
            stream.write_row(row[c] for c in SWEEP_COLUMNS)
    if parquet is not None:
        write_parquet(parquet, SWEEP_COLUMNS, rows)
    document: dict[str, Any] = {"output": str(output), "parquet": str(parquet) if parquet else None,
                                "points": len(rows), "rows": rows}  # fmt: skip

    def render() -> None:
        table = Table(title=f"Sweep: {len(rows)} points, written to {output}")
        for column in ("layout", "a [m]", "h [m]", "fov", "sigma", "beacons", "coverage", "sigma_p p95 [cm]",
                       "error p95 [cm]"):  # fmt: skip
            table.add_column(column, justify="right")
        for row in rows[:20]:
            table.add_row(row["layout"], f"{row['a_m']:g}", f"{row['height_m']:g}", f"{row['fov_deg']:g}",
                          f"{row['sigma_deg']:g}", str(row["beacons"]), f"{100 * row['coverage']:.0f} %",
                          f"{100 * row['p95_sigma_p_m']:.2f}", f"{100 * row['p95_error_m']:.2f}")  # fmt: skip
        stdout.print(table)
        if len(rows) > 20:
            stdout.print(f"... {len(rows) - 20} more rows in {output}")

    emit(as_json, document, render)
