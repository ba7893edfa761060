"""The ``optiloc`` command. Thin: parse, call one public function, print.

Every command that reports numbers takes ``--json`` and then prints one JSON document on stdout and
nothing else. Bad input prints one line on stderr and exits with code 2.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from optiloc import __version__
from optiloc.cli._common import JsonOption, cm, emit, progress, progress_bar, stderr, stdout
from optiloc.cli.beacons import beacons_app
from optiloc.cli.camera import camera_app
from optiloc.cli.design import design, report
from optiloc.cli.dop import dop_app, table_i_table
from optiloc.cli.ids import ids_app
from optiloc.cli.photodiode import photodiode_app, tdoa_app
from optiloc.cli.rss import rss_app
from optiloc.cli.solve import integrity, montecarlo, solve_app
from optiloc.cli.sweep import sweep
from optiloc.cli.track import track
from optiloc.cli.video import evaluate, locate, locate_image, render, scene_app
from optiloc.errors import OptilocError, shorten

__all__ = ["app", "main"]

_LONGEST_ERROR = 300 - len("optiloc: error: ")
"""Characters of an error's text on stderr: with its prefix, a line of at most 300."""

app = typer.Typer(
    rich_markup_mode=None,
    name="optiloc",
    help="Optical (visible-light) indoor positioning: beacons, DOP, room design, solvers, video to positions.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)
app.add_typer(dop_app, name="dop")
app.add_typer(beacons_app, name="beacons")
app.add_typer(solve_app, name="solve")
app.add_typer(camera_app, name="camera")
app.add_typer(ids_app, name="ids")
app.command("design")(design)
app.command("report")(report)
app.command("sweep")(sweep)
app.command("montecarlo")(montecarlo)
app.command("integrity")(integrity)
app.add_typer(scene_app, name="scene")
app.command("render")(render)
app.command("locate")(locate)
app.command("locate-image")(locate_image)
app.command("evaluate")(evaluate)
app.command("track")(track)
app.add_typer(tdoa_app, name="tdoa")
app.add_typer(photodiode_app, name="photodiode")
app.add_typer(rss_app, name="rss")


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


@app.command("demo")
def demo(
    out: Annotated[Path, typer.Option("--out", help="Folder for the clip, fixes, tables and figures.")] = Path(
        "demo-output"
    ),
    dop: Annotated[
        bool, typer.Option("--dop", help="Instead: paper 001's DOP analysis (Table I, Figs. 5, 6).")
    ] = False,
    as_json: JsonOption = False,
) -> None:
    """The main job on the embedded default scene: render paper 000's experiment (12 static positions and
    a 1 m slide at 0.5 m/s) to H.264, locate it with AOA and with the orientation-free pose, and score
    the fixes against the truth."""
    if dop:
        _dop_demo(out, as_json)
        return
    from optiloc.demo import run_video_demo

    with progress_bar("end-to-end demo", not as_json) as advance:
        report = run_video_demo(out, on_frame=advance)
    document = {
        "out_dir": str(report.out_dir),
        "frames": report.frames,
        "render_seconds": report.render_seconds,
        "methods": {r.method: {**r.evaluation.as_dict(), "locate_seconds": r.seconds} for r in report.results},
        "files": [str(path) for path in report.files],
    }

    def render() -> None:
        table = Table(title=f"default scene, {report.frames} frames at 240 fps (H.264): 3D error of the fixes [mm]")
        for column in ("method", "windows", "fixes", "mean", "median", "p95", "max", "ids in view", "fps"):
            table.add_column(column, justify="right")
        for result in report.results:
            evaluation = result.evaluation
            for label, stats in (("static", evaluation.static), ("moving", evaluation.moving)):
                rate = 100.0 * evaluation.identified / evaluation.in_view if evaluation.in_view else math.nan
                table.add_row(
                    result.method, label, str(stats.count), *(f"{1000 * v:.3f}" for v in
                    (stats.mean_m, stats.median_m, stats.p95_m, stats.max_m)), f"{rate:.1f}%",
                    f"{report.frames / result.seconds:.0f}",
                )  # fmt: skip
        stdout.print(table)
        stdout.print(
            "paper 000 measured 1.4 cm (AOA) and 3.9 cm (ADOA) with a real GoPro; this camera is ideal (no "
            "calibration error): see README for the imperfect one"
        )
        stdout.print(
            f"wrote {len(report.files)} files to {report.out_dir}/: " + ", ".join(p.name for p in report.files)
        )

    emit(as_json, document, render)


def _dop_demo(out: Path, as_json: bool) -> None:
    """Reproduce paper 001's DOP analysis (Table I, Figs. 5 and 6) and map a tessellated room."""
    from optiloc.demo import run_dop_demo

    with progress(not as_json) as step:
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
        stdout.print(table_i_table(report.table, report.min_ratios))
        stdout.print(
            f"4 x 3 m room of hexagon cells, h = 1.2 m, FOV 3-60 deg, isotropic convention: "
            f"coverage {100 * report.room_coverage:.1f}%, "
            f"mean sigma_p {cm(report.room_mean_sigma_p_m)} cm"
        )
        stdout.print(
            f"wrote {len(report.files)} files to {report.out_dir}/: " + ", ".join(p.name for p in report.files)
        )

    emit(as_json, document, render)


@app.command("compile")
def compile_kernels(as_json: JsonOption = False) -> None:
    """Compile every kernel now, not on its first use (cached on disk; make runs this)."""
    from optiloc.warm import compile_kernels as compile_all

    with progress(not as_json) as step:
        seconds = compile_all(step)

    def render() -> None:
        tasks = {name: took for name, took in seconds.items() if name != "wall"}
        longest = max(tasks, key=tasks.__getitem__)
        stdout.print(
            f"compiled the kernels in {seconds['wall']:.1f} s: {len(tasks)} tasks, {sum(tasks.values()):.1f} s in all, "
            f"the longest {longest} ({tasks[longest]:.1f} s)"
        )

    emit(as_json, {"seconds": seconds}, render)


@app.command("bench")
def bench(
    repeats: Annotated[int, typer.Option("--repeats", help="Repeats per measurement (median).")] = 5,
    only: Annotated[list[str] | None, typer.Option("--only", help="Run only these benchmarks.")] = None,
    save: Annotated[Path | None, typer.Option("--save", help="Write the run to this JSON file.")] = None,
    compare: Annotated[
        Path | None, typer.Option("--compare", help="Compare with a run saved earlier by --save.")
    ] = None,
    saved: Annotated[
        Path | None, typer.Option("--from", help="Show (or compare) a saved run instead of measuring.")
    ] = None,
    as_json: JsonOption = False,
) -> None:
    """Speed of optiloc against baselines measured in the same run."""
    from optiloc.bench import BENCHMARKS, compare_runs, load_run, run_benchmarks, save_run
    from optiloc.bench.history import run_document

    earlier = load_run(compare)[1] if compare is not None else None  # a bad file fails before the work
    if saved is not None:
        document, rows = load_run(saved)
        repeats = document.get("repeats", repeats)  # load_run checked it
    else:
        rows = []
        with progress(not as_json) as step:
            for name in only or list(BENCHMARKS):
                step(f"benchmark {name}")
                rows += run_benchmarks(repeats, [name])
        document = run_document(rows, repeats)
    if save is not None:
        save_run(document, save)
    changes = compare_runs(rows, earlier) if earlier is not None else None
    if changes is not None:
        document["compared_with"] = str(compare)
        document["changes"] = [change.as_dict() for change in changes]

    def render() -> None:
        where = f"{saved}: {document.get('date')}, {document.get('machine')}" if saved is not None else "this run"
        table = Table(title=f"optiloc bench (median of {repeats} repeats; {where})")
        for column in ("benchmark", "value", "p95 / max", "baseline", "p95 / max", "unit", "ratio", "baseline is"):
            table.add_column(column, justify="left" if column in ("benchmark", "baseline is") else "right")
        for row in rows:
            table.add_row(
                row.name,
                f"{row.value:.4g}",
                f"{row.spread.p95:.4g} / {row.spread.max:.4g}" if row.spread else "",
                f"{row.baseline:.4g}",
                f"{row.baseline_spread.p95:.4g} / {row.baseline_spread.max:.4g}" if row.baseline_spread else "",
                row.unit,
                f"{row.ratio:.2f}x",
                row.baseline_name,
            )
        stdout.print(table)
        if changes is not None:
            compared = Table(title=f"against {compare} (change of the ratio: above 1 is better now)")
            for column in ("benchmark", "baseline is", "then", "now", "unit", "change"):
                compared.add_column(column, justify="left" if column in ("benchmark", "baseline is") else "right")
            for change in changes:
                compared.add_row(
                    change.name, change.baseline_name, f"{change.earlier_value:.4g}", f"{change.value:.4g}",
                    change.unit, f"{change.change:.2f}x",
                )  # fmt: skip
            stdout.print(compared)
        if save is not None:
            stdout.print(f"saved the run to {save}")

    emit(as_json, document, render)


def main(argv: Sequence[str] | None = None) -> None:
    """Entry point of the ``optiloc`` console script.

    optiloc errors and usage errors become one line on stderr and exit code 2 (usage errors keep
    click's own code); nothing is printed on stdout then.
    """
    try:
        # standalone_mode=False: click raises its errors instead of exiting, so they are reported here
        code = app(args=list(argv) if argv is not None else None, prog_name="optiloc", standalone_mode=False)
    except OptilocError as error:
        # one line, whatever the error quotes of its input (a file's 200,000-character field)
        stderr.print(f"optiloc: error: {shorten(str(error), _LONGEST_ERROR)}", soft_wrap=True)
        raise SystemExit(2) from None
    except typer.TyperException as error:  # click's usage errors: bad option, missing argument
        if type(error).__name__ == "NoArgsIsHelpError":  # a bare command group: its help, as asked
            stdout.print(error.format_message())
            raise SystemExit(0) from None
        text = shorten(error.format_message(), _LONGEST_ERROR - len(" (see --help)"))
        stderr.print(f"optiloc: error: {text} (see --help)", soft_wrap=True)
        raise SystemExit(error.exit_code) from None
    except typer.Abort:
        stderr.print("optiloc: aborted")
        raise SystemExit(130) from None  # 128 + SIGINT: the shell's code for Ctrl-C
    raise SystemExit(code if isinstance(code, int) else 0)
