"""``optiloc design``: the fewest beacons that meet a requirement in a room."""

from __future__ import annotations

import json
import math
import time
from contextlib import nullcontext
from dataclasses import replace
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.table import Table

from optiloc._files import jsonable, parse_document, provenance, read_text, write_text
from optiloc.cli._common import JsonOption, PlotOption, check_seed, cm, emit, progress_bar, save_plot, stdout
from optiloc.errors import FileFormatError, InputError

__all__ = ["design", "report"]


FORMAT = "optiloc-design/2"
"""The ``format`` of a saved design (``optiloc design --save``)."""


def design(
    spec: Annotated[str | None, typer.Argument(help="Design file (.yaml/.json), or an embedded one: office.")] = None,
    output: Annotated[
        Path | None, typer.Option("-o", "--output", help="Write the design's beacon map (.yaml, .json, .csv).")
    ] = None,
    trials: Annotated[int, typer.Option("--trials", help="Monte Carlo trials of the check; 0 skips it.")] = 1000,
    seed: Annotated[int, typer.Option("--seed", help="Random seed of the check.")] = 0,
    plot: PlotOption = None,
    save: Annotated[Path | None, typer.Option("--save", help="Write the result to this JSON file.")] = None,
    saved: Annotated[Path | None, typer.Option("--from", help="Show a saved result instead of designing.")] = None,
    table: Annotated[
        Path | None, typer.Option("--table", help="A building (several rooms): write its table (CSV).")
    ] = None,
    parquet: Annotated[
        Path | None, typer.Option("--parquet", help="A building: also write its table as Parquet.")
    ] = None,
    workers: Annotated[int, typer.Option("--workers", help="A building: processes of a local Dask cluster.")] = 1,
    scheduler: Annotated[
        str | None, typer.Option("--scheduler", help="A building: address of a running Dask scheduler.")
    ] = None,
    as_json: JsonOption = False,
) -> None:
    """Design a room: the lattice (triangle, square, hexagon; density, rotation, offset) with the
    fewest beacons that meets the requirement, the best of the other families, paper 001's rule of
    thumb, and a Monte Carlo check with the real solver. A building (a file listing rooms, or a
    folder of design files) gets one row per room, on Dask with --workers or --scheduler."""
    if saved is not None:
        if spec is not None:
            raise InputError("give a design file or --from a saved result, not both")
        document = parse_document(saved, read_text(saved), "json")
        if not isinstance(document, dict) or document.get("format") != FORMAT:
            raise FileFormatError(saved, "format", f"expected {FORMAT!r}: a file saved by optiloc design --save")
        emit(as_json, document, lambda: _render(document))
        return
    if spec is None:
        raise InputError("give a design file (or an embedded design: office), or --from a saved result")
    from optiloc.design import load_building

    rooms = load_building(spec)
    if len(rooms) > 1:
        if output is not None or plot is not None or save is not None:
            raise InputError("a building writes its table (--table); -o, --plot and --save are for one room")
        _building(rooms, table, parquet, workers, scheduler, as_json)
        return
    if table is not None or parquet is not None:
        raise InputError("--table and --parquet are a building's (several rooms); one room writes -o and --save")
    _check_run(trials, seed)
    document = _designed(rooms[0], output, trials, seed, plot, not as_json)
    if save is not None:
        write_text(save, json.dumps(jsonable(document), indent=1) + "\n")
    emit(as_json, document, lambda: _render(document))


def _building(
    rooms: list[Any], table: Path | None, parquet: Path | None, workers: int, scheduler: str | None, as_json: bool
) -> None:
    """Design every room (on Dask when asked), write the table, print it."""
    from optiloc._files import CsvStream, write_parquet
    from optiloc._parallel import run_tasks
    from optiloc.design import ROOM_COLUMNS, room_row

    done: list[int] = []  # rooms finished, in the order they finished
    with (
        progress_bar("rooms", not as_json) as advance,
        CsvStream(table, ROOM_COLUMNS) if table is not None else nullcontext() as stream,
    ):  # rows as they finish: an interruption keeps them

        def finished(index: int, row: dict[str, Any]) -> None:
            if stream is not None:
                stream.write_row(row[c] for c in ROOM_COLUMNS)
            done.append(index)
            advance(len(done), len(rooms))

        rows = run_tasks(room_row, rooms, workers=workers, scheduler=scheduler, on_result=finished)
    if table is not None:  # then the whole table, in the rooms' order
        with CsvStream(table, ROOM_COLUMNS) as ordered:
            for row in rows:
                ordered.write_row(row[c] for c in ROOM_COLUMNS)
    if parquet is not None:
        write_parquet(parquet, ROOM_COLUMNS, rows)
    document = {"rooms": rows, "beacon_count": sum(row["beacon_count"] for row in rows),
                "meets_requirement": all(row["meets_requirement"] for row in rows),
                "table": str(table) if table else None, "parquet": str(parquet) if parquet else None}  # fmt: skip

    def render() -> None:
        listing = Table(title=f"Building: {len(rows)} rooms, {document['beacon_count']} beacons")
        for column in ("room", "meets", "beacons", "new", "layout", "a [m]", "coverage", "error at coverage [cm]"):
            listing.add_column(column, justify="right")
        for row in rows:
            listing.add_row(row["room"], "yes" if row["meets_requirement"] else "no", str(row["beacon_count"]),
                            str(row["new_beacons"]), row["layout"], f"{row['a_m']:.3f}",
                            f"{100 * row['coverage']:.1f} %", cm(row["error_at_coverage_m"]))  # fmt: skip
        stdout.print(listing)
        if table:
            stdout.print(f"wrote {table}")

    emit(as_json, document, render)


def report(
    source: Annotated[
        str,
        typer.Argument(
            help="A design file or embedded design (office), a scene (file or embedded name), or a "
            "fixes CSV from 'optiloc locate -o' (with --truth)."
        ),
    ],
    output: Annotated[Path, typer.Option("-o", "--output", help="The HTML page to write.")] = Path("report.html"),
    truth: Annotated[
        Path | None, typer.Option("--truth", help="Fixes: the truth CSV from 'optiloc render --truth'.")
    ] = None,
    sigma_p_cm: Annotated[
        float, typer.Option("--sigma-p-cm", help="A scene: the sigma_p it is judged against [cm].")
    ] = 1.0,
    coverage: Annotated[float, typer.Option("--coverage", help="A scene: on this share of the floor.")] = 0.95,
    pdf: Annotated[Path | None, typer.Option("--pdf", help="Also print the page as PDF (with Chromium).")] = None,
    trials: Annotated[int, typer.Option("--trials", help="Monte Carlo trials of the check; 0 skips it.")] = 1000,
    seed: Annotated[int, typer.Option("--seed", help="Random seed of the check.")] = 0,
    as_json: JsonOption = False,
) -> None:
    """Write one self-contained HTML report. Of a design (as ``optiloc design``): the verdict, the
    inputs, the designs compared, the room plan with its error map, the expected error distribution
    and the beacons. Of a scene: its beacons judged as a design with its camera. Of a ``locate`` run
    with --truth: its errors, statuses and identification."""
    from optiloc.design import EMBEDDED_DESIGNS, load_design_problem
    from optiloc.design.report import scene_result, write_design_report, write_run_report

    if truth is not None:
        from optiloc.evaluate import evaluate_fixes
        from optiloc.records import load_fixes, load_truth

        evaluation = evaluate_fixes(load_fixes(source), load_truth(truth))
        written = str(write_run_report(evaluation, Path(source).name, truth.name, output))
        document = {"report": written, "kind": "run", "pdf": _pdf(output, pdf), **evaluation.as_dict()}
        emit(as_json, document, lambda: _wrote(document))
        return
    from optiloc.scene import EMBEDDED_SCENES

    if source not in EMBEDDED_DESIGNS and source not in EMBEDDED_SCENES and not Path(source).is_file():
        raise InputError(
            f"{source}: no such file; expected a design file, a scene file, or an embedded design "
            f"({', '.join(EMBEDDED_DESIGNS)}) or scene ({', '.join(EMBEDDED_SCENES)})"
        )
    _check_run(trials, seed)
    if not (0.0 < coverage <= 1.0 and math.isfinite(sigma_p_cm) and sigma_p_cm > 0.0):
        raise InputError(f"--coverage must be in (0, 1] and --sigma-p-cm positive, got {coverage} and {sigma_p_cm}")
    if source in EMBEDDED_DESIGNS or _is_design_file(source):
        result, check, elapsed = _run(load_design_problem(source), trials, seed, not as_json)
        kind = "design"
    else:
        from optiloc.design import check_design
        from optiloc.scene import load_scene

        started = time.perf_counter()
        result = scene_result(load_scene(source), sigma_p_cm / 100.0, coverage)
        elapsed = time.perf_counter() - started
        check = check_design(result.problem, result.best, trials, seed) if trials else None
        kind = "scene"
    written = str(write_design_report(result, check, output))
    document = {"report": written, "kind": kind, "meets_requirement": result.meets,
                "beacon_count": result.best.beacon_count, "layout": result.best.layout, "search_s": elapsed,
                "error_at_coverage_m": result.best.error_at_coverage_m, "pdf": _pdf(output, pdf)}  # fmt: skip
    emit(as_json, document, lambda: _wrote(document))


def _pdf(page: Path, pdf: Path | None) -> str | None:
    """The report printed as PDF when asked (:func:`optiloc.design.report.print_pdf`)."""
    if pdf is None:
        return None
    from optiloc.design.report import print_pdf

    return str(print_pdf(page, pdf))


def _wrote(document: dict[str, Any]) -> None:
    for key in ("report", "pdf"):
        if document.get(key):
            stdout.print(f"wrote {document[key]}")


def _is_design_file(source: str) -> bool:
    """Whether ``source`` is a design file (a mapping with a ``requirement``) rather than a scene."""
    path = Path(source)
    if not path.is_file():
        return False
    kind = "json" if path.suffix.lower() == ".json" else "yaml"
    document = parse_document(path, read_text(path), kind)
    return isinstance(document, dict) and "requirement" in document


def _check_run(trials: int, seed: int) -> None:
    if trials < 0:
        raise InputError(f"--trials must be 0 or more, got {trials}")
    check_seed(seed)


def _run(problem: Any, trials: int, seed: int, bar: bool) -> tuple[Any, Any, float]:
    """The design of ``problem`` (with its identification plan when the file asks for one), its check
    (``None`` without trials, or when no receiver could be drawn) and the search's time [s]."""
    from optiloc.design import check_design, design_room

    started = time.perf_counter()
    with progress_bar("layout families", bar) as advance:
        result = design_room(problem, on_progress=advance)
    elapsed = time.perf_counter() - started
    check = check_design(problem, result.best, trials, seed) if trials else None
    if problem.identification is not None:
        from optiloc.design.identification import identification_plan

        result = replace(result, identification=identification_plan(problem, result.best.beacons))
    return result, check, elapsed


def _designed(
    problem: Any, output: Path | None, trials: int, seed: int, plot: Path | None, bar: bool
) -> dict[str, Any]:
    """Design, check, write what was asked for, and return the result as a JSON-ready document."""
    from optiloc.beacons import save_beacons

    result, check, elapsed = _run(problem, trials, seed, bar)
    problem, best = result.problem, result.best
    coded = result.identification.coded(best.beacons) if result.identification is not None else None
    # with a code per beacon the map is what `optiloc locate` reads; reused codes stay out of it, and a
    # CSV map has no column for codes
    if coded is not None and output is not None and output.suffix.lower() == ".csv":
        coded = None
    written = str(save_beacons(coded or best.beacons, output)) if output is not None else None

    def draw() -> Any:
        from optiloc.plot import design_figure

        return design_figure(problem, best)

    figure = save_plot(plot, draw)
    return {
        "format": FORMAT,
        **provenance(),
        "name": problem.name,
        "meets_requirement": best.meets,
        "beacon_count": best.beacon_count,
        "layout": best.layout,
        "binding": result.binding,
        "requirement": {
            "measure": problem.measure,
            "required_m": problem.required_m,
            "label": problem.requirement_label,
            "coverage": problem.coverage,
            "method": problem.method,
            "min_in_view": problem.min_in_view,
        },
        "new_beacons": best.new_beacons,
        "cost": None if problem.cost_per_beacon is None else problem.cost_per_beacon * best.new_beacons,
        "predicted_error_m": best.error_at_coverage_m,
        "predicted_p95_m": check.predicted_p95_m if check else None,
        "simulated_p95_m": check.simulated_p95_m if check else None,
        "check": check.as_dict() if check else None,
        "design": _summary(best),
        "beacons": best.as_dict()["beacons"],
        "runner_ups": [_summary(d) for d in result.runner_ups],
        "rule_of_thumb": _summary(result.rule_of_thumb) if result.rule_of_thumb else None,
        "identification": result.identification.as_dict() if result.identification else None,
        "candidates": result.candidates,
        "search_s": elapsed,
        "written": written,
        "codes_written": written is not None and coded is not None,
        "plot": figure,
    }


def _render(document: dict[str, Any]) -> None:
    """Print a design document for humans."""
    requirement, best, check = document["requirement"], document["design"], document["check"]
    title = (f"{document['name']}: {requirement['label']} at {100 * requirement['coverage']:g} % of the floor, "
             f"{requirement['method']}")  # fmt: skip
    table = Table(title=title)
    columns = ("design", "layout", "beacons", "a [m]", "rotation [deg]", "coverage", "error at coverage [cm]")
    for column in columns:
        table.add_column(column, justify="right")
    rows = [("chosen" if best["meets_requirement"] else "best achievable", best)]
    rows += [("runner-up", d) for d in document["runner_ups"]]
    if document["rule_of_thumb"] is not None:
        rows.append(("paper 001's min h/a", document["rule_of_thumb"]))
    for label, d in rows:
        table.add_row(label, d["layout"], str(d["beacon_count"]), f"{d['a_m']:.3f}", f"{d['rotation_deg']:g}",
                      f"{100 * d['coverage']:.1f} %", cm(d["error_at_coverage_m"] or math.inf))  # fmt: skip
    stdout.print(table)
    verdict = "meets the requirement" if best["meets_requirement"] else f"does not meet it: {document['binding']}"
    installed = best["beacon_count"] - best["new_beacons"]
    count = f"{best['beacon_count']} beacons" + (
        f" ({best['new_beacons']} new, {installed} installed)" if installed else ""
    )
    cost = f", cost {document['cost']:,.2f}" if document.get("cost") is not None else ""
    stdout.print(f"{count} ({best['layout']}) {verdict}{cost}; {document['candidates']} candidates "
                 f"in {document['search_s']:.1f} s")  # fmt: skip
    if check is not None:
        stdout.print(
            f"Monte Carlo ({check['trials']} trials, {requirement['method']}): 95th percentile error "
            f"{cm(check['simulated_p95_m'] or math.inf)} cm simulated, {cm(check['predicted_p95_m'])} cm predicted "
            f"(ratio {check['ratio'] or math.inf:.2f})"
        )
    identification = document.get("identification")
    if identification:
        stdout.print(_identification_line(identification))
    for path in (document.get("written"), document.get("plot")):
        if path:
            stdout.print(f"wrote {path}")


def _identification_line(plan: dict[str, Any]) -> str:
    """One line on a design's codes (:meth:`optiloc.design.identification.IdentificationPlan.as_dict`)."""
    head = (
        f"identification: a code for each of the {plan['groups']} beacons (written with the map)"
        if plan.get("unique")
        else f"identification: {plan['groups']} code groups (beacons closer than {plan['reuse_distance_m']:.1f} m "
        "differ)"
    )
    if not plan["planned"]:
        return f"{head}; no plan: {plan['reason']}"
    if plan.get("method") == "stripes":
        stripes = plan["stripes_hz"]
        span = f"{stripes[0]:.0f} to {stripes[-1]:.0f} Hz"
        return f"{head}: stripes of a rolling shutter, {len(stripes)} frequencies from {span}"
    frequencies = ", ".join(f"{f:g}" for f in plan["frequencies_hz"])
    count = len(plan["frequencies_hz"])
    return f"{head}: {count} frequencies ({frequencies} Hz) x {len(plan['colours'])} colours at {plan['fps']:g} fps"


def _summary(design: Any) -> dict[str, Any]:
    """A design's summary without its beacons."""
    return {key: value for key, value in design.as_dict().items() if key != "beacons"}
