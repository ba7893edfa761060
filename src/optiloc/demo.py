"""``make demo``: paper 001's DOP analysis reproduced, with its table and figures written to a folder."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from optiloc.beacons import LAYOUTS, save_beacons, tessellation_layout
from optiloc.dop import Convention
from optiloc.geometry import FieldOfView
from optiloc.planning import (
    TableRow,
    cell_map,
    height_ratio_sweep,
    min_height_ratio,
    room_map,
    table_i,
)
from optiloc.plot import new_figure, plot_height_ratio_sweep, plot_room_map, save_figure

__all__ = ["DemoReport", "run_dop_demo"]

DEMO_FOV_DEG = 120.0
"""Paper 001's receiver: an angular FOV of roughly 120 deg, usable from 3 deg polar angle."""
DEMO_MIN_POLAR_DEG = 3.0
DEMO_ROOM = (0.0, 0.0, 4.0, 3.0)
DEMO_ROOM_HEIGHT_M = 1.2


@dataclass
class DemoReport:
    """What the demo computed and wrote."""

    out_dir: Path
    table: list[TableRow]
    min_ratios: dict[str, float]
    room_coverage: float
    room_mean_sigma_p_m: float
    files: list[Path] = field(default_factory=list)


def run_dop_demo(out_dir: str | Path, on_step: Callable[[str], None] | None = None) -> DemoReport:
    """Reproduce Table I, Figs. 5 and 6 of paper 001 and map a tessellated room; write it all to ``out_dir``.

    Files: ``table_i.json``, ``cells.png`` (Fig. 5), ``height_ratio.png`` (Fig. 6 with the minimum h/a
    for a 120 deg FOV), ``room_hexagon.png`` and ``room_hexagon.yaml`` (hexagon cells tiling a 4 x 3 m
    room, beacons 1.2 m above the receiver plane, seen by paper 001's receiver: 3-60 deg polar angle).
    """
    step = on_step or (lambda _description: None)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files: list[Path] = []

    step("Table I")
    table = table_i()
    table_path = out / "table_i.json"
    table_path.write_text(json.dumps([row.as_dict() for row in table], indent=2) + "\n", encoding="utf-8")
    files.append(table_path)

    step("Fig. 5: cells")
    figure, axes = new_figure(3, width_in=4.6, height_in=4.0)
    for ax, layout in zip(axes, LAYOUTS, strict=True):
        plot_room_map(cell_map(layout), ax, title=f"{layout}, h = a = 1 m")
    figure.suptitle(r"Paper 001 Fig. 5: $\sigma_p = \sigma_a \cdot$ DOP, $\sigma_a$ = 1 deg, azimuth-polar")
    files.append(save_figure(figure, out / "cells.png"))

    step("Fig. 6: h/a sweep")
    fov = FieldOfView.from_degrees(DEMO_FOV_DEG)
    ratios = np.round(np.arange(0.25, 3.0 + 1e-9, 0.05), 10)
    sweeps = [height_ratio_sweep(layout, ratios) for layout in LAYOUTS]
    min_ratios: dict[str, float] = {layout: min_height_ratio(layout, fov) for layout in LAYOUTS}
    figure, axes = new_figure(2, width_in=5.4)
    plot_height_ratio_sweep(sweeps, axes, min_ratios=min_ratios, fov_label=f" for a {DEMO_FOV_DEG:g} deg FOV")
    files.append(save_figure(figure, out / "height_ratio.png"))

    step("Room map")
    room_beacons = tessellation_layout("hexagon", 1.0, DEMO_ROOM_HEIGHT_M, DEMO_ROOM)
    files.append(save_beacons(room_beacons, out / "room_hexagon.yaml"))
    receiver = FieldOfView.from_degrees(DEMO_FOV_DEG, DEMO_MIN_POLAR_DEG)
    room = room_map(room_beacons, area=DEMO_ROOM, step_m=0.01, convention=Convention.ISOTROPIC, fov=receiver)
    figure, axes = new_figure(1, width_in=6.4, height_in=4.6)
    plot_room_map(
        room,
        axes[0],
        title=f"Hexagon cells over a 4 x 3 m room, h = {DEMO_ROOM_HEIGHT_M} m, FOV 3-60 deg, isotropic",
    )
    files.append(save_figure(figure, out / "room_hexagon.png"))
    return DemoReport(out, table, min_ratios, room.statistics.coverage, room.statistics.mean_sigma_p_m, files)
