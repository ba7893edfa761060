"""``optiloc ids``: identifier codes, aliasing, the frequency planner, identification rates."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer
from rich.table import Table

from optiloc.beacons import load_beacons, save_beacons
from optiloc.cli._common import JsonOption, PlotOption, emit, print_written, progress, save_plot, stdout
from optiloc.errors import InputError

__all__ = ["ids_app"]

ids_app = typer.Typer(
    rich_markup_mode=None,
    help="Beacon identification: codes, capacity, aliasing, frequency plans, decoder rates.",
    no_args_is_help=True,
)


@ids_app.command("capacity")
def ids_capacity(
    frequencies: Annotated[int, typer.Option("--frequencies", help="Largest number of frequencies.")] = 4,
    as_json: JsonOption = False,
) -> None:
    """How many distinct codes n_f frequencies on 1-3 colours give (both counting rules)."""
    from optiloc.ids import capacity

    if frequencies < 1:
        raise InputError("--frequencies must be at least 1")
    rows = [
        {"frequencies": nf, "colours": nc, **capacity(nf, nc)} for nf in range(1, frequencies + 1) for nc in (1, 2, 3)
    ]

    def render() -> None:
        table = Table(title="identifier codes: every colour modulated (paper's formula) / at least one frequency")
        for column in ("frequencies", "colours", "every-colour", "at-least-one"):
            table.add_column(column, justify="right")
        for row in rows:
            table.add_row(*(str(row[key]) for key in ("frequencies", "colours", "every-colour", "at-least-one")))
        stdout.print(table)

    emit(as_json, rows, render)


@ids_app.command("alias")
def ids_alias(
    frequencies: Annotated[list[float] | None, typer.Argument(help="Modulation frequencies [Hz].")] = None,
    fps: Annotated[float, typer.Option("--fps", help="Frame rate [Hz].")] = 240.0,
    paper: Annotated[bool, typer.Option("--paper", help="Check paper 000's Fig. 4 (70, 207, 319 Hz).")] = False,
    as_json: JsonOption = False,
) -> None:
    """Where modulation frequencies appear when sampled at a frame rate (folded into [0, fps/2])."""
    from optiloc.ids import PAPER_FIG4, alias_frequency, fit_paper_fig4

    values = list(frequencies or [])
    if paper:
        values = values or [f for f, _ in PAPER_FIG4]
    if not values:
        raise InputError("give frequencies [Hz] to alias, or --paper")
    aliases = alias_frequency(values, fps)
    document: dict[str, Any] = {"fps": fps, "frequencies_hz": values, "aliases_hz": aliases.tolist()}
    if paper:
        fit = fit_paper_fig4()
        document["paper_fig4"] = {
            "peaks_hz": [peak for _, peak in PAPER_FIG4],
            "best_fps": fit.best_fps,
            "residuals_hz": list(fit.residuals_hz),
            "fps_for_each": list(fit.fps_for_each),
        }

    def render() -> None:
        table = Table(title=f"aliases at {fps:g} fps (Nyquist {fps / 2:g} Hz)")
        for column in ("frequency [Hz]", "alias [Hz]"):
            table.add_column(column, justify="right")
        for f, a in zip(values, aliases.tolist(), strict=True):
            table.add_row(f"{f:g}", f"{a:g}")
        stdout.print(table)
        if paper:
            fig4 = document["paper_fig4"]
            stdout.print(
                f"paper 000 Fig. 4 peaks {fig4['peaks_hz']} Hz: best frame rate {fig4['best_fps']:g} fps, residuals "
                f"{fig4['residuals_hz']} Hz; exact would need {fig4['fps_for_each']} fps"
            )

    emit(as_json, document, render)


@ids_app.command("plan")
def ids_plan(
    fps: Annotated[float, typer.Option("--fps", help="Camera frame rate [Hz].")] = 240.0,
    beacons: Annotated[int | None, typer.Option("--beacons", help="How many beacons need codes.")] = None,
    colours: Annotated[int, typer.Option("--colours", help="Colour channels used (1-3).")] = 3,
    window_s: Annotated[float, typer.Option("--window-s", help="Analysis window [s].")] = 0.5,
    floor_hz: Annotated[float, typer.Option("--flicker-floor", help="Lowest frequency [Hz].")] = 65.0,
    max_hz: Annotated[
        float | None, typer.Option("--max-frequency", help="Highest frequency [Hz]; default 2 fps.")
    ] = None,
    waveform: Annotated[str, typer.Option("--waveform", help="sine or square.")] = "sine",
    harmonics: Annotated[int, typer.Option("--harmonics", help="Square waves: highest odd harmonic kept clear.")] = 7,
    guard: Annotated[int, typer.Option("--guard", help="Guard between aliases [FFT bins].")] = 2,
    scheme: Annotated[str, typer.Option("--scheme", help="at-least-one or every-colour.")] = "at-least-one",
    min_distance: Annotated[int, typer.Option("--min-distance", help="Bins by which any two codes differ.")] = 2,
    beacon_map: Annotated[Path | None, typer.Option("--map", help="A beacon map to give the codes to.")] = None,
    output: Annotated[
        Path | None, typer.Option("-o", "--output", help="Write the coded beacon map (.yaml/.json).")
    ] = None,
    as_json: JsonOption = False,
) -> None:
    """Choose identifier frequencies and codes a camera can tell apart (under-sampled where it helps)."""
    from optiloc.ids import plan_frequencies

    loaded = load_beacons(beacon_map) if beacon_map is not None else None
    count = beacons if beacons is not None else (len(loaded) if loaded is not None else 9)
    if loaded is not None and count != len(loaded):
        raise InputError(f"--beacons {count} but the map has {len(loaded)} beacons")
    if output is not None and loaded is None:
        raise InputError("--output writes a coded beacon map: give the map with --map")
    plan = plan_frequencies(
        fps, count, colours=colours, window_s=window_s, flicker_floor_hz=floor_hz, max_frequency_hz=max_hz,
        waveform=waveform, harmonic_order=harmonics, guard_bins=guard, scheme=scheme, min_distance=min_distance,  # type: ignore[arg-type]
    )  # fmt: skip
    ids = loaded.ids if loaded is not None else tuple(f"B{k + 1}" for k in range(count))
    written = None
    if loaded is not None and output is not None:
        written = str(save_beacons(plan.assign(loaded), output))
    document = {
        **plan.as_dict(),
        "beacon_codes": dict(zip(ids, plan.as_dict()["codes"], strict=True)),
        "output": written,
    }

    def render() -> None:
        stdout.print(
            f"{count} beacons, {len(plan.colours)} colour(s), {plan.fps:g} fps, window {plan.window_s:g} s "
            f"({plan.frames} frames, {plan.bin_hz:.3g} Hz bins), {plan.waveform}, codes {plan.min_distance} bins apart"
        )
        table = Table(title="identifier frequencies")
        for column in ("frequency [Hz]", "alias [Hz]", "bin", "under-sampled"):
            table.add_column(column, justify="right")
        for f, alias, b in zip(plan.frequencies, plan.aliases_hz, plan.alias_bins, strict=True):
            table.add_row(f"{f:g}", f"{alias:g}", str(b), "yes" if f > plan.fps / 2 else "no")
        stdout.print(table)
        codes = Table(title="codes")
        codes.add_column("beacon")
        for colour in plan.colours:
            codes.add_column(colour)
        for beacon_id, code in zip(ids, plan.codes, strict=True):
            codes.add_row(beacon_id, *("+".join(f"{f:g}" for f in values) or "DC" for values in code.frequencies))
        stdout.print(codes)
        if written:
            stdout.print(f"wrote {written}")

    emit(as_json, document, render)


@ids_app.command("roc")
def ids_roc(
    trials: Annotated[int, typer.Option("--trials", help="Decodes per setting.")] = 1800,
    fps: Annotated[float, typer.Option("--fps", help="Frame rate [Hz] of the temporal decoder.")] = 240.0,
    seed: Annotated[int, typer.Option("--seed", help="Random seed.")] = 0,
    plot: PlotOption = None,
    as_json: JsonOption = False,
) -> None:
    """Measured identification rates: temporal decoder vs SNR and window, rolling shutter vs stripes."""
    from optiloc.ids.roc import rolling_rates, temporal_rates

    if trials < 9:
        raise InputError("--trials must be at least 9")
    with progress(not as_json) as step:
        temporal = temporal_rates(fps=fps, trials=trials, seed=seed, on_step=step)
        rolling = rolling_rates(trials=max(trials // 4, 20), seed=seed, on_step=step)

    def draw() -> Any:
        from optiloc.plot import new_figure, plot_identification_rates

        figure, axes = new_figure(2, width_in=5.2)
        plot_identification_rates(temporal, rolling, axes)
        return figure

    document = {
        "temporal": [row.as_dict() for row in temporal],
        "rolling_shutter": [row.as_dict() for row in rolling],
        "plot": save_plot(plot, draw),
    }

    def render() -> None:
        table = Table(title=f"temporal decoder, default plan for 9 beacons at {fps:g} fps")
        columns = ("window [s]", "SNR/sample [dB]", "correct", "wrong", "wrong+confident", "no id", "weak", "decodes")
        for column in columns:
            table.add_column(column, justify="right")
        for row in temporal:
            table.add_row(
                f"{row.window_s:g}", f"{row.setting:g}", f"{100 * row.correct_rate:.2f}%", str(row.wrong),
                str(row.wrong_confident), str(row.no_id), str(row.weak), str(row.trials),
            )  # fmt: skip
        stdout.print(table)
        stripes = Table(title="rolling-shutter decoder, 5 identifiers 25 % apart (0 stripes: unmodulated spots)")
        for column in ("stripes", "correct", "wrong", "no id", "decodes"):
            stripes.add_column(column, justify="right")
        for row in rolling:
            stripes.add_row(
                f"{row.setting:g}", f"{100 * row.correct_rate:.1f}%", str(row.wrong), str(row.no_id), str(row.trials)
            )
        stdout.print(stripes)
        print_written(document)

    emit(as_json, document, render)
