"""``optiloc rss``: received-signal-strength positioning (simulate, locate, calibrate, compare)."""

from __future__ import annotations

import math
from dataclasses import replace
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from rich.table import Table

from optiloc.beacons import load_beacons
from optiloc.cli._common import (
    JsonOption,
    PlotOption,
    cm,
    emit,
    parse_bounds,
    parse_floats,
    print_written,
    progress_bar,
    save_plot,
    stdout,
)
from optiloc.errors import FileFormatError, InputError, OptilocError
from optiloc.solve.fix import CONSISTENT_STATUSES

__all__ = ["rss_app"]

rss_app = typer.Typer(
    rich_markup_mode=None,
    help="Received signal strength: simulate readings, locate from them, calibrate the LED model, compare "
    "RSS, TDOA and corner-cube AOA.",
    no_args_is_help=True,
)


class FileForm(StrEnum):
    """RSS measurement file forms."""

    LONG = "long"
    WIDE = "wide"


ModelOption = Annotated[
    Path | None,
    typer.Option("--model", help="RSS model (YAML from 'rss calibrate'); default order 1, one common gain estimated."),
]


def _model(path: Path | None) -> Any:
    from optiloc.rss import RssModel, load_model

    return RssModel() if path is None else load_model(path)


@rss_app.command("simulate")
def simulate(
    beacons: Annotated[Path, typer.Option("--beacons", help="Beacon map of the LEDs (.yaml, .json, .csv).")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Measurement CSV to write.")],
    model_path: ModelOption = None,
    points: Annotated[int, typer.Option("--points", help="Random receiver positions under the LEDs.")] = 20,
    heights: Annotated[
        str, typer.Option("--heights", help="Receiver heights Z0,Z1 [m] drawn from (Z,Z for one height).")
    ] = "0.0,1.2",
    tilt_deg: Annotated[float, typer.Option("--tilt-deg", help="Receivers tilted up to this [deg].")] = 0.0,
    form: Annotated[FileForm, typer.Option("--form", help="long (a row per reading) or wide.")] = FileForm.LONG,
    seed: Annotated[int, typer.Option("--seed", help="Positions and noise seed.")] = 0,
    as_json: JsonOption = False,
) -> None:
    """Write readings at random positions under the LEDs (with the truth), from the model and its noise."""
    from optiloc.rss import save_rss, simulate_rss
    from optiloc.solve.multistart import default_search_bounds

    if points < 1:
        raise InputError(f"--points must be at least 1, got {points}")
    if not (math.isfinite(tilt_deg) and 0.0 <= tilt_deg < 80.0):
        raise InputError(f"--tilt-deg must be in [0, 80), got {tilt_deg:g}")
    beacon_map = load_beacons(beacons)
    model = _model(model_path)
    low, high = parse_floats(heights, 2, ",", "--heights")
    if low > high or high >= beacon_map.positions[:, 2].min():
        raise InputError(f"--heights: expected Z0 <= Z1 below the lowest LED, got {heights}")
    box = default_search_bounds(beacon_map.positions)
    generator = np.random.default_rng(seed)
    positions = generator.uniform([box[0], box[1], low], [box[3], box[4], high], (points, 3))
    normals = None
    if tilt_deg > 0.0:  # uniform in azimuth, and in the cosine of the tilt up to its limit
        azimuth = generator.uniform(0.0, 2.0 * math.pi, points)
        tilt = np.arccos(generator.uniform(math.cos(math.radians(tilt_deg)), 1.0, points))
        normals = np.column_stack([np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth), np.cos(tilt)])
    epochs = simulate_rss(beacon_map, positions, model, normals=normals, rng=generator)
    written = save_rss(epochs, output, form.value)
    document = {"epochs": len(epochs), "leds": len(beacon_map), "form": form.value, "written": str(written)}
    emit(as_json, document, lambda: stdout.print(f"{len(epochs)} epochs of {len(beacon_map)} LEDs -> {written}"))


def _fix_document(fix: Any, truth: Any) -> dict[str, Any]:
    document: dict[str, Any] = fix.as_dict()
    if truth is not None and fix.status.has_position:
        document["error_m"] = float(np.linalg.norm(fix.position_m - truth))
    return document


def _summary(fixes: list[Any], truths: list[Any]) -> dict[str, Any]:
    from optiloc.evaluate import error_stats

    statuses: dict[str, int] = {}
    for fix in fixes:
        statuses[fix.status.value] = statuses.get(fix.status.value, 0) + 1
    scored = [(f, t) for f, t in zip(fixes, truths, strict=True) if t is not None and f.status.has_position]
    errors = [f.position_m - t for f, t in scored]
    sigma = np.array([np.sqrt(np.clip(np.diag(f.covariance_m2), 0.0, None)) for f, _ in scored]).reshape(-1, 3)
    stats = error_stats(np.array(errors).reshape(-1, 3), sigma)
    return {"epochs": len(fixes), "statuses": statuses, "errors": stats.as_dict() if errors else None}


@rss_app.command("locate")
def locate(
    beacons: Annotated[Path, typer.Option("--beacons", help="Beacon map of the LEDs (.yaml, .json, .csv).")],
    measurements: Annotated[
        Path, typer.Option("--measurements", help="RSS CSV, long (t_s,id,rss) or wide (t_s,rss_<id>...).")
    ],
    model_path: ModelOption = None,
    height_m: Annotated[
        float | None, typer.Option("--height", help="Receiver height, if known [m]; else estimated.")
    ] = None,
    estimate_tilt: Annotated[
        bool, typer.Option("--estimate-tilt", help="Estimate the receiver's tilt (else the file's normal, or level).")
    ] = False,
    bounds: Annotated[str | None, typer.Option("--bounds", help="x0,y0,z0,x1,y1,z1 [m] the receiver is in.")] = None,
    prior: Annotated[str | None, typer.Option("--prior", help="x,y,z [m]: of several solutions, the nearest.")] = None,
    keep_blunders: Annotated[
        bool, typer.Option("--keep-blunders", help="Do not search for and leave out blunders.")
    ] = False,
    saturation: Annotated[
        float | None, typer.Option("--saturation", help="Readings at or above this are clipped: not used.")
    ] = None,
    fingerprints: Annotated[
        Path | None,
        typer.Option("--fingerprints", help="Instead: k-nearest neighbours on this survey (an RSS CSV with truth)."),
    ] = None,
    neighbours: Annotated[int, typer.Option("--k", help="Fingerprints: neighbours averaged.")] = 4,
    as_json: JsonOption = False,
) -> None:
    """One fix per epoch of an RSS file: maximum likelihood on the Lambertian model (or fingerprints).

    With truth columns in the file, each fix's error and their statistics are reported. If solving
    fails part-way, the fixes computed so far are printed before the error.
    """
    from optiloc.rss import fingerprint_locate, fingerprints_from_survey, load_rss
    from optiloc.solve import METHODS

    beacon_map = load_beacons(beacons)
    epochs = load_rss(measurements)
    if fingerprints is not None:
        table = fingerprints_from_survey(load_rss(fingerprints))

        def solve(epoch: Any) -> Any:
            return fingerprint_locate(table, epoch, neighbours)

        name = "fingerprint"
    else:
        model = _model(model_path)
        if saturation is not None:
            model = replace(model, saturation=saturation)  # the model checks it (> 0)
        if model.gains is not None:  # what the model lacks is said of the model's file
            measured = {led for epoch in epochs for led in epoch.ids if led in beacon_map.row_of}
            lacking = sorted(measured - set(model.gains))
            if lacking:
                raise FileFormatError(model_path or "", "leds", f"no gain for LED {', '.join(lacking[:5])}")
        if height_m is not None and not (math.isfinite(height_m) and height_m < beacon_map.positions[:, 2].min()):
            raise InputError(f"--height {height_m:g} m is not below the LEDs")
        options: dict[str, Any] = {
            "model": model,
            "height_m": height_m,
            "estimate_tilt": estimate_tilt,
            "bounds": parse_bounds(bounds),
            "prior_m": None if prior is None else parse_floats(prior, 3, ",", "--prior"),
            "reject_blunders": not keep_blunders,
        }

        def solve(epoch: Any) -> Any:
            try:
                return METHODS["rss"].single(epoch, beacon_map, **options)
            except FileFormatError:
                raise
            except InputError as error:  # the options are checked above: what is left is the epoch's
                raise FileFormatError(measurements, f"t = {epoch.time_s:g} s", str(error)) from None

        name = "rss"
    fixes: list[Any] = []
    try:
        with progress_bar(f"{name}: epochs", not as_json and len(epochs) > 1) as advance:
            for number, epoch in enumerate(epochs, start=1):
                fixes.append(solve(epoch))
                advance(number, len(epochs))
    except OptilocError:
        if fixes:  # keep what was computed
            _report(name, fixes, epochs, as_json)
        raise
    _report(name, fixes, epochs, as_json)


def _report(name: str, fixes: list[Any], epochs: list[Any], as_json: bool) -> None:
    truths = [epoch.truth_m for epoch in epochs[: len(fixes)]]
    document: dict[str, Any] = {
        "method": name,
        "fixes": [_fix_document(f, t) for f, t in zip(fixes, truths, strict=True)],
        "summary": _summary(fixes, truths),
    }

    def render() -> None:
        table = Table(title=f"{len(fixes)} fixes by {name}")
        for column in ("t [s]", "status", "x [m]", "y [m]", "z [m]", "sigma [cm]", "error [cm]", "used", "rejected"):
            table.add_column(column, justify="right")
        for fix, row in zip(fixes, document["fixes"], strict=True):
            spread = math.sqrt(float(np.trace(fix.covariance_m2))) if fix.status.has_position else math.nan
            table.add_row(
                f"{fix.time_s:g}",
                fix.status.value,
                *(f"{value:.4f}" for value in fix.position_m),
                cm(spread),
                cm(row.get("error_m", math.nan)),
                str(len(fix.used_ids)),
                ",".join(fix.rejected_ids) or "-",
            )
        stdout.print(table)
        errors = document["summary"]["errors"]
        if errors:
            stdout.print(
                f"error over {errors['count']} fixes: mean {cm(errors['mean_m'])} cm, "
                f"median {cm(errors['median_m'])} cm, 95 % {cm(errors['p95_m'])} cm"
            )

    emit(as_json, document, render)


@rss_app.command("calibrate")
def calibrate(
    beacons: Annotated[Path, typer.Option("--beacons", help="Beacon map of the LEDs (.yaml, .json, .csv).")],
    measurements: Annotated[
        Path, typer.Option("--measurements", help="Reference readings: an RSS CSV with truth x_m,y_m,z_m.")
    ],
    output: Annotated[Path, typer.Option("-o", "--output", help="Model file to write (YAML).")],
    fit: Annotated[
        str, typer.Option("--fit", help="What to fit: gain plus any of order, detector_order (comma-separated).")
    ] = "gain,order",
    start: ModelOption = None,
    as_json: JsonOption = False,
) -> None:
    """Fit each LED's gain and Lambertian order (and the receiver's order) to readings at known points."""
    from optiloc.rss import CALIBRATION_PARAMETERS, calibrate_model, load_rss, save_model

    beacon_map = load_beacons(beacons)
    epochs = load_rss(measurements)
    parts = [part.strip() for part in fit.split(",")]
    if not set(parts) <= set(CALIBRATION_PARAMETERS) or "gain" not in parts:
        raise InputError(f"--fit: expected gain plus any of order, detector_order; got {fit}")
    try:
        result = calibrate_model(epochs, beacon_map, fit=parts, start=_model(start))
    except FileFormatError:
        raise
    except InputError as error:  # --fit is checked above: what is left is the reference points'
        raise FileFormatError(measurements, "", str(error)) from None
    written = save_model(result.model, output, result.ids)
    document: dict[str, Any] = result.as_dict() | {"written": str(written)}

    def render() -> None:
        table = Table(
            title=f"RSS model fitted to {result.readings} readings: relative residual "
            f"{100 * result.residual_rms:.2f} % RMS, {100 * result.max_residual:.2f} % at most"
        )
        for column in ("LED", "gain", "+-", "order", "+-", "residual [%]"):
            table.add_column(column, justify="right")
        for led in document["leds"]:
            table.add_row(
                led["id"], f"{led['gain']:.5g}", f"{led['gain_sigma']:.2g}", f"{led['order']:.4f}",
                f"{led['order_sigma']:.2g}", f"{100 * led['residual_rms_relative']:.2f}",
            )  # fmt: skip
        stdout.print(table)
        stdout.print(f"detector order {result.model.detector_order:.4f} +- {result.model.detector_order_sigma:.2g}")
        if result.uncalibrated:
            stdout.print(f"no usable reading, not in the model: {', '.join(result.uncalibrated)}")
        stdout.print(f"model: {written}")

    emit(as_json, document, render)


@rss_app.command("compare")
def compare(
    spacing_m: Annotated[float, typer.Option("--spacing", help="Floor cell size [m] (paper 002: 0.2).")] = 0.2,
    reflections: Annotated[
        float | None, typer.Option("--reflections", help="Walls reflecting this fraction (first-order, diffuse).")
    ] = None,
    seed: Annotated[int, typer.Option("--seed", help="Noise seed.")] = 0,
    plot: PlotOption = None,
    as_json: JsonOption = False,
) -> None:
    """RSS, TDOA (with and without the tones' amplitudes) and the corner cube over paper 002's floor,
    under the modelled photodiode noise: coverage, errors and each method's Cramer-Rao bound."""
    from optiloc.photodiode import compare_methods, paper_scenario, with_reflections
    from optiloc.plot import method_comparison_figure

    if not (math.isfinite(spacing_m) and 0.05 <= spacing_m <= 2.5):
        raise InputError(f"--spacing must be a cell size in [0.05, 2.5] m, got {spacing_m:g}")
    scenario = paper_scenario()
    if reflections is not None:
        scenario = with_reflections(scenario, reflections)
    with progress_bar("floor grid", not as_json) as advance:
        result = compare_methods(scenario, spacing_m, rng=seed, progress=advance)
    document: dict[str, Any] = result.as_dict()
    written = save_plot(plot, lambda: method_comparison_figure(result))
    if written:
        document["plot"] = written

    def render() -> None:
        walls = "no reflections" if reflections is None else f"walls reflecting {reflections:g}"
        table = Table(
            title=f"paper 002's room, {document['points']} floor points ({spacing_m:g} m), photodiode noise, {walls}"
        )
        columns = ("method", "consistent [%]", "ambiguous [%]", "no fix [%]", "mean [cm]", "median [cm]", "95 % [cm]",
                   "nearest [cm]", "median CRB [cm]")  # fmt: skip
        for column in columns:
            table.add_column(column, justify="right")
        for row in document["methods"]:
            statuses, points = row["statuses"], max(row["points"], 1)
            ambiguous = statuses.get("ambiguous", 0)
            none = points - sum(statuses.get(name, 0) for name in CONSISTENT_STATUSES) - ambiguous
            table.add_row(
                row["method"], f"{100 * row['coverage_ok']:.1f}", f"{100 * ambiguous / points:.1f}",
                f"{100 * none / points:.1f}", cm(row["mean_error_m"]), cm(row["median_error_m"]),
                cm(row["p95_error_m"]), cm(row["mean_error_nearest_m"]), cm(row["median_crb_m"]),
            )  # fmt: skip
        stdout.print(table)
        stdout.print(
            "errors of consistent fixes (ok or unverified; horizontal); nearest: the solution nearest the truth "
            "over every fix with a position (what a prior picks); the corner cube estimates the height too: its "
            "CRB is 3D, at its stated 2.4 deg (paper 000), while the simulated cube's misalignment is a fixed bias"
        )
        print_written(document)

    emit(as_json, document, render)
