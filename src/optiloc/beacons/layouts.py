"""Beacon layouts: the equal-density cells of paper 001, their tessellations, and grids.

Paper 001 (Fig. 4, section III) compares an equilateral triangle, a square and a regular hexagon of
beacons with the same area density, one beacon per ``a**2``: side ``sqrt(2)/3**0.25 * a``, ``a`` and
``2/3**0.75 * a``. Every cell here is centred on the origin; the triangle and the hexagon have a vertex
on +y, the square has its sides along the axes.
"""

from __future__ import annotations

import math
from typing import Literal, get_args

import numpy as np
from numpy.typing import NDArray

from optiloc._validate import finite, positive
from optiloc.beacons.map import MAX_BEACONS, BeaconMap
from optiloc.errors import InputError

__all__ = [
    "LAYOUTS",
    "Area",
    "CellLayout",
    "cell_layout",
    "cell_side_m",
    "cell_vertices",
    "check_cell_layout",
    "grid_layout",
    "lattice_points",
    "ordered_layout",
    "tessellation_layout",
]

CellLayout = Literal["triangle", "square", "hexagon"]
LAYOUTS: tuple[CellLayout, ...] = get_args(CellLayout)
Area = tuple[float, float, float, float]
"""A rectangle on the floor, ``(x_min, y_min, x_max, y_max)`` [m]."""

_VERTEX_COUNT = {"triangle": 3, "square": 4, "hexagon": 6}
# one beacon per a^2: an equilateral triangle holds 1/2 beacon (three 60 deg shares) in sqrt(3)/4 s^2,
# a regular hexagon 2 (six 120 deg shares) in 3 sqrt(3)/2 s^2; solve each for s
_SIDE_PER_A: dict[str, float] = {
    "triangle": math.sqrt(2.0) / 3.0**0.25,
    "square": 1.0,
    "hexagon": 2.0 / 3.0**0.75,
}


def check_cell_layout(layout: str) -> CellLayout:
    """Return ``layout`` if it names a cell, else raise :class:`InputError` listing the names."""
    if layout not in LAYOUTS:
        raise InputError(f"unknown layout {layout!r}; expected one of {', '.join(LAYOUTS)}")
    return layout


def cell_side_m(layout: str, a_m: float) -> float:
    """Side length [m] of the equal-density cell whose beacon density is one per ``a_m**2``.

    Notes
    -----
    Paper 001 [1]_ Fig. 4: triangle ``2**0.5 / 3**0.25 * a``, square ``a``, hexagon ``2 / 3**0.75 * a``.
    The triangle, square and hexagon then hold 1/2, 1 and 2 beacons (vertex shares) over areas of
    ``a**2 / 2``, ``a**2`` and ``2 a**2`` (section III).

    References
    ----------
    .. [1] M. H. Bergen, A. Arafa, X. Jin, R. Klukas, and J. F. Holzman, "Characteristics of angular
       precision and dilution of precision for optical wireless positioning," *J. Lightw. Technol.*,
       vol. 33, no. 20, pp. 4253-4260, Oct. 2015 (DOI not verified).
    """
    return _SIDE_PER_A[check_cell_layout(layout)] * positive(a_m, "a_m")


def cell_vertices(layout: str, a_m: float) -> NDArray[np.float64]:
    """Vertices ``(k, 2)`` [m] of the equal-density cell, counter-clockwise, centred on the origin.

    References
    ----------
    .. [1] M. H. Bergen, A. Arafa, X. Jin, R. Klukas, and J. F. Holzman, "Characteristics of angular
       precision and dilution of precision for optical wireless positioning," *J. Lightw. Technol.*,
       vol. 33, no. 20, pp. 4253-4260, Oct. 2015 (DOI not verified).
    """
    kind = check_cell_layout(layout)
    count = _VERTEX_COUNT[kind]
    side = cell_side_m(kind, a_m)
    circumradius = side / (2.0 * math.sin(math.pi / count))  # a side subtends 2 pi / count at the centre
    # the square's corners at 45 deg put its sides along the axes; the others get a vertex on +y
    start = math.pi / 4.0 if kind == "square" else math.pi / 2.0
    angles = start + 2.0 * math.pi * np.arange(count) / count
    vertices = circumradius * np.column_stack([np.cos(angles), np.sin(angles)])
    vertices[np.abs(vertices) < 1e-15 * circumradius] = 0.0  # cos(pi / 2) = 6e-17: a symmetric cell, exactly
    return np.asarray(vertices, dtype=np.float64)


def _with_height(xy: NDArray[np.float64], height_m: float | NDArray[np.float64]) -> NDArray[np.float64]:
    if np.ndim(height_m):
        heights = np.asarray(height_m, dtype=np.float64)
        if heights.shape != (len(xy),) or not np.isfinite(heights).all():
            raise InputError(f"height_m: expected {len(xy)} finite heights, got shape {heights.shape}")
        return np.column_stack([xy, heights])
    return np.column_stack([xy, np.full(len(xy), finite(float(height_m), "height_m"))])


def cell_layout(layout: str, a_m: float = 1.0, height_m: float = 1.0) -> BeaconMap:
    """One equal-density cell of beacons at height ``height_m`` [m], ids ``T1``.. / ``S1``.. / ``H1``...

    Paper 001 [1]_ Fig. 4 and section III (its cells at ``h = a = 1 m`` by default).

    References
    ----------
    .. [1] M. H. Bergen, A. Arafa, X. Jin, R. Klukas, and J. F. Holzman, "Characteristics of angular
       precision and dilution of precision for optical wireless positioning," *J. Lightw. Technol.*,
       vol. 33, no. 20, pp. 4253-4260, Oct. 2015 (DOI not verified).
    """
    kind = check_cell_layout(layout)
    vertices = cell_vertices(kind, a_m)
    prefix = kind[0].upper()
    return BeaconMap([f"{prefix}{k + 1}" for k in range(len(vertices))], _with_height(vertices, height_m))


def _lattice(kind: CellLayout, side: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Basis ``(2, 2)`` (rows) and offsets ``(m, 2)`` whose translates are the tessellation's vertices."""
    if kind == "square":
        return np.array([[side, 0.0], [0.0, side]]), np.array([[side / 2.0, side / 2.0]])
    if kind == "triangle":
        circumradius = side / math.sqrt(3.0)
        basis = np.array([[side, 0.0], [side / 2.0, side * math.sqrt(3.0) / 2.0]])
        # the centred cell's lower-right vertex, (s / 2, -R / 2): the vertices form a single lattice
        return basis, np.array([[side / 2.0, -circumradius / 2.0]])
    # Honeycomb: hexagon centres on a triangular lattice of spacing sqrt(3) * side; its vertices are
    # that lattice shifted by (0, +side) and by (0, -side).
    spacing = math.sqrt(3.0) * side
    basis = np.array([[spacing, 0.0], [spacing / 2.0, 1.5 * side]])
    return basis, np.array([[0.0, side], [0.0, -side]])


def _check_area(area: Area) -> Area:
    x_min, y_min, x_max, y_max = (float(v) for v in area)
    if not all(math.isfinite(v) for v in (x_min, y_min, x_max, y_max)) or x_max <= x_min or y_max <= y_min:
        raise InputError(f"area must be (x_min, y_min, x_max, y_max) with x_max > x_min and y_max > y_min, got {area}")
    return x_min, y_min, x_max, y_max


def lattice_points(
    layout: str, a_m: float, area: Area, *, origin: tuple[float, float] | None = None, rotation_rad: float = 0.0
) -> NDArray[np.float64]:
    """Every vertex of an equal-density tessellation inside a rectangle (edges included), ``(k, 2)``
    [m], unordered.

    Parameters
    ----------
    layout : {"triangle", "square", "hexagon"}
    a_m : float
        The cell's density parameter: one beacon per ``a_m**2`` [m].
    area : tuple
        ``(x_min, y_min, x_max, y_max)`` [m].
    origin : tuple, optional
        Where one cell is centred (the cell of :func:`cell_layout` translated there) [m]; default the
        rectangle's centre.
    rotation_rad : float
        The tessellation turned about ``origin``, counter-clockwise [rad].

    Raises
    ------
    InputError
        More than :data:`~optiloc.beacons.map.MAX_BEACONS` vertices would be generated, or a bad area.
    """
    kind = check_cell_layout(layout)
    x_min, y_min, x_max, y_max = _check_area(area)
    basis, offsets = _lattice(kind, cell_side_m(kind, a_m))
    turn = finite(rotation_rad, "rotation_rad")
    rotation = np.array([[math.cos(turn), -math.sin(turn)], [math.sin(turn), math.cos(turn)]])
    basis, offsets = basis @ rotation.T, offsets @ rotation.T
    centre = np.array([(x_min + x_max) / 2.0, (y_min + y_max) / 2.0] if origin is None else origin, dtype=np.float64)
    corners = np.array([[x_min, y_min], [x_max, y_min], [x_min, y_max], [x_max, y_max]]) - centre
    coefficients = np.linalg.solve(basis.T, corners.T).T  # the room's corners in lattice coordinates
    # two lattice steps of margin: the offsets reach up to a side beyond the translates
    low = np.floor(coefficients.min(axis=0)) - 2
    high = np.ceil(coefficients.max(axis=0)) + 2
    cells = float(np.prod(high - low + 1)) * len(offsets)
    if cells > MAX_BEACONS:
        raise InputError(
            f"the area {area} holds about {cells:.3g} beacons of the {kind} tessellation with a = {a_m} m; "
            f"at most {MAX_BEACONS:.0e} are generated"
        )
    i, j = np.meshgrid(np.arange(low[0], high[0] + 1), np.arange(low[1], high[1] + 1), indexing="ij")
    steps = np.column_stack([i.ravel(), j.ravel()]) @ basis
    points = (offsets[:, None, :] + steps[None, :, :]).reshape(-1, 2) + centre
    tolerance = 1e-9 * max(x_max - x_min, y_max - y_min)  # beacons on the walls, up to rounding, are kept
    inside = (
        (points[:, 0] >= x_min - tolerance)
        & (points[:, 0] <= x_max + tolerance)
        & (points[:, 1] >= y_min - tolerance)
        & (points[:, 1] <= y_max + tolerance)
    )
    return np.asarray(points[inside])


def tessellation_layout(layout: str, a_m: float, height_m: float, area: Area) -> BeaconMap:
    """The periodic tessellation of an equal-density cell over a rectangular room.

    One cell is centred on the room's centre (it is the cell of :func:`cell_layout` translated there);
    every vertex of the tessellation inside the rectangle (edges included) is a beacon
    (:func:`lattice_points`). Ids are ``T001``, ``S001``, ``H001``... ordered by y, then x.

    Notes
    -----
    Paper 001 [1]_ section III: "the positioning error distribution of a periodic array of cells can
    only improve upon that of the single cell": every beacon added to a cell adds a positive
    semi-definite term to ``H^T H``, so DOP can only fall.

    References
    ----------
    .. [1] M. H. Bergen, A. Arafa, X. Jin, R. Klukas, and J. F. Holzman, "Characteristics of angular
       precision and dilution of precision for optical wireless positioning," *J. Lightw. Technol.*,
       vol. 33, no. 20, pp. 4253-4260, Oct. 2015 (DOI not verified).
    """
    kind = check_cell_layout(layout)
    points = lattice_points(kind, a_m, area)
    if len(points) == 0:
        raise InputError(f"the area {area} holds no vertex of the {kind} tessellation with a = {a_m} m")
    return ordered_layout(kind, points, height_m)


def ordered_layout(
    layout: str, points: NDArray[np.float64], height_m: float | NDArray[np.float64], prefix: str = ""
) -> BeaconMap:
    """Beacons at ``points`` ``(k, 2)`` [m] on a ceiling at ``height_m`` [m] (one, or one per point),
    ordered by y, then x, with ids ``T001``, ``S001``, ``H001``... after the layout's name (or
    ``prefix``)."""
    kind = check_cell_layout(layout)
    extent = float(np.ptp(points, axis=0).max()) if len(points) else 0.0
    # sort on rounded coordinates: a row of beacons at y = 1e-17 and y = 0 is one row, ordered by x
    tolerance = 1e-9 * extent if extent > 0.0 else 1.0
    rounded = np.round(points / tolerance) * tolerance
    order = np.lexsort((rounded[:, 0], rounded[:, 1]))
    ids = [f"{prefix or kind[0].upper()}{k + 1:03d}" for k in range(len(order))]
    heights = np.asarray(height_m, dtype=np.float64)[order] if np.ndim(height_m) else height_m
    return BeaconMap(ids, _with_height(points[order], heights))


def grid_layout(
    n_x: int,
    n_y: int,
    spacing_m: float | tuple[float, float],
    height_m: float,
    center: tuple[float, float] = (0.0, 0.0),
) -> BeaconMap:
    """A rectangular ``n_x`` by ``n_y`` grid of beacons at height ``height_m`` [m], ids ``B1``...

    Paper 000 [1]_ section III.C uses nine beacons "in a square configuration", a 3x3 grid. Ids run
    along x first, then y, from the corner with the smallest x and y.

    References
    ----------
    .. [1] M. H. Bergen, F. S. Schaal, R. Klukas, J. Cheng, and J. F. Holzman, "Towards the implementation
       of a universal angle-based optical indoor positioning system," UBC Faculty Research and Publications
       (cIRcle), item 1.0396427 (journal, volume, pages, year and DOI not verified).
       https://open.library.ubc.ca/soa/cIRcle/collections/facultyresearchandpublications/52383/items/1.0396427
    """
    if int(n_x) != n_x or int(n_y) != n_y or n_x < 1 or n_y < 1:
        raise InputError(f"grid size must be positive integers, got {n_x} x {n_y}")
    dx, dy = (spacing_m, spacing_m) if isinstance(spacing_m, int | float) else spacing_m
    positive(dx, "grid spacing x")
    positive(dy, "grid spacing y")
    xs = center[0] + (np.arange(n_x) - (n_x - 1) / 2.0) * dx
    ys = center[1] + (np.arange(n_y) - (n_y - 1) / 2.0) * dy
    gx, gy = np.meshgrid(xs, ys, indexing="xy")
    xy = np.column_stack([gx.ravel(), gy.ravel()])
    return BeaconMap([f"B{k + 1}" for k in range(len(xy))], _with_height(xy, height_m))
