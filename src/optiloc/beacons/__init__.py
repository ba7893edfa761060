"""Beacon maps, layout generators and beacon files."""

from optiloc.beacons.io import CSV_COLUMNS, beacons_from_document, load_beacons, save_beacons
from optiloc.beacons.layouts import (
    LAYOUTS,
    Area,
    CellLayout,
    cell_layout,
    cell_side_m,
    cell_vertices,
    check_cell_layout,
    grid_layout,
    lattice_points,
    ordered_layout,
    tessellation_layout,
)
from optiloc.beacons.map import BeaconMap

__all__ = [
    "CSV_COLUMNS",
    "LAYOUTS",
    "Area",
    "BeaconMap",
    "CellLayout",
    "beacons_from_document",
    "cell_layout",
    "cell_side_m",
    "cell_vertices",
    "check_cell_layout",
    "grid_layout",
    "lattice_points",
    "load_beacons",
    "ordered_layout",
    "save_beacons",
    "tessellation_layout",
]
