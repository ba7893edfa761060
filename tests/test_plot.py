import numpy as np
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
