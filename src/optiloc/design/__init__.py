"""Room design: the fewest beacons that meet a requirement (paper 001's question, answered).

:func:`load_design_problem` reads a room, a receiver and a requirement (:mod:`optiloc.design.spec`);
:func:`design_room` searches lattice families, densities, rotations and offsets for the fewest
beacons that meet it, and :func:`check_design` checks the answer by Monte Carlo with the real solver
(:mod:`optiloc.design.search`).
"""

from optiloc.design.search import (
    MAX_DESIGN_BEACONS,
    ROOM_COLUMNS,
    Design,
    DesignCheck,
    DesignResult,
    check_design,
    design_room,
    evaluate_layout,
    receiver_heights,
    room_row,
)
from optiloc.design.spec import (
    EMBEDDED_DESIGNS,
    DesignProblem,
    design_problem,
    inside_polygon,
    load_building,
    load_design_problem,
    polygon_area,
)

__all__ = [
    "EMBEDDED_DESIGNS",
    "MAX_DESIGN_BEACONS",
    "ROOM_COLUMNS",
    "Design",
    "DesignCheck",
    "DesignProblem",
    "DesignResult",
    "check_design",
    "design_problem",
    "design_room",
    "evaluate_layout",
    "inside_polygon",
    "load_building",
    "load_design_problem",
    "polygon_area",
    "receiver_heights",
    "room_row",
]
