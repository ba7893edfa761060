"""Shared pieces of the command line: consoles, options, output, parsing."""

from __future__ import annotations

import json
import math
import os
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    SpinnerColumn,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from optiloc._files import jsonable
from optiloc.dop import Convention
from optiloc.errors import InputError
from optiloc.geometry import FieldOfView

# piped output has no terminal width: rich would wrap tables at 80 columns, so 120 unless COLUMNS says
stdout = Console(highlight=False, markup=False, width=None if sys.stdout.isatty() or "COLUMNS" in os.environ else 120)
stderr = Console(stderr=True, highlight=False, markup=False)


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
    typer.Option("--fov-deg", help="Receiver FOV, full angle [deg]; default 180 (the hemisphere it faces)."),
]
MinPolarOption = Annotated[
    float, typer.Option("--min-polar-deg", help="Smallest usable polar angle [deg] (paper 001: 3).")
]


def emit(as_json: bool, document: Any, render: Callable[[], None]) -> None:
    """Print ``document`` as one JSON line on stdout, or call ``render`` for humans."""
    if as_json:
        sys.stdout.write(json.dumps(jsonable(document)) + "\n")  # not the console: rich would wrap the line
    else:
        render()


@contextmanager
def progress(enabled: bool = True) -> Iterator[Callable[[str], None]]:
    """A spinner on stderr; yields ``step(description)``."""
    with Progress(
        SpinnerColumn(),
        TextColumn("{task.description}"),
        TimeElapsedColumn(),
        console=stderr,
        transient=True,
        disable=not enabled or not stderr.is_terminal,  # no control codes in a redirected stderr
    ) as progress:
        task = progress.add_task("starting", total=None)
        yield lambda description: progress.update(task, description=description)


@contextmanager
def progress_bar(description: str, enabled: bool = True) -> Iterator[Callable[[int, int | None], None]]:
    """A progress bar on stderr; yields ``advance(done, total_or_None)``."""
    with Progress(
        TextColumn(description),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=stderr,
        transient=True,
        disable=not enabled or not stderr.is_terminal,
    ) as bar:
        task = bar.add_task(description, total=None)
        yield lambda done, total: bar.update(task, completed=done, total=total)


def fov_option(fov_deg: float | None, min_polar_deg: float) -> FieldOfView | None:
    if fov_deg is None:
        # the default hemisphere, less the cone about the axis that ``min_polar_deg`` cuts out
        return None if min_polar_deg == 0.0 else FieldOfView(math.pi / 2.0, math.radians(min_polar_deg))
    return FieldOfView.from_degrees(fov_deg, min_polar_deg)


def check_seed(seed: int) -> int:
    """A ``--seed`` as numpy's generators take it: 0 or more (:class:`InputError` otherwise)."""
    if seed < 0:
        raise InputError(f"--seed must be 0 or more, got {seed}")
    return seed


def sigma_option(sigma_deg: float) -> float:
    if not math.isfinite(sigma_deg) or sigma_deg <= 0.0:
        raise InputError(f"--sigma-deg must be a positive number of degrees, got {sigma_deg:g}")
    return math.radians(sigma_deg)


def parse_floats(text: str, count: int, separator: str, option: str) -> list[float]:
    parts = text.split(separator)
    try:
        values = [float(part) for part in parts]
    except ValueError:
        values = []
    if len(values) != count or not all(map(math.isfinite, values)):
        raise InputError(f"{option}: expected {count} numbers separated by {separator!r}, got {text!r}")
    return values


def parse_bounds(text: str | None) -> tuple[float, float, float, float, float, float] | None:
    """``--bounds x0,y0,z0,x1,y1,z1`` [m] as a box, or ``None`` when not given."""
    if text is None:
        return None
    values = parse_floats(text, 6, ",", "--bounds")
    return values[0], values[1], values[2], values[3], values[4], values[5]


def parse_area(text: str | None) -> tuple[float, float, float, float] | None:
    if text is None:
        return None
    x_min, y_min, x_max, y_max = parse_floats(text, 4, ",", "--area")
    return x_min, y_min, x_max, y_max


def save_plot(path: Path | None, draw: Callable[[], Any]) -> str | None:
    if path is None:
        return None
    from optiloc.plot import save_figure  # matplotlib, slow to import, only when a figure is asked for

    return str(save_figure(draw(), path))


def print_written(document: dict[str, Any]) -> None:
    """Name the files a command wrote (its ``csv`` and ``plot`` entries)."""
    for key in ("csv", "plot"):
        if document.get(key):
            stdout.print(f"{key}: {document[key]}")


def cm(metres: float) -> str:
    return "n/a" if not math.isfinite(metres) else f"{100.0 * metres:.3f}"
