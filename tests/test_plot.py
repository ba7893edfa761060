import numpy as np
import pytest
from matplotlib.figure import Figure

from optiloc.beacons import tessellation_layout
from optiloc.geometry import FieldOfView
from optiloc.planning import cell_map, height_ratio_sweep, room_map
from optiloc.plot import new_figure, plot_height_ratio_sweep, plot_room_map, save_figure


def test_room_map_plot_masks_uncovered_points(tmp_path):
    beacons = tessellation_layout("square", 1.0, 1.0, (0.0, 0.0, 3.0, 3.0))
    room = room_map(beacons, area=(-1.0, -1.0, 4.0, 4.0), step_m=0.05, fov=FieldOfView.from_degrees(90.0))
    assert room.statistics.coverage < 1.0
    ax = plot_room_map(room)
    mesh = ax.collections[0]
    data = mesh.get_array()
    assert np.ma.count_masked(data) == np.count_nonzero(~room.result.available)
    assert "coverage" in ax.get_title()
    figure = ax.figure
    assert isinstance(figure, Figure)
    assert save_figure(figure, tmp_path / "room.png").stat().st_size > 5_000


def test_cell_plot_is_clipped_to_the_cell_and_uses_dop_on_request():
    ax = plot_room_map(cell_map("triangle", step_m=0.02), quantity="dop")
    assert ax.collections[0].get_clip_path() is not None
    assert ax.collections[0].colorbar is not None or ax.figure.axes[-1] is not ax


def test_height_ratio_plot_has_two_panels_with_markers():
    sweeps = [height_ratio_sweep(layout, [0.5, 1.0, 1.5], step_m=0.05) for layout in ("square", "hexagon")]
    _, axes = new_figure(2)
    returned = plot_height_ratio_sweep(sweeps, axes, min_ratios={"square": 0.82, "hexagon": 1.15})
    assert returned == axes
    assert len(axes[0].get_lines()) == 2 + 2  # two curves, two markers
    assert axes[0].get_legend() is not None


# Every figure: each panel titled, every curve named in a legend, no text past the figure's edge.
#
# The rule for lines: a data series is a Line2D drawn in data coordinates (``ax.plot``, ``ax.step``);
# an ``axvline``/``axhline`` marker (drawn in axes coordinates on one side) is a helper and may stay
# unnamed. Every data series must carry a label (one not starting with "_") and every labelled artist
# (line, patch, collection) must appear in a legend of its Axes or of the figure. Colour bars are not
# panels; they need no title, but their labels must fit.


def _figure_cases():
    """``{function name: a callable returning the Figure that function draws}``, with the titles the
    CLI gives, small inputs, and for ``plot_*`` functions their own new figure (``ax=None``)."""
    from optiloc import plot
    from optiloc.beacons import cell_layout
    from optiloc.camera import CameraModel, angular_sigma
    from optiloc.evaluate import Evaluation, error_stats
    from optiloc.ids.roc import rolling_rates, temporal_rates
    from optiloc.montecarlo import cell_monte_carlo
    from optiloc.photodiode import (
        compare_methods,
        error_grid,
        paper_scenario,
        parse_noise,
        room_sweep,
        simulate_point,
        two_beacon_spectrum,
    )

    room = room_map(
        tessellation_layout("hexagon", 1.2, 2.2, (0.0, 0.0, 6.0, 4.0)), area=(0.0, 0.0, 6.0, 4.0), step_m=0.2
    )
    sweeps = [height_ratio_sweep(layout, [0.5, 1.0, 1.5], step_m=0.1) for layout in ("triangle", "square", "hexagon")]
    minimum = {"triangle": 0.577, "square": 0.816, "hexagon": 1.155}
    fov_label = " for a 120 deg FOV (paper's formulas)"
    monte_carlo = [
        cell_monte_carlo("square", trials=10, step_m=0.34, method_name=name) for name in ("aoa", "aoa-gauss-newton")
    ]
    fisheye = CameraModel(
        "fisheye", 1920, 1080, 1.55e-6, camera_matrix=[[640, 0, 959.5], [0, 640, 539.5], [0, 0, 1]], distortion=(0,) * 4
    )
    sigma = angular_sigma(fisheye, np.radians(np.arange(0.0, 90.0, 5.0)), 0.3)
    temporal = temporal_rates((0.0, 5.0), (0.5, 1.0), trials=18)
    rolling = rolling_rates((0.0, 2.0, 4.0), trials=10)
    rng = np.random.default_rng(0)
    truth = rng.uniform(0.0, 1.0, (12, 3))
    errors = rng.normal(0.0, 3e-4, (12, 3))
    kind = ("static",) * 8 + ("moving",) * 4
    evaluation = Evaluation(
        error_stats(errors[:8]), error_stats(errors[8:]), {}, {}, [], 0, 0, 0, 0, truth, truth + errors,
        np.linalg.norm(errors, axis=1), kind,
    )  # fmt: skip
    beacons = cell_layout("square", a_m=1.0, height_m=1.25).positions
    scenario = paper_scenario()
    point = simulate_point(scenario, (2.5, 2.0), parse_noise("distance:1e-3"), trials=20)
    grid = error_grid(scenario, 1.0)
    rooms = room_sweep([1.0, 2.0], parse_noise("distance:1e-3"), points_per_side=4)
    spectrum = two_beacon_spectrum((0.45, 0.6, 0.2))
    methods = compare_methods(scenario, 1.25)

    def figure_of(axes):
        first = axes[0] if isinstance(axes, list) else axes
        return first.figure

    return {
        "plot_room_map": lambda: figure_of(plot.plot_room_map(room, title="room.yaml: receiver plane z = 0 m")),
        "room_map_figure": lambda: plot.room_map_figure(cell_map("hexagon", step_m=0.05), "hexagon, a = 1 m, h = 1 m"),
        "plot_height_ratio_sweep": lambda: figure_of(
            plot.plot_height_ratio_sweep(sweeps, min_ratios=minimum, fov_label=fov_label)
        ),
        "height_ratio_sweep_figure": lambda: plot.height_ratio_sweep_figure(
            sweeps, min_ratios=minimum, fov_label=fov_label
        ),
        "plot_monte_carlo": lambda: figure_of(plot.plot_monte_carlo(monte_carlo)),
        "plot_angular_sigma": lambda: figure_of(plot.plot_angular_sigma(sigma, title="cam.yaml: fisheye, 0.3 px")),
        "plot_identification_rates": lambda: figure_of(plot.plot_identification_rates(temporal, rolling)),
        "plot_positions": lambda: figure_of(plot.plot_positions(evaluation, beacons)),
        "plot_error_cdf": lambda: figure_of(plot.plot_error_cdf(evaluation)),
        "evaluation_figure": lambda: plot.evaluation_figure(
            evaluation, beacons, "paper-000, pose: true and estimated positions of the default scene"
        ),
        "plot_tdoa_hyperbolas": lambda: figure_of(plot.plot_tdoa_hyperbolas(scenario, point)),
        "tdoa_hyperbolas_figure": lambda: plot.tdoa_hyperbolas_figure(scenario, point),
        "plot_tdoa_error_map": lambda: figure_of(plot.plot_tdoa_error_map(grid)),
        "plot_tdoa_dop_map": lambda: figure_of(plot.plot_tdoa_dop_map(scenario)),
        "tdoa_floor_figure": lambda: plot.tdoa_floor_figure(scenario, grid),
        "plot_room_sweep": lambda: figure_of(plot.plot_room_sweep(rooms)),
        "room_sweep_figure": lambda: plot.room_sweep_figure(rooms),
        "plot_photodiode_spectra": lambda: figure_of(
            plot.plot_photodiode_spectra(spectrum.measurement, spectrum.frequencies_hz)
        ),
        "photodiode_spectra_figure": lambda: plot.photodiode_spectra_figure(
            spectrum.measurement, spectrum.frequencies_hz
        ),
        "plot_method_map": lambda: figure_of(plot.plot_method_map(methods, 2)),
        "method_comparison_figure": lambda: plot.method_comparison_figure(methods),
    }


def _check_figure(name, figure):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.lines import Line2D

    canvas = FigureCanvasAgg(figure)
    canvas.draw()
    renderer = canvas.get_renderer()
    edge = figure.bbox
    problems = []

    def fits(text, what):
        if not text.get_visible() or not text.get_text():
            return
        box = text.get_window_extent(renderer)
        if box.x0 < edge.x0 - 1 or box.x1 > edge.x1 + 1 or box.y0 < edge.y0 - 1 or box.y1 > edge.y1 + 1:
            problems.append(f"{what} {text.get_text()!r} reaches past the figure ({box} vs {edge})")

    colourbars = {
        artist.colorbar.ax
        for ax in figure.axes
        for artist in [*ax.collections, *ax.images]
        if getattr(artist, "colorbar", None) is not None
    }
    figure_labels = {text.get_text() for legend in figure.legends for text in legend.get_texts()}
    if figure.get_suptitle():
        fits(figure._suptitle, "suptitle")
    for index, ax in enumerate(figure.axes):
        where = f"panel {index}"
        for label in (ax.xaxis.label, ax.yaxis.label, *([ax.zaxis.label] if hasattr(ax, "zaxis") else [])):
            fits(label, f"{where} axis label")
        if ax in colourbars:
            continue
        titles = [ax.title, ax._left_title, ax._right_title]
        if not any(title.get_text().strip() for title in titles):
            problems.append(f"{where} has no title")
        for title in titles:
            fits(title, f"{where} title")
        legend = ax.get_legend()
        named = figure_labels | ({text.get_text() for text in legend.get_texts()} if legend else set())
        for line in ax.get_lines():
            series = len(line.get_xdata()) > 0 and line.get_transform().contains_branch(ax.transData)
            label = str(line.get_label())
            if series and label.startswith("_"):
                problems.append(f"{where}: a curve without a label ({len(line.get_xdata())} points)")
        for artist in [*ax.get_lines(), *ax.patches, *ax.collections]:
            label = str(artist.get_label())
            if label and not label.startswith("_") and label not in named:
                kind = "curve" if isinstance(artist, Line2D) else type(artist).__name__
                problems.append(f"{where}: {kind} {label!r} is not in a legend")
    assert not problems, f"{name}: " + "; ".join(problems)


def _figure_functions():
    from optiloc import plot

    names = {name for name in plot.__all__ if name.startswith("plot_") or name.endswith("_figure")}
    return sorted(names - {"new_figure", "save_figure"})


@pytest.fixture(scope="module")
def figure_cases():
    return _figure_cases()


def test_every_figure_function_has_a_case(figure_cases):
    assert set(_figure_functions()) == set(figure_cases), "add the new figure function to _figure_cases"


@pytest.mark.parametrize("name", _figure_functions())
def test_figures_are_titled_named_and_inside(name, figure_cases):
    if name not in figure_cases:
        pytest.fail(f"{name} has no case in _figure_cases")
    _check_figure(name, figure_cases[name]())


def test_the_figure_check_finds_what_it_should():
    figure, (ax,) = new_figure(1)
    ax.plot([0, 1], [0, 1])  # unnamed
    ax.plot([0, 1], [1, 0], label="named, not in a legend")
    ax.axvline(0.5)  # a helper: may stay unnamed
    ax.set_title("a very long title " * 8)
    with pytest.raises(AssertionError) as caught:
        _check_figure("demo", figure)
    message = str(caught.value)
    assert "a curve without a label" in message
    assert "'named, not in a legend' is not in a legend" in message
    assert "reaches past the figure" in message
    assert "panel 0 has no title" not in message


def test_save_figure_keeps_every_text_inside(tmp_path):
    import matplotlib.image as mpimg
    from matplotlib.figure import Figure as PlainFigure

    figure = PlainFigure(figsize=(3.0, 2.0))  # no layout engine: save_figure gives it one
    ax = figure.add_subplot()
    ax.plot([0, 1], [0, 1], label="x")
    ax.set_title("a title that is wider than this small figure")
    path = save_figure(figure, tmp_path / "wide.png", dpi=50)
    width = mpimg.imread(path).shape[1]
    assert figure.get_layout_engine() is not None
    assert width > 3.0 * 50  # the tight box grew to hold the title
