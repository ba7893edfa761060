"""``optiloc tdoa`` (paper 002's two-photodiode TDOA) and ``optiloc photodiode`` (the corner cube)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.table import Table

from optiloc.cli._common import JsonOption, PlotOption, emit, parse_floats, print_written, progress_bar, save_plot
from optiloc.cli._common import stdout as console
from optiloc.errors import InputError

if TYPE_CHECKING:
    from optiloc.photodiode import PhaseMethod

__all__ = ["photodiode_app", "tdoa_app"]

tdoa_app = typer.Typer(
    rich_markup_mode=None,
    help="Two-photodiode phase TDOA (paper 002): hyperbolas, the floor's error profile, room sizes, noise.",
    no_args_is_help=True,
)
photodiode_app = typer.Typer(
    rich_markup_mode=None,
    help="The corner-cube photodiode receiver: its spectrum and its positioning against a camera's.",
    no_args_is_help=True,
)


def _mm(metres: float) -> str:
    return "n/a" if not math.isfinite(metres) else f"{1000.0 * metres:.4g}"


@tdoa_app.command("simulate")
def tdoa_simulate(
    point: Annotated[str | None, typer.Option("--point", help="Receiver midpoint X,Y [m]; default 2.5,2.")] = None,
    grid: Annotated[float | None, typer.Option("--grid", help="Instead: one fix per cell of this size [m].")] = None,
    rooms: Annotated[
        str | None, typer.Option("--rooms", help="Instead: s x s x s rooms of these sides [m], e.g. 1,2,3,4,5.")
    ] = None,
    noise: Annotated[
        str | None,
        typer.Option(
            "--noise",
            help="KIND:SIGMA; KIND distance [m], phase [rad], time [s], signal [A/sample] or photodiode "
            "[x the modelled shot and thermal noise].",
        ),
    ] = None,
    trials: Annotated[int, typer.Option("--trials", help="Noise draws at --point.")] = 1,
    azimuth_deg: Annotated[float, typer.Option("--azimuth-deg", help="Receiver azimuth theta [deg].")] = 30.0,
    length_m: Annotated[float, typer.Option("--length-m", help="Receiver length L [m].")] = 0.127,
    reflections: Annotated[
        float | None, typer.Option("--reflections", help="Walls reflecting this fraction (first-order, diffuse).")
    ] = None,
    detector: Annotated[
        str, typer.Option("--detector", help="Phase detector (signal noise, reflections): xcorr or iq.")
    ] = "xcorr",
    seed: Annotated[int, typer.Option("--seed", help="Noise seed.")] = 0,
    amplitudes: Annotated[
        bool,
        typer.Option("--amplitudes", help="RSS-aided: the tones' amplitudes choose between crossings that both fit."),
    ] = False,
    plot: PlotOption = None,
    as_json: JsonOption = False,
) -> None:
    """Paper 002's simulation: 5 x 5 x 3 m room, LEDs at (2, 4, 3) and (4, 2, 3) m at 1 and 2 MHz, a
    12.7 cm receiver on a 0.85 m desk at 30 deg. Noise-free unless --noise is given."""
    from optiloc.photodiode import error_grid, paper_scenario, parse_noise, room_sweep, simulate_point, with_reflections
    from optiloc.plot import room_sweep_figure, tdoa_floor_figure, tdoa_hyperbolas_figure

    if detector not in ("xcorr", "iq"):
        raise InputError(f"--detector: expected xcorr or iq, got {detector!r}")
    phase_method: PhaseMethod = "iq" if detector == "iq" else "xcorr"
    if sum(option is not None for option in (point, grid, rooms)) > 1:
        raise InputError("give one of --point, --grid, --rooms")
    if trials != 1 and (grid is not None or rooms is not None):
        raise InputError("--trials is for --point: --grid and --rooms make one fix per point")
    if trials < 1:
        raise InputError(f"--trials must be at least 1, got {trials}")
    if amplitudes and rooms is not None:
        raise InputError("--amplitudes is for --point and --grid, not --rooms")
    if grid is not None and not (math.isfinite(grid) and 0.0 < grid <= 5.0):
        raise InputError(f"--grid must be a cell size in (0, 5] m, got {grid:g}")
    spec = parse_noise(noise) if noise is not None else None
    scenario = paper_scenario(azimuth_deg=azimuth_deg, length_m=length_m)
    if reflections is not None:
        scenario = with_reflections(scenario, reflections)
    label = f"noise {spec.kind} {spec.sigma:g} {spec.unit}" if spec else "noise-free"
    if rooms is not None:
        sizes = parse_floats(rooms, rooms.count(",") + 1, ",", "--rooms")
        with progress_bar("rooms", not as_json) as advance:
            rows = room_sweep(
                sizes, spec, azimuth_deg=azimuth_deg, length_m=length_m, reflectivity=reflections, method=phase_method,
                rng=seed, progress=advance,
            )  # fmt: skip
        document: dict[str, Any] = {"noise": label, "rooms": rows}
        written = save_plot(plot, lambda: room_sweep_figure(rows))

        def render() -> None:
            table = Table(title=f"paper 002 Fig. 5: error over the floor against the room's size ({label})")
            for column in ("room [m]", "mean [mm]", "max [mm]", "median DOP", "ambiguous", "no fix", "does not fit"):
                table.add_column(column, justify="right")
            for row in rows:
                statuses = row["statuses"]
                none = sum(v for k, v in statuses.items() if k not in ("ok", "ambiguous", "does_not_fit"))
                table.add_row(
                    f"{row['size_m']:g}", _mm(row["mean_error_nearest_m"]), _mm(row["max_error_nearest_m"]),
                    f"{row['median_dop']:.0f}", str(statuses.get("ambiguous", 0)), str(none),
                    str(statuses.get("does_not_fit", 0)),
                )  # fmt: skip
            console.print(table)
            console.print("errors of the intersection nearest the truth (a prior picks it where two fit)")
    elif grid is not None:
        with progress_bar("floor grid", not as_json) as advance:
            result = error_grid(
                scenario, grid, spec, rng=seed, method=phase_method, progress=advance, amplitudes=amplitudes
            )
        document = {"noise": label, "spacing_m": grid, **result.summary()}
        written = save_plot(plot, lambda: tdoa_floor_figure(scenario, result))

        def render() -> None:
            console.print(f"paper 002 Fig. 6: {document['points']} points on a {grid:g} m grid, {label}")
            console.print(f"  statuses: {', '.join(f'{k} {v}' for k, v in document['statuses'].items())}")
            console.print(
                f"  nearest intersection: mean {_mm(document['mean_error_nearest_m'])} mm, "
                f"max {_mm(document['max_error_nearest_m'])} mm (paper: mean 0.691, max 5.568 mm)"
            )
            console.print(
                f"  the fix as chosen: mean {_mm(document['mean_error_m'])} mm, max {_mm(document['max_error_m'])} mm"
            )
            console.print(f"  DOP (m per m of D): median {document['median_dop']:.0f}, max {document['max_dop']:.3g}")
            choices = document["amplitude_choices"]
            if choices is not None:
                console.print(
                    f"  where two crossings lay in the room the amplitudes chose right {choices['right']}, "
                    f"wrong {choices['wrong']}, left {choices['undecided']} undecided"
                )
    else:
        x, y = parse_floats(point, 2, ",", "--point") if point is not None else (2.5, 2.0)
        outcome = simulate_point(
            scenario, (x, y), spec, trials=trials, rng=seed, method=phase_method, amplitudes=amplitudes
        )
        document = {"noise": label, **outcome.as_dict()}
        written = save_plot(plot, lambda: tdoa_hyperbolas_figure(scenario, outcome))

        def render() -> None:
            console.print(f"receiver at ({x:g}, {y:g}) m, {label}, {trials} trial(s)")
            snr = ", ".join(
                f"LED {i + 1}: {a:.1f} / {b:.1f} dB" for i, (a, b) in enumerate(document["photodiode_snr_db"])
            )
            console.print(f"  SNR at R1 / R2 under modelled shot and thermal noise: {snr}")
            if trials == 1:
                estimate = document["estimate_m"]
                console.print(
                    f"  estimate ({estimate[0]:.6f}, {estimate[1]:.6f}) m, status {document['status']}, "
                    f"error {_mm(document['mean_error_m'])} mm, DOP {document['dop']:.1f}"
                )
                if document["note"]:
                    console.print(f"  {document['note']}")
            else:
                console.print(
                    f"  error: mean {_mm(document['mean_error_m'])} mm, median {_mm(document['median_error_m'])}, "
                    f"RMS {_mm(document['rms_error_m'])} (CRB {_mm(document['crb_rms_m'])} mm)"
                )
                console.print(f"  statuses: {', '.join(f'{k} {v}' for k, v in document['statuses'].items())}")

    if written:
        document["plot"] = written
    emit(as_json, document, render)
    if not as_json:
        print_written(document)


@photodiode_app.command("spectrum")
def photodiode_spectrum(
    position: Annotated[str, typer.Option("--position", help="Receiver position X,Y,Z [m].")] = "0.45,0.6,0.2",
    plot: PlotOption = None,
    as_json: JsonOption = False,
) -> None:
    """Paper 000 Fig. 2: two beacons at 1.2 and 1.4 kHz seen by the three photodiodes of a corner cube,
    their amplitudes, and the AOAs they give."""
    from optiloc.photodiode import two_beacon_spectrum
    from optiloc.plot import photodiode_spectra_figure

    spectrum = two_beacon_spectrum(parse_floats(position, 3, ",", "--position"))
    document = spectrum.as_dict()
    written = save_plot(plot, lambda: photodiode_spectra_figure(spectrum.measurement, spectrum.frequencies_hz))
    if written:
        document["plot"] = written

    def render() -> None:
        table = Table(title="corner cube: each beacon's photocurrent per photodiode [nA], AOA error")
        for column in ("beacon", "f [kHz]", "I1", "I2", "I3", "AOA error [deg]"):
            table.add_column(column, justify="right")
        for row in document["beacons"]:
            error = row["aoa_error_deg"]
            table.add_row(
                row["beacon"], f"{row['frequency_hz'] / 1e3:g}", *(f"{1e9 * a:.2f}" for a in row["currents_a"]),
                f"{error:.3f}" if error is not None
                else ("outside the octant" if not row["in_octant"] else "not detected (below the noise)"),
            )  # fmt: skip
        console.print(table)
        print_written(document)

    emit(as_json, document, render)


@photodiode_app.command("compare")
def photodiode_compare(
    points: Annotated[int, typer.Option("--points", help="Random receiver positions in the 1 m^3 volume.")] = 300,
    tilt_deg: Annotated[float, typer.Option("--tilt-deg", help="Corner cube: photodiode misalignment [deg].")] = 1.5,
    gain_error: Annotated[float, typer.Option("--gain-error", help="Corner cube: relative channel gain error.")] = 0.03,
    camera_sigma_deg: Annotated[float, typer.Option("--camera-sigma-deg", help="Camera angular error [deg].")] = 1.0,
    reflections: Annotated[
        float | None,
        typer.Option("--reflections", help="The 3 x 3 x 1.25 m room's walls reflect this fraction (corner cube)."),
    ] = None,
    seed: Annotated[int, typer.Option("--seed", help="Random seed.")] = 0,
    as_json: JsonOption = False,
) -> None:
    """Corner cube against camera on paper 000's nine beacons (3 x 3, 0.5 m apart, 1.25 m up, in the
    middle of a 3 x 3 m room) over a 1 m^3 working volume, orientation known (AOA)."""
    from optiloc.photodiode import paper_comparison

    if points < 1:
        raise InputError("--points must be at least 1")
    if not (tilt_deg >= 0.0 and gain_error >= 0.0 and camera_sigma_deg > 0.0):
        raise InputError("--tilt-deg and --gain-error must be >= 0 and --camera-sigma-deg > 0")
    with progress_bar("receivers", not as_json) as advance:
        cube, camera = paper_comparison(
            points=points, tilt_sigma_deg=tilt_deg, gain_sigma=gain_error, camera_sigma_deg=camera_sigma_deg,
            reflectivity=reflections, rng=seed, progress=advance,
        )  # fmt: skip
    rows = [cube.as_dict(), camera.as_dict()]
    papers = {"corner cube": "2.4 deg, ~5 cm", "camera": "~1 deg, 1.4 cm"}

    def render() -> None:
        table = Table(title=f"corner cube vs camera, {points} positions in 1 m^3 under 9 beacons (AOA)")
        for column in (
            "receiver",
            "coverage",
            "beacons seen",
            "AOA RMS [deg]",
            "mean [mm]",
            "median",
            "p95",
            "paper 000",
        ):
            table.add_column(column, justify="right")
        for row in rows:
            table.add_row(
                row["receiver"], f"{100 * row['coverage']:.1f}%", f"{row['beacons_seen_mean']:.2f}",
                f"{row['bearing_error_rms_deg']:.2f}", _mm(row["mean_error_m"]), _mm(row["median_error_m"]),
                _mm(row["p95_error_m"]), papers[row["receiver"]],
            )  # fmt: skip
        console.print(table)

    emit(as_json, rows, render)
