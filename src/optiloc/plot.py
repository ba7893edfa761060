"""Every matplotlib figure optiloc draws. Functions take ``ax=None``, return the Axes, never show."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib as mpl
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon
from numpy.typing import NDArray

from optiloc.camera import AngularSigma
from optiloc.design import Design, DesignCheck, DesignProblem
from optiloc.errors import OutputError
from optiloc.evaluate import Evaluation
from optiloc.ids.roc import RateRow
from optiloc.montecarlo import MonteCarloResult
from optiloc.photodiode import CornerCubeMeasurement, GridResult, MethodComparison, PointResult, Scenario
from optiloc.planning import PAPER_FIG6_OPTIMAL_WINDOW, HeightRatioSweep, RoomMap
from optiloc.solve.fix import CONSISTENT_STATUSES
from optiloc.solve.tdoa import distance_differences, tdoa_covariance

if TYPE_CHECKING:  # the tracker's scores: importing them would load GTSAM for every plot
    from optiloc.track.evaluate import TrackEvaluation

__all__ = [
    "LAYOUT_COLOURS",
    "evaluation_figure",
    "height_ratio_sweep_figure",
    "method_comparison_figure",
    "new_figure",
    "photodiode_spectra_figure",
    "plot_angular_sigma",
    "plot_error_cdf",
    "plot_height_ratio_sweep",
    "plot_identification_rates",
    "plot_method_map",
    "plot_monte_carlo",
    "plot_photodiode_spectra",
    "plot_positions",
    "plot_room_map",
    "plot_room_sweep",
    "plot_tdoa_dop_map",
    "plot_tdoa_error_map",
    "plot_tdoa_hyperbolas",
    "room_map_figure",
    "room_sweep_figure",
    "save_figure",
    "tdoa_floor_figure",
    "tdoa_hyperbolas_figure",
]

LAYOUT_COLOURS = {"triangle": "tab:red", "square": "tab:green", "hexagon": "tab:blue"}
"""Paper 001 Fig. 6 colours."""


def new_figure(n_columns: int = 1, width_in: float = 5.0, height_in: float = 4.2) -> tuple[Figure, list[Axes]]:
    """A figure with ``n_columns`` side-by-side Axes, built without pyplot (no global state)."""
    figure = Figure(figsize=(width_in * n_columns, height_in), layout="constrained")
    axes = [figure.add_subplot(1, n_columns, k + 1) for k in range(n_columns)]
    return figure, axes


def save_figure(figure: Figure, path: str | Path, dpi: int = 130) -> Path:
    """Write ``figure`` to ``path`` (the suffix picks the format) and return the path.

    Raises
    ------
    OutputError
        The suffix is not a format matplotlib writes, the path is a folder, or it cannot be written.
    """
    target = Path(path)
    formats = figure.canvas.get_supported_filetypes()
    if target.is_dir() or target.suffix.lower().lstrip(".") not in formats:
        expected = ", ".join(f".{name}" for name in ("png", "pdf", "svg") if name in formats)
        raise OutputError(target, f"expected a figure file ending in {expected} (or another matplotlib format)")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        if figure.get_layout_engine() is None:
            figure.set_layout_engine("constrained")
        # constrained layout keeps titles, labels and colour bars inside the figure; the tight box is
        # the safety net for anything still reaching past its edge (a long suptitle, a 3D axis label)
        figure.savefig(target, dpi=dpi, bbox_inches="tight", pad_inches=0.05)
    except OSError as error:
        raise OutputError(target, f"cannot write the figure: {error.strerror or error}") from None
    return target


def _cm_to_dop(sigma_rad: float, centimetres: NDArray[np.float64]) -> NDArray[np.float64]:
    return centimetres / (100.0 * sigma_rad)


def _dop_to_cm(sigma_rad: float, dop_values: NDArray[np.float64]) -> NDArray[np.float64]:
    return dop_values * 100.0 * sigma_rad


def _axes(ax: Axes | None) -> Axes:
    return new_figure()[1][0] if ax is None else ax


def plot_room_map(
    room: RoomMap,
    ax: Axes | None = None,
    *,
    quantity: str = "sigma_p",
    title: str | None = None,
    vmax: float | None = None,
) -> Axes:
    """Heat map of ``sigma_p`` [cm] (or DOP) over a room or cell, beacons as hollow circles.

    Points without a fix (too few beacons in view) are left blank and the coverage is in the title.
    Unless ``vmax`` is given, the colour scale ends at the 99th percentile so that a few extreme points
    (a corner that sees two beacons) do not wash out the rest; the colour bar then shows an arrow.
    A map with a :attr:`~optiloc.planning.RoomMap.region` (a cell) is clipped to it, as in paper 001
    Fig. 5.
    """
    axes = _axes(ax)
    if quantity == "sigma_p":
        values, label = 100.0 * room.sigma_p_m(), r"$\sigma_p$ [cm]"
    elif quantity == "dop":
        values, label = room.result.dop, "DOP [m/rad]"
    else:
        raise ValueError(f"quantity must be 'sigma_p' or 'dop', got {quantity!r}")
    masked = np.ma.masked_invalid(values)
    shown = masked[room.in_region()].compressed()
    vmin = float(shown.min()) if shown.size else None
    extend = "neither"
    if vmax is None and shown.size:
        vmax = float(np.percentile(shown, 99.0))
        # the arrow only when some value really lies above the scale, not for the maximum itself by round-off
        extend = "max" if shown.max() > vmax * (1 + 1e-9) else "neither"
    cmap = mpl.colormaps["viridis"].with_extremes(bad="white")
    image = axes.pcolormesh(
        room.x_m, room.y_m, masked, shading="nearest", cmap=cmap, vmin=vmin, vmax=vmax, rasterized=True
    )
    if room.region is not None:
        patch = Polygon(room.region, closed=True, fill=False, edgecolor="black", linewidth=1.2)
        axes.add_patch(patch)
        image.set_clip_path(patch)
    positions = room.beacons.positions
    axes.scatter(
        positions[:, 0],
        positions[:, 1],
        s=60,
        facecolors="none",
        edgecolors="black",
        linewidths=1.4,
        zorder=3,
    )
    pad = 0.04 * max(room.x_m[-1] - room.x_m[0], room.y_m[-1] - room.y_m[0])
    axes.set_xlim(room.x_m[0] - pad, room.x_m[-1] + pad)
    axes.set_ylim(room.y_m[0] - pad, room.y_m[-1] + pad)
    axes.set_aspect("equal")
    axes.set_xlabel("x [m]")
    axes.set_ylabel("y [m]")
    colourbar = axes.figure.colorbar(image, ax=axes, shrink=0.85, extend=extend)
    colourbar.set_label(label)
    stats = room.statistics
    heading = title or "AOA positioning error"
    subtitle = f"mean {100 * stats.mean_sigma_p_m:.2f} cm, std {100 * stats.std_sigma_p_m:.3f} cm"
    if stats.coverage < 1.0:
        subtitle += f", coverage {100 * stats.coverage:.1f}%"
    axes.set_title(f"{heading}\n{subtitle}", fontsize=10)
    return axes


def room_map_figure(room: RoomMap, title: str, width_in: float = 6.4, height_in: float = 5.0) -> Figure:
    """A figure of one :func:`plot_room_map` (``width_in`` x ``height_in`` [inch])."""
    figure, (ax,) = new_figure(1, width_in=width_in, height_in=height_in)
    plot_room_map(room, ax, title=title)
    return figure


def plot_design(problem: DesignProblem, design: Design, ax: Axes | None = None) -> Axes:
    """Heat map of a design's worst error [cm] (the requirement's measure) over the floor
    (:func:`optiloc.design.evaluate_layout`), the requirement's contour, the room, its ceiling zones
    (dashed), keep-out zones (hatched), the new beacons (dots) and the installed fixtures (red
    squares); points without enough beacons in view are blank."""
    from optiloc.design import evaluate_layout

    axes = _axes(ax)
    xs, ys, inside = problem.floor_grid()
    sigma_p, in_view = evaluate_layout(problem, design.beacons, problem.floor_points())
    values = np.full(inside.shape, np.nan)
    values[inside] = np.where(in_view & np.isfinite(sigma_p), 100.0 * sigma_p, np.nan)
    masked = np.ma.masked_invalid(values)
    cmap = mpl.colormaps["viridis"].with_extremes(bad="white")
    shown = masked.compressed()
    vmax = float(np.percentile(shown, 99.0)) if shown.size else None
    image = axes.pcolormesh(xs, ys, masked, shading="nearest", cmap=cmap, vmax=vmax, rasterized=True)
    if shown.size and shown.min() < 100.0 * problem.required_m < shown.max():
        axes.contour(xs, ys, masked, levels=[100.0 * problem.required_m], colors="white", linewidths=1.0)
    axes.add_patch(Polygon(problem.polygon_m, closed=True, fill=False, edgecolor="black", linewidth=1.2))
    for zone in problem.keep_out_m:
        axes.add_patch(Polygon(zone, closed=True, fill=False, edgecolor="black", hatch="//", linewidth=0.8))
    for zone, _ in problem.zones:
        axes.add_patch(Polygon(zone, closed=True, fill=False, edgecolor="black", linestyle="--", linewidth=0.8))
    positions = design.beacons.positions
    size = 6 if len(positions) > 300 else 20
    new, installed = positions[design.fixtures :], positions[: design.fixtures]
    axes.scatter(new[:, 0], new[:, 1], s=size, c="black", zorder=3)
    if len(installed):
        axes.scatter(installed[:, 0], installed[:, 1], s=2 * size, c="red", marker="s", zorder=4)
    axes.set_aspect("equal")
    axes.set_xlabel("x [m]")
    axes.set_ylabel("y [m]")
    measure = r"$\sigma_p$" if problem.measure == "sigma_p" else "95 % error"
    axes.figure.colorbar(image, ax=axes, shrink=0.85).set_label(f"worst {measure} over the heights [cm]")
    axes.set_title(
        f"{problem.name}: {design.beacon_count} beacons, {design.layout} (a = {design.a_m:.3f} m)\n"
        f"{problem.requirement_label} (white line) on {100 * design.coverage:.1f} % of the floor",
        fontsize=10,
    )
    return axes


def design_figure(problem: DesignProblem, design: Design) -> Figure:
    """A figure of one :func:`plot_design`, sized to the room's aspect."""
    extent = problem.polygon_m.max(axis=0) - problem.polygon_m.min(axis=0)
    width = 7.0
    figure, (ax,) = new_figure(1, width_in=width, height_in=min(max(width * extent[1] / extent[0] + 1.2, 3.0), 9.0))
    plot_design(problem, design, ax)
    return figure


def plot_design_errors(problem: DesignProblem, check: DesignCheck, ax: Axes | None = None) -> Axes:
    """Distribution (CDF) of the 3D position error [cm] of a design's Monte Carlo check: the real
    solver's and the draws from each trial's Cramer-Rao bound, their 95th percentiles marked."""
    axes = _axes(ax)
    for errors, label, colour, p95 in (
        (check.simulated_errors_m, f"{problem.method} solver", "C0", check.simulated_p95_m),
        (check.predicted_errors_m, "Cramer-Rao bound", "C1", check.predicted_p95_m),
    ):
        finite = np.sort(errors[np.isfinite(errors)]) * 100.0
        axes.step(finite, np.arange(1, len(finite) + 1) / len(errors), where="post", color=colour,
                  label=f"{label}: 95 % within {100 * p95:.2f} cm")  # fmt: skip
    axes.axhline(0.95, color="grey", linewidth=0.8, linestyle=":")
    axes.set_xlabel("3D position error [cm]")
    axes.set_ylabel("share of receivers")
    axes.set_ylim(0.0, 1.0)
    axes.legend(loc="lower right", fontsize=8)
    axes.set_title(f"Monte Carlo check: {check.trials} receivers over the floor", fontsize=10)
    return axes


def design_errors_figure(problem: DesignProblem, check: DesignCheck) -> Figure:
    """A figure of one :func:`plot_design_errors`."""
    figure, (ax,) = new_figure(1, width_in=6.0, height_in=4.0)
    plot_design_errors(problem, check, ax)
    return figure


def figure_png(figure: Figure, dpi: int = 110) -> bytes:
    """A figure as PNG bytes, for a page that embeds it."""
    import io

    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=dpi, bbox_inches="tight", pad_inches=0.05)
    return buffer.getvalue()


def plot_height_ratio_sweep(
    sweeps: Sequence[HeightRatioSweep],
    axes: Sequence[Axes] | None = None,
    *,
    min_ratios: Mapping[str, float] | None = None,
    fov_label: str = "",
) -> list[Axes]:
    """Paper 001 Fig. 6: mean (left) and standard deviation (right) of ``sigma_p`` and DOP vs h/a.

    The optimal window 0.5-2.0 is shaded; ``min_ratios`` (layout -> h/a) draws the minimum-h/a
    markers for a receiver's FOV.
    """
    if axes is None:
        axes = new_figure(2, width_in=5.2)[1]
    mean_ax, std_ax = axes[0], axes[1]
    sigma = sweeps[0].sigma_rad if sweeps else math.radians(1.0)
    for sweep in sweeps:
        colour = LAYOUT_COLOURS.get(sweep.layout)
        mean_ax.plot(sweep.ratios, 100 * sweep.mean_sigma_p_m, color=colour, label=sweep.layout)
        std_ax.plot(sweep.ratios, 100 * sweep.std_sigma_p_m, color=colour, label=sweep.layout)
    for ax, what in ((mean_ax, "mean"), (std_ax, "standard deviation")):
        ax.axvspan(*PAPER_FIG6_OPTIMAL_WINDOW, color="0.9", zorder=0, label="optimal window")
        for layout, ratio in (min_ratios or {}).items():
            ax.axvline(ratio, color=LAYOUT_COLOURS.get(layout, "black"), linestyle="--", linewidth=1.0)
        ax.set_xlabel("h / a")
        ax.set_ylabel(rf"{what} of $\sigma_p$ [cm]")
        ax.secondary_yaxis("right", functions=(partial(_cm_to_dop, sigma), partial(_dop_to_cm, sigma))).set_ylabel(
            f"{what} of DOP [m/rad]"
        )
        ax.grid(alpha=0.3)
    setting = rf"$\sigma_a$ = {math.degrees(sigma):g} deg, a = {sweeps[0].a_m if sweeps else 1:g} m"
    mean_ax.set_title(rf"mean of $\sigma_p$ over the cell ({setting})", fontsize=10)
    std_ax.set_title(rf"standard deviation of $\sigma_p$ over the cell ({setting})", fontsize=10)
    for ax in (mean_ax, std_ax):
        handles = ax.get_legend_handles_labels()[0]
        if min_ratios:  # one entry for the dashed markers (each in its layout's colour)
            handles.append(Line2D([], [], color="0.35", linestyle="--", linewidth=1.0, label=f"minimum h/a{fov_label}"))
        ax.legend(handles=handles, loc="upper left", fontsize=8)
    return [mean_ax, std_ax]


def height_ratio_sweep_figure(
    sweeps: Sequence[HeightRatioSweep], *, min_ratios: Mapping[str, float] | None = None, fov_label: str = ""
) -> Figure:
    """Paper 001 Fig. 6 as a figure of two panels (:func:`plot_height_ratio_sweep`)."""
    figure, axes = new_figure(2, width_in=5.4)
    plot_height_ratio_sweep(sweeps, axes, min_ratios=min_ratios, fov_label=fov_label)
    return figure


def plot_monte_carlo(results: Sequence[MonteCarloResult], axes: Sequence[Axes] | None = None) -> list[Axes]:
    """Monte Carlo against the bound: the first result's RMSE/CRB ratio over the cell (left), RMSE
    against CRB per receiver position for every result (right)."""
    if axes is None:
        axes = new_figure(2, width_in=5.0)[1]
    map_ax, scatter_ax = axes[0], axes[1]
    first = results[0]
    ratio = first.rmse_m / first.crb_m
    spread = max(0.05, float(np.nanmax(np.abs(ratio - 1.0))))
    points = map_ax.scatter(
        first.points_m[:, 0],
        first.points_m[:, 1],
        c=ratio,
        cmap="coolwarm",
        vmin=1 - spread,
        vmax=1 + spread,
        s=25,
    )
    map_ax.figure.colorbar(points, ax=map_ax, shrink=0.85).set_label("empirical RMSE / CRB")
    map_ax.set_aspect("equal")
    map_ax.set_xlabel("x [m]")
    map_ax.set_ylabel("y [m]")
    map_ax.set_title(
        f"{first.method} on the {first.layout} cell, {first.trials} trials per point\n"
        f"mean RMSE {100 * first.mean_rmse_m:.3f} cm, mean CRB {100 * first.mean_crb_m:.3f} cm "
        f"(ratio {first.ratio:.3f})",
        fontsize=9,
    )
    values = np.concatenate([np.concatenate([r.rmse_m, r.crb_m]) for r in results]) * 100
    low, high = float(np.nanmin(values)), float(np.nanmax(values))
    scatter_ax.plot([low, high], [low, high], color="black", linewidth=1.0, label="RMSE = CRB")
    for result in results:
        scatter_ax.scatter(
            100 * result.crb_m, 100 * result.rmse_m, s=12, label=f"{result.method} (ratio {result.ratio:.3f})"
        )
    scatter_ax.set_xlabel(r"CRB $\sigma_a \cdot$ DOP [cm]")
    scatter_ax.set_ylabel("empirical RMSE [cm]")
    scatter_ax.set_title("empirical RMSE against the bound, per position", fontsize=10)
    scatter_ax.grid(alpha=0.3)
    scatter_ax.legend(fontsize=9)
    return [map_ax, scatter_ax]


def plot_angular_sigma(sigma: AngularSigma, ax: Axes | None = None, *, title: str = "") -> Axes:
    """Angular error components of a camera's bearings against the polar angle [deg]."""
    axes = _axes(ax)
    polar = np.degrees(sigma.polar_rad)
    axes.plot(polar, np.degrees(sigma.radial_rad), label="radial (polar angle)")
    axes.plot(polar, np.degrees(sigma.tangential_rad), label="tangential")
    with np.errstate(invalid="ignore"):
        azimuth = np.where(np.isfinite(sigma.azimuth_rad), np.degrees(sigma.azimuth_rad), np.nan)
    axes.plot(polar, azimuth, linestyle="--", label="azimuth")
    finite = np.concatenate([np.degrees(sigma.radial_rad), np.degrees(sigma.tangential_rad)])
    top = float(np.nanmax(finite)) if np.any(np.isfinite(finite)) else 1.0
    axes.set_ylim(0.0, 3.0 * top)
    axes.set_xlabel("polar angle [deg]")
    axes.set_ylabel("angular error [deg]")
    axes.set_title(title or "Angular error of a bearing", fontsize=10)
    axes.grid(alpha=0.3)
    axes.legend(fontsize=9)
    return axes


def plot_identification_rates(
    temporal: Sequence[RateRow], rolling: Sequence[RateRow], axes: Sequence[Axes] | None = None
) -> list[Axes]:
    """Correct-identification rate: temporal decoder vs SNR per window (left), rolling shutter vs
    stripes across the spot (right)."""
    if axes is None:
        axes = new_figure(2, width_in=5.0)[1]
    left, right = axes[0], axes[1]
    for window in sorted({row.window_s for row in temporal}):
        rows = [row for row in temporal if row.window_s == window]
        left.plot(
            [r.setting for r in rows], [100 * r.correct_rate for r in rows], marker="o", label=f"{window:g} s window"
        )
    left.set_xlabel("SNR per identifier and sample [dB]")
    left.set_ylabel("correct identification [%]")
    wrong = sum(row.wrong for row in temporal)
    confident = sum(row.wrong_confident for row in temporal)
    left.set_title(f"temporal decoder: {wrong} wrong ids, {confident} of them confident", fontsize=10)
    striped = [r for r in rolling if r.setting > 0]
    right.plot(
        [r.setting for r in striped],
        [100 * r.correct_rate for r in striped],
        marker="o",
        color="tab:purple",
        label="one photo, one frequency per beacon",
    )
    right.set_xlabel("stripes across the spot")
    right.set_ylabel("correct identification [%]")
    false_ids = sum(r.wrong for r in rolling if r.setting == 0)
    unmodulated = sum(r.trials for r in rolling if r.setting == 0)
    title = "rolling-shutter decoder" + (f": {false_ids} ids on {unmodulated} unmodulated spots" if unmodulated else "")
    right.set_title(title, fontsize=10)
    for ax in (left, right):
        ax.set_ylim(-2, 102)
        ax.grid(alpha=0.3)
    left.legend(fontsize=9)
    right.legend(fontsize=9, loc="lower right")
    return [left, right]


def plot_positions(
    evaluation: Evaluation, beacons_m: NDArray[np.float64] | None = None, ax: Axes | None = None
) -> Axes:
    """True (circles) and estimated (crosses) receiver positions in 3D, like paper 000's Figs. 7 and 9;
    ``ax`` must be a 3D Axes (a new figure's if omitted)."""
    if ax is None:
        figure = Figure(figsize=(5.5, 5.0), layout="constrained")
        ax = figure.add_subplot(projection="3d")
    kinds = np.array(evaluation.kind)
    for kind, colour in (("static", "tab:orange"), ("moving", "tab:green")):
        chosen = kinds == kind
        if not chosen.any():
            continue
        truth, estimate = evaluation.truth_m[chosen], evaluation.estimate_m[chosen]
        ax.scatter(*truth.T, marker="o", facecolors="none", edgecolors="tab:blue", s=28,  # type: ignore[misc]
                   label=f"true ({kind})")  # fmt: skip
        ax.scatter(*estimate.T, marker="x", color=colour, s=22, label=f"estimated ({kind})")  # type: ignore[misc]
    if beacons_m is not None and len(beacons_m):
        ax.scatter(*np.asarray(beacons_m).T, marker="*", color="gold", edgecolors="k", s=90, label="beacons")  # type: ignore[misc]
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")  # type: ignore[union-attr]
    ax.set_title("true and estimated positions", fontsize=10)
    ax.legend(fontsize=8, loc="upper left")
    return ax


def plot_error_cdf(evaluation: Evaluation, ax: Axes | None = None) -> Axes:
    """Cumulative distribution of the 3D error [mm] of the scored fixes, static and moving."""
    ax = _axes(ax)
    kinds = np.array(evaluation.kind)
    for kind, colour in (("static", "tab:orange"), ("moving", "tab:green")):
        errors = np.sort(evaluation.errors_m[kinds == kind]) * 1000.0
        if len(errors) == 0:
            continue
        ax.step(errors, np.arange(1, len(errors) + 1) / len(errors), where="post", color=colour,
                label=f"{kind}: {len(errors)} fixes, median {np.median(errors):.2f} mm")  # fmt: skip
    ax.set_xlabel("3D position error [mm]")
    ax.set_ylabel("fraction of fixes")
    ax.set_title("3D position error: cumulative distribution", fontsize=10)
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=9, loc="lower right")
    return ax


def evaluation_figure(evaluation: Evaluation, beacons_m: NDArray[np.float64] | None = None, title: str = "") -> Figure:
    """True vs estimated positions (left) and the error CDF (right)."""
    figure = Figure(figsize=(11.0, 4.8), layout="constrained")
    plot_positions(evaluation, beacons_m, figure.add_subplot(1, 2, 1, projection="3d"))
    plot_error_cdf(evaluation, figure.add_subplot(1, 2, 2))
    if title:
        figure.suptitle(title, fontsize=11)
    return figure


def plot_track(
    evaluation: TrackEvaluation, beacons_m: NDArray[np.float64] | None = None, axes: Sequence[Axes] | None = None
) -> list[Axes]:
    """A track over the floor (true path, estimates, outage frames in red), its 3D error against time
    with the stated 3D sigma ``sqrt(tr C)`` and the outages shaded, and the CDFs of the 3D error (with
    the stated sigma's) and of the orientation error: four axes (:func:`track_figure` lays them out)."""
    if axes is None:
        axes = track_figure(evaluation, beacons_m).axes
        return list(axes)
    plan, timeline, positions, turns = axes
    truth, estimate, outage = evaluation.truth_m, evaluation.estimate_m, evaluation.outage_frames
    plan.plot(truth[:, 0], truth[:, 1], color="k", lw=1.0, label="true path")
    plan.scatter(estimate[~outage, 0], estimate[~outage, 1], s=2, color="tab:blue", label="estimate")
    if outage.any():
        plan.scatter(estimate[outage, 0], estimate[outage, 1], s=2, color="tab:red", label="< 2 beacons in view")
    if beacons_m is not None and len(beacons_m):
        plan.scatter(beacons_m[:, 0], beacons_m[:, 1], marker="*", s=80, color="gold", edgecolors="k", label="beacons")
    plan.set_aspect("equal", adjustable="datalim")
    plan.set_xlabel("x [m]")
    plan.set_ylabel("y [m]")
    plan.set_title("track over the floor", fontsize=10)
    plan.legend(fontsize=8, loc="best")
    times = evaluation.times_s
    timeline.semilogy(times, np.maximum(evaluation.errors_m, 1e-5) * 1000, lw=0.6, color="tab:blue", label="3D error")
    timeline.semilogy(times, evaluation.sigma_m * 1000, lw=1.0, color="tab:orange", label="stated 3D sigma")
    if outage.any():
        timeline.fill_between(times, 1e-2, 1e4, where=outage, color="tab:red", alpha=0.15, label="< 2 beacons in view")
    timeline.set_ylim(max(0.1, float(np.min(evaluation.errors_m)) * 500), None)
    timeline.set_xlabel("time [s]")
    timeline.set_ylabel("[mm]")
    timeline.set_title(f"error against time: mean {1000 * evaluation.position.mean_m:.1f} mm", fontsize=10)
    timeline.grid(alpha=0.3, which="both")
    timeline.legend(fontsize=8, loc="upper left")
    share = np.arange(1, len(times) + 1) / len(times)
    positions.semilogx(np.sort(np.maximum(evaluation.errors_m, 1e-5)) * 1000, share, color="tab:blue", label="3D error")
    positions.semilogx(np.sort(evaluation.sigma_m) * 1000, share, color="tab:orange", label="stated 3D sigma")
    positions.set_xlabel("[mm]")
    positions.set_ylabel("share of frames")
    positions.set_title(f"position: p95 {1000 * evaluation.position.p95_m:.1f} mm", fontsize=10)
    positions.grid(alpha=0.3, which="both")
    positions.legend(fontsize=8, loc="upper left")
    turns.plot(np.sort(evaluation.orientation_errors_deg), share, color="tab:green")
    turns.set_xlabel("orientation error [deg]")
    turns.set_ylabel("share of frames")
    turns.set_title(f"orientation: p95 {evaluation.orientation_deg['p95']:.3f} deg", fontsize=10)
    turns.grid(alpha=0.3)
    return list(axes)


def track_figure(evaluation: TrackEvaluation, beacons_m: NDArray[np.float64] | None = None, title: str = "") -> Figure:
    """:func:`plot_track` on a new figure (two rows of two)."""
    figure = Figure(figsize=(10.8, 8.4), layout="constrained")
    axes = [figure.add_subplot(2, 2, k + 1) for k in range(4)]
    plot_track(evaluation, beacons_m, axes)
    if title:
        figure.suptitle(title, fontsize=11)
    return figure


def plot_tdoa_hyperbolas(scenario: Scenario, result: PointResult, ax: Axes | None = None) -> Axes:
    """Paper 002 Figs. 3 and 4: each LED's hyperbola of the true point's distance difference (the
    branch of its sign), the LEDs, the true point and the estimates of every trial."""
    ax = _axes(ax)
    room = scenario.room
    xs = np.linspace(0.0, room.width_m, 401)
    ys = np.linspace(0.0, room.depth_m, 401)
    grid = np.stack(np.meshgrid(xs, ys, indexing="xy"), axis=-1)
    field = distance_differences(grid, scenario.leds_m, scenario.receiver)
    measured = distance_differences(result.point_m, scenario.leds_m, scenario.receiver)
    for i, colour in enumerate(("tab:blue", "tab:red", "tab:green", "tab:purple")[: len(scenario.leds_m)]):
        ax.contour(xs, ys, field[..., i] - measured[i], levels=[0.0], colors=colour, linewidths=1.2)
        x, y = scenario.leds_m[i, :2]
        ax.plot(  # one point: the line style only draws the hyperbola's sample in the legend
            x,
            y,
            marker="*",
            linestyle="-",
            linewidth=1.2,
            color=colour,
            markersize=12,
            label=f"LED {i + 1} ({scenario.link.frequencies_hz[i] / 1e6:g} MHz) and its hyperbola",
        )
    estimates = result.estimates_m
    finite = np.all(np.isfinite(estimates), axis=1)
    if finite.any():
        ax.plot(*estimates[finite].T, ".", color="0.3", markersize=3, alpha=0.6, label=f"estimates ({finite.sum()})")
    ax.plot(*result.point_m, "x", color="k", markersize=9, mew=2, label="true position")
    ax.set_title("hyperbolas of the true distance differences", fontsize=10)
    ax.set_xlim(0, room.width_m)
    ax.set_ylim(0, room.depth_m)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(alpha=0.3)
    return ax


def tdoa_hyperbolas_figure(scenario: Scenario, result: PointResult) -> Figure:
    """Paper 002 Figs. 3 and 4 as a figure of its own (:func:`plot_tdoa_hyperbolas`)."""
    figure, (ax,) = new_figure(1, width_in=5.5, height_in=5.0)
    plot_tdoa_hyperbolas(scenario, result, ax)
    return figure


def plot_tdoa_error_map(result: GridResult, ax: Axes | None = None) -> Axes:
    """Paper 002 Fig. 6: the error of the intersection nearest the truth over the floor (log scale),
    points with two intersections in the room ringed."""
    ax = _axes(ax)
    step = float(result.xs_m[1] - result.xs_m[0]) if len(result.xs_m) > 1 else 1.0
    # the image's edges half a step outside the first and last grid points, so that each pixel is centred on one
    extent = (
        result.xs_m[0] - step / 2,
        result.xs_m[-1] + step / 2,
        result.ys_m[0] - step / 2,
        result.ys_m[-1] + step / 2,
    )
    errors = np.where(np.isfinite(result.nearest_errors_m), result.nearest_errors_m, np.nan)
    # the floor keeps an exact fix (error 0) off log10(0); origin="lower": row 0 is the smallest y
    image = ax.imshow(
        np.log10(np.maximum(errors * 1000.0, 1e-9)), origin="lower", extent=extent, cmap="viridis", aspect="equal"
    )
    ax.figure.colorbar(image, ax=ax, label="log10(error [mm])")
    ambiguous = result.status == "ambiguous"
    grid_x, grid_y = np.meshgrid(result.xs_m, result.ys_m, indexing="xy")
    ax.plot(grid_x[ambiguous], grid_y[ambiguous], "o", mfc="none", mec="w", markersize=4, label="ambiguous")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("error of the nearest intersection", fontsize=10)
    ax.legend(fontsize=8, loc="upper right")
    return ax


def plot_tdoa_dop_map(scenario: Scenario, ax: Axes | None = None) -> Axes:
    """How many metres of position a metre of distance-difference error costs over the floor
    (``sqrt(tr((J^T J)^-1))``, log scale); its ridge is where the two hyperbolas touch (singular)."""
    ax = _axes(ax)
    xs = np.linspace(0.0, scenario.room.width_m, 301)
    ys = np.linspace(0.0, scenario.room.depth_m, 301)
    grid = np.stack(np.meshgrid(xs, ys, indexing="xy"), axis=-1)
    unit = tdoa_covariance(grid, scenario.leds_m, scenario.receiver, 1.0)
    # clipped: round-off can make the trace slightly negative, and it is unbounded on the singular ridge
    dop = np.sqrt(np.clip(unit[..., 0, 0] + unit[..., 1, 1], 0.0, 1e12))
    image = ax.pcolormesh(xs, ys, np.log10(dop), cmap="magma", shading="auto", vmax=5.0)
    ax.figure.colorbar(image, ax=ax, label="log10(DOP [m per m of D])")
    ax.plot(*scenario.leds_m[:, :2].T, "*", color="c", markersize=12, label="LEDs")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("dilution of precision of TDOA", fontsize=10)
    ax.legend(fontsize=8, loc="upper right")
    return ax


def tdoa_floor_figure(scenario: Scenario, result: GridResult) -> Figure:
    """The floor grid's error map (left) and the TDOA DOP over the floor (right)."""
    figure, (left, right) = new_figure(2, 6.0, 5.0)
    plot_tdoa_error_map(result, left)
    plot_tdoa_dop_map(scenario, right)
    return figure


def plot_method_map(
    comparison: MethodComparison, index: int, quantity: str = "error", ax: Axes | None = None, *, vmax_cm: float = 300.0
) -> Axes:
    """One method's horizontal error (``quantity="error"``; ambiguous fixes ringed) or Cramer-Rao bound
    (``"crb"``) over the floor, in centimetres on a log scale from 0.1 cm to ``vmax_cm``."""
    ax = _axes(ax)
    method = comparison.methods[index]
    xs, ys = comparison.xs_m, comparison.ys_m
    step = float(xs[1] - xs[0]) if len(xs) > 1 else 1.0
    extent = (xs[0] - step / 2, xs[-1] + step / 2, ys[0] - step / 2, ys[-1] + step / 2)
    values = method.errors_m if quantity == "error" else method.crb_m
    shown = np.where(np.isfinite(values), np.clip(values * 100.0, 0.1, vmax_cm), np.nan)
    image = ax.imshow(
        shown, origin="lower", extent=extent, cmap="viridis", aspect="equal",
        norm=mpl.colors.LogNorm(vmin=0.1, vmax=vmax_cm),
    )  # fmt: skip
    ax.figure.colorbar(image, ax=ax, label="cm", shrink=0.8)
    if quantity == "error":
        grid_x, grid_y = np.meshgrid(xs, ys, indexing="xy")
        ambiguous = method.status == "ambiguous"
        ax.plot(grid_x[ambiguous], grid_y[ambiguous], "o", mfc="none", mec="w", markersize=3, label="ambiguous")
        lost = ~np.isin(method.status, (*CONSISTENT_STATUSES, "ambiguous", "does_not_fit"))
        ax.plot(grid_x[lost], grid_y[lost], "x", color="0.5", markersize=3, label="no fix / not ok")
        ax.legend(fontsize=6, loc="upper right")
    summary = method.summary()
    label = (
        f"{method.name}: error, {100 * summary['coverage_ok']:.0f} % ok"
        if quantity == "error"
        else (f"{method.name}: CRB")
    )
    ax.set_title(label, fontsize=9)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    return ax


def method_comparison_figure(comparison: MethodComparison) -> Figure:
    """Each method's bound (top row) and errors (bottom row) over paper 002's floor, one colour scale."""
    count = len(comparison.methods)
    figure = Figure(figsize=(3.4 * count, 6.4), layout="constrained")
    axes = figure.subplots(2, count)
    for k in range(count):
        plot_method_map(comparison, k, "crb", axes[0, k])
        plot_method_map(comparison, k, "error", axes[1, k])
    walls = "no reflections" if comparison.reflectivity is None else f"walls reflecting {comparison.reflectivity:g}"
    figure.suptitle(f"paper 002's room, receivers at {comparison.height_m:g} m, photodiode noise, {walls}")
    return figure


def plot_room_sweep(rows: Sequence[Mapping[str, float]], ax: Axes | None = None) -> Axes:
    """Paper 002 Fig. 5: mean and maximum error over the floor against the room's size."""
    ax = _axes(ax)
    sizes = [row["size_m"] for row in rows]
    ax.plot(sizes, [1000 * row["mean_error_nearest_m"] for row in rows], "o-", label="mean")
    ax.plot(sizes, [1000 * row["max_error_nearest_m"] for row in rows], "s--", label="max")
    ax.set_xlabel("room side s (an s x s x s room) [m]")
    ax.set_ylabel("position error [mm]")
    ax.set_title("error of the nearest intersection against the room's size", fontsize=10)
    ax.set_yscale("log")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=9)
    return ax


def room_sweep_figure(rows: Sequence[Mapping[str, float]]) -> Figure:
    """Paper 002 Fig. 5 as a figure of its own (:func:`plot_room_sweep`)."""
    figure, (ax,) = new_figure(1)
    plot_room_sweep(rows, ax)
    return figure


def plot_photodiode_spectra(
    measurement: CornerCubeMeasurement, frequencies_hz: Sequence[float], ax: Axes | None = None
) -> Axes:
    """Paper 000 Fig. 2: the amplitude spectra of the three photodiodes, shifted apart, with the
    beacons' frequencies marked."""
    ax = _axes(ax)
    spectra = measurement.spectrum_a * 1e9
    shift = float(spectra.max()) * 1.2
    for k, spectrum in enumerate(spectra):
        ax.plot(measurement.spectrum_frequencies_hz / 1e3, spectrum + k * shift, lw=1.0, label=f"I{k + 1}")
    for k, f in enumerate(frequencies_hz):
        ax.axvline(f / 1e3, color="0.6", ls=":", lw=0.8, label="beacon frequencies" if k == 0 else None)
    top = max(frequencies_hz) * 1.6 / 1e3
    ax.set_xlim(0, top)
    ax.set_xlabel("frequency [kHz]")
    ax.set_ylabel("photocurrent amplitude [nA] (shifted)")
    ax.set_title("corner cube: each photodiode's amplitude spectrum", fontsize=10)
    ax.legend(fontsize=9)
    ax.grid(alpha=0.3)
    return ax


def photodiode_spectra_figure(measurement: CornerCubeMeasurement, frequencies_hz: Sequence[float]) -> Figure:
    """Paper 000 Fig. 2 as a figure of its own (:func:`plot_photodiode_spectra`)."""
    figure, (ax,) = new_figure(1, width_in=6.0)
    plot_photodiode_spectra(measurement, frequencies_hz, ax)
    return figure
