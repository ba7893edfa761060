"""``optiloc design``: the fewest beacons that meet a requirement in a room."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer
from rich.table import Table

from optiloc.cli._common import JsonOption, PlotOption, cm, emit, progress_bar, save_plot, stdout
from optiloc.errors import InputError

__all__ = ["design"]


def design(
    spec: Annotated[str, typer.Argument(help="Design file (.yaml/.json), or an embedded one: office.")],
    output: Annotated[
        Path | None, typer.Option("-o", "--output", help="Write the design's beacon map (.yaml, .json, .csv).")
    ] = None,
    trials: Annotated[int, typer.Option("--trials", help="Monte Carlo trials of the check; 0 skips it.")] = 1000,
    seed: Annotated[int, typer.Option("--seed", help="Random seed of the check.")] = 0,
    plot: PlotOption = None,
    as_json: JsonOption = False,
) -> None:
    """Design a room: the lattice (triangle, square, hexagon; density, rotation, offset) with the
    fewest beacons that meets the requirement, the best of the other families, paper 001's rule of
    thumb, and a Monte Carlo check with the real solver."""
    import time

    from optiloc.beacons import save_beacons
    from optiloc.design import check_design, design_room, load_design_problem

    if trials < 0:
        raise InputError(f"--trials must be 0 or more, got {trials}")
    problem = load_design_problem(spec)
    started = time.perf_counter()
    with progress_bar("layout families", not as_json) as advance:
        result = design_room(problem, on_progress=advance)
    elapsed = time.perf_counter() - started
    check = check_design(problem, result.best, trials, seed) if trials else None
    written = str(save_beacons(result.best.beacons, output)) if output is not None else None

    def draw() -> Any:
        from optiloc.plot import design_figure

        return design_figure(problem, result.best)

    figure = save_plot(plot, draw)
    best = result.best
    document: dict[str, Any] = {
        "name": problem.name,
        "meets_requirement": best.meets,
        "beacon_count": best.beacon_count,
        "layout": best.layout,
        "binding": result.binding,
        "requirement": {
            "sigma_p_m": problem.sigma_p_m,
            "coverage": problem.coverage,
            "method": problem.method,
            "min_in_view": problem.min_in_view,
        },
        "predicted_sigma_p_m": best.sigma_p_at_coverage_m,
        "predicted_p95_m": check.predicted_p95_m if check else None,
        "simulated_p95_m": check.simulated_p95_m if check else None,
        "check": check.as_dict() if check else None,
        "design": best.as_dict(),
        "beacons": best.as_dict()["beacons"],
        "runner_ups": [_summary(d) for d in result.runner_ups],
        "rule_of_thumb": _summary(result.rule_of_thumb) if result.rule_of_thumb else None,
        "candidates": result.candidates,
        "search_s": elapsed,
        "written": written,
        "plot": figure,
    }

    def render() -> None:
        title = (f"{problem.name}: sigma_p <= {cm(problem.sigma_p_m)} cm at {100 * problem.coverage:g} % of the floor, "
                 f"{problem.method}")  # fmt: skip
        table = Table(title=title)
        columns = ("design", "layout", "beacons", "a [m]", "rotation [deg]", "coverage", "sigma_p at coverage [cm]")
        for column in columns:
            table.add_column(column, justify="right")
        rows = [("chosen" if best.meets else "best achievable", best)]
        rows += [("runner-up", d) for d in result.runner_ups]
        if result.rule_of_thumb is not None:
            rows.append(("paper 001's min h/a", result.rule_of_thumb))
        for label, d in rows:
            table.add_row(label, d.layout, str(d.beacon_count), f"{d.a_m:.3f}", f"{d.rotation_deg:g}",
                          f"{100 * d.coverage:.1f} %", cm(d.sigma_p_at_coverage_m))  # fmt: skip
        stdout.print(table)
        verdict = "meets the requirement" if best.meets else f"does not meet it: {result.binding}"
        stdout.print(f"{best.beacon_count} beacons ({best.layout}) {verdict}; {result.candidates} candidates in "
                     f"{elapsed:.1f} s")  # fmt: skip
        if check is not None:
            stdout.print(
                f"Monte Carlo ({check.trials} trials, {problem.method}): 95th percentile error "
                f"{cm(check.simulated_p95_m)} cm simulated, {cm(check.predicted_p95_m)} cm predicted "
                f"(ratio {check.ratio:.2f})"
            )
        for path in (written, figure):
            if path:
                stdout.print(f"wrote {path}")

    emit(as_json, document, render)


def _summary(design: Any) -> dict[str, Any]:
    """A design's summary without its beacons."""
    return {key: value for key, value in design.as_dict().items() if key != "beacons"}
