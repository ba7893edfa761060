"""Room design with DOP: cell statistics, paper 001's Table I and Fig. 6, minimum h/a, room maps.

Everything here evaluates :func:`optiloc.dop.dop` over receiver positions on a horizontal plane and
summarises it; a real camera enters it as per-bearing weights (:func:`camera_weights`). DOP depends
only on the relative geometry and scales with it: moving the receiver plane down by ``dh`` is the same
as raising the beacons by ``dh``, and scaling the scene by ``s`` scales DOP by ``s``. The h/a sweep
uses the first fact to evaluate every ratio in one vectorized call.
"""

from __future__ import annotations

import io
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Literal, get_args

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from optiloc._files import write_text
from optiloc._validate import MAX_GRID_POINTS, finite, positive, positive_sigma
from optiloc.beacons import (
    LAYOUTS,
    Area,
    BeaconMap,
    CellLayout,
    cell_layout,
    cell_vertices,
    check_cell_layout,
    tessellation_layout,
)
from optiloc.camera import CameraModel, angular_sigma, bearing_information
from optiloc.dop import BearingWeights, Convention, DopResult, as_convention, beacon_positions, dop
from optiloc.errors import InputError
from optiloc.geometry import FieldOfView

__all__ = [
    "PAPER_FIG6_OPTIMAL_WINDOW",
    "PAPER_TABLE_I",
    "CellStatistics",
    "HeightRatioSweep",
    "MinRatioRule",
    "MinimumRatio",
    "RoomMap",
    "Statistics",
    "TableRow",
    "camera_room_map",
    "camera_weights",
    "cell_map",
    "cell_points",
    "cell_statistics",
    "default_cell_step_m",
    "height_ratio_sweep",
    "min_height_ratio",
    "minimum_ratios",
    "room_map",
    "save_room_map_csv",
    "summarize",
    "table_i",
]

PAPER_TABLE_I: dict[CellLayout, tuple[float, float]] = {
    "triangle": (0.0265, 0.00095),
    "square": (0.0226, 0.00066),
    "hexagon": (0.0187, 0.00053),
}
"""Paper 001 Table I: mean and standard deviation of ``sigma_p(x, y, 0)`` [m], ``h = a = 1 m``,
``sigma_a = 1 deg``."""

PAPER_FIG6_OPTIMAL_WINDOW = (0.5, 2.0)
"""Paper 001 Fig. 6: the h/a window with small, uniform positioning-error standard deviations."""

MinRatioRule = Literal["paper", "geometric"]

_PAPER_CORNER_DISTANCE_PER_A: dict[CellLayout, float] = {
    "triangle": 1.0,
    "square": math.sqrt(2.0),
    "hexagon": 2.0,
}
"""Paper 001's corner-to-opposite-corner distances over ``a``, from its minimum-h/a formulas."""
_CELL_RINGS_FOR_ARRAY = 2.5
"""Half-width of the tessellated room around a cell, in cell diameters."""


@dataclass(frozen=True)
class Statistics:
    """DOP and ``sigma_p`` summarised over the available points of an evaluation grid.

    Means and standard deviations (population, ``ddof=0``) are over the available points only;
    NaN when no point is available. ``n_undefined`` counts the points directly below a beacon, where
    the azimuth-polar DOP does not exist (they are not available).
    """

    n_points: int
    coverage: float
    n_undefined: int
    mean_dop: float
    std_dop: float
    mean_sigma_p_m: float
    std_sigma_p_m: float
    max_sigma_p_m: float


def _masked_moments(
    values: NDArray[np.float64], mask: NDArray[np.bool_], axis: int | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Mean, population standard deviation and maximum of ``values`` where ``mask``; NaN where the
    mask is empty."""
    counts = mask.sum(axis=axis)
    clean = np.where(mask, values, 0.0)  # values outside the mask may be NaN (undefined DOP): keep them out of sums
    with np.errstate(invalid="ignore", divide="ignore"):  # an empty mask gives 0/0 = NaN, as documented
        mean = clean.sum(axis=axis) / counts
        # the mean gets its reduced axis back so that it broadcasts against ``values``
        centred = np.where(mask, values - np.expand_dims(mean, axis) if axis is not None else values - mean, 0.0)
        std = np.sqrt((centred * centred).sum(axis=axis) / counts)
    # initial=-inf: max() of an empty selection would raise; such entries become NaN by ``counts > 0``
    top = np.where(counts > 0, np.where(mask, values, -np.inf).max(axis=axis, initial=-np.inf), np.nan)
    return np.asarray(mean), np.asarray(std), np.asarray(top)


def summarize(result: DopResult, sigma_rad: float) -> Statistics:
    """Summary :class:`Statistics` of a :class:`DopResult` for an angular error ``sigma_rad`` [rad]."""
    sigma = positive_sigma(sigma_rad)
    mean, std, top = (float(v) for v in _masked_moments(result.dop, result.available))
    return Statistics(
        n_points=int(result.dop.size),
        coverage=result.coverage,
        n_undefined=int(np.count_nonzero(result.undefined)),
        mean_dop=mean,
        std_dop=std,
        mean_sigma_p_m=sigma * mean,
        std_sigma_p_m=sigma * std,
        max_sigma_p_m=sigma * top,
    )


def default_cell_step_m(a_m: float) -> float:
    """Default grid step [m] for cell statistics: ``a / 100``.

    Halving it changes the Table I means by far less than 0.5% (a test checks this).
    """
    return positive(a_m, "a_m") / 100.0


def cell_points(layout: str, a_m: float = 1.0, step_m: float | None = None, z_m: float = 0.0) -> NDArray[np.float64]:
    """Receiver positions ``(P, 3)`` [m] on a square grid inside a cell, on the plane ``z = z_m``.

    The grid has step ``step_m`` (default :func:`default_cell_step_m`); each point is the centre of a
    grid square, and those strictly inside the (convex) cell polygon are kept.

    Notes
    -----
    The receiver plane of paper 001 [1]_ section III, rastered over the cells of Fig. 4 for Table I and
    Fig. 6.

    References
    ----------
    .. [1] M. H. Bergen, A. Arafa, X. Jin, R. Klukas, and J. F. Holzman, "Characteristics of angular
       precision and dilution of precision for optical wireless positioning," *J. Lightw. Technol.*,
       vol. 33, no. 20, pp. 4253-4260, Oct. 2015 (DOI not verified).
    """
    vertices = cell_vertices(layout, a_m)
    step = positive(step_m if step_m is not None else default_cell_step_m(a_m), "step_m")
    low, high = vertices.min(axis=0), vertices.max(axis=0)
    counts = np.ceil((high - low) / step - 1e-9).astype(int)  # 1e-9: a side of whole steps gains no column
    if np.prod(counts) > MAX_GRID_POINTS:
        raise InputError(f"step_m = {step} m makes {int(np.prod(counts))} grid points; choose a larger step")
    start = (low + high) / 2.0 - (counts - 1) * step / 2.0  # centred on the cell
    gx, gy = np.meshgrid(start[0] + np.arange(counts[0]) * step, start[1] + np.arange(counts[1]) * step)
    xy = np.column_stack([gx.ravel(), gy.ravel()])
    inside = _inside_convex(xy, vertices)
    if not inside.any():
        raise InputError(f"step_m = {step} m leaves no grid point inside the {layout} cell; choose a smaller step")
    return np.column_stack([xy[inside], np.full(int(inside.sum()), float(z_m))])


def _inside_convex(xy: NDArray[np.float64], vertices: NDArray[np.float64]) -> NDArray[np.bool_]:
    """``True`` for points ``(..., 2)`` strictly inside a convex polygon (vertices in either order)."""
    edges = np.roll(vertices, -1, axis=0) - vertices
    relative = xy[..., None, :] - vertices
    cross = edges[:, 0] * relative[..., 1] - edges[:, 1] * relative[..., 0]
    # the sign of the polygon's area: +1 for counter-clockwise vertices, for which inside is left of each edge
    orientation = np.sign(np.sum(vertices[:, 0] * edges[:, 1] - vertices[:, 1] * edges[:, 0]))
    margin = 1e-9 * float(np.max(np.sum(edges * edges, axis=1)))  # points on an edge are outside
    return np.asarray(np.all(orientation * cross > margin, axis=-1))


@dataclass(frozen=True)
class CellStatistics(Statistics):
    """:class:`Statistics` over one cell, with the cell's parameters."""

    layout: str
    a_m: float
    height_m: float
    sigma_rad: float
    step_m: float
    convention: str
    tessellated: bool

    def as_dict(self) -> dict[str, Any]:
        """Plain dict (JSON-ready)."""
        return asdict(self)


def _cell_beacons(kind: CellLayout, a_m: float, height_m: float, tessellated: bool) -> BeaconMap:
    if not tessellated:
        return cell_layout(kind, a_m, height_m)
    # the cell is centred on the origin: twice its largest vertex radius is its diameter
    half_width = _CELL_RINGS_FOR_ARRAY * 2.0 * float(np.max(np.hypot(*cell_vertices(kind, a_m).T)))
    return tessellation_layout(kind, a_m, height_m, (-half_width, -half_width, half_width, half_width))


def cell_statistics(
    layout: str,
    *,
    a_m: float = 1.0,
    height_m: float = 1.0,
    sigma_rad: float = math.radians(1.0),
    step_m: float | None = None,
    convention: str | Convention = Convention.AZIMUTH_POLAR,
    fov: FieldOfView | None = None,
    tessellated: bool = False,
) -> CellStatistics:
    """Mean and standard deviation of DOP and ``sigma_p`` over a cell's interior on ``z = 0``.

    Parameters
    ----------
    layout : {"triangle", "square", "hexagon"}
        The equal-density cell (paper 001 Fig. 4), beacons at its vertices at ``height_m``.
    a_m, height_m : float
        Density parameter ``a`` [m] (one beacon per ``a**2``) and beacon height above the plane [m].
    sigma_rad : float
        Angular error ``sigma_a`` [rad].
    step_m : float, optional
        Grid step [m]; default ``a / 100``.
    convention, fov
        As for :func:`optiloc.dop.dop`.
    tessellated : bool
        Surround the cell by its periodic tessellation (a room about five cells across) instead of
        the single cell.

    Notes
    -----
    Paper 001 [1]_ section III and Table I; ``sigma_p = sigma_a * DOP`` (eq. (1)).

    References
    ----------
    .. [1] M. H. Bergen, A. Arafa, X. Jin, R. Klukas, and J. F. Holzman, "Characteristics of angular
       precision and dilution of precision for optical wireless positioning," *J. Lightw. Technol.*,
       vol. 33, no. 20, pp. 4253-4260, Oct. 2015 (DOI not verified).
    """
    kind = check_cell_layout(layout)
    sigma = positive_sigma(sigma_rad)
    height = positive(height_m, "height_m")
    step = step_m if step_m is not None else default_cell_step_m(a_m)
    beacons = _cell_beacons(kind, a_m, height, tessellated)
    result = dop(cell_points(kind, a_m, step), beacons, convention=convention, fov=fov)
    summary = summarize(result, sigma)
    return CellStatistics(
        **asdict(summary),
        layout=kind,
        a_m=float(a_m),
        height_m=height,
        sigma_rad=sigma,
        step_m=float(step),
        convention=as_convention(convention).value,
        tessellated=tessellated,
    )


@dataclass(frozen=True)
class TableRow:
    """One row of paper 001 Table I, reproduced beside the published values."""

    layout: str
    mean_sigma_p_m: float
    std_sigma_p_m: float
    paper_mean_m: float
    paper_std_m: float
    mean_relative_difference: float
    std_relative_difference: float
    array_mean_sigma_p_m: float
    array_std_sigma_p_m: float

    def as_dict(self) -> dict[str, Any]:
        """Plain dict (JSON-ready)."""
        return asdict(self)


def table_i(step_m: float | None = None, convention: str | Convention = Convention.AZIMUTH_POLAR) -> list[TableRow]:
    """Reproduce paper 001 Table I (``h = a = 1 m``, ``sigma_a = 1 deg``), single cell and array.

    The ``array_*`` columns put the same cell inside its tessellation: every value is lower, as the
    paper states ("a periodic array of cells can only improve upon ... the single cell").

    Notes
    -----
    Paper 001 [1]_ section III and Table I, the cells of Fig. 4; ``sigma_p = sigma_a * DOP`` (eq. (1)).

    References
    ----------
    .. [1] M. H. Bergen, A. Arafa, X. Jin, R. Klukas, and J. F. Holzman, "Characteristics of angular
       precision and dilution of precision for optical wireless positioning," *J. Lightw. Technol.*,
       vol. 33, no. 20, pp. 4253-4260, Oct. 2015 (DOI not verified).
    """
    rows = []
    for kind in LAYOUTS:
        single = cell_statistics(kind, step_m=step_m, convention=convention)
        array = cell_statistics(kind, step_m=step_m, convention=convention, tessellated=True)
        paper_mean, paper_std = PAPER_TABLE_I[kind]
        rows.append(
            TableRow(
                layout=kind,
                mean_sigma_p_m=single.mean_sigma_p_m,
                std_sigma_p_m=single.std_sigma_p_m,
                paper_mean_m=paper_mean,
                paper_std_m=paper_std,
                mean_relative_difference=single.mean_sigma_p_m / paper_mean - 1.0,
                std_relative_difference=single.std_sigma_p_m / paper_std - 1.0,
                array_mean_sigma_p_m=array.mean_sigma_p_m,
                array_std_sigma_p_m=array.std_sigma_p_m,
            )
        )
    return rows


@dataclass(frozen=True)
class HeightRatioSweep:
    """DOP and ``sigma_p`` statistics of one cell against the height-to-side ratio h/a.

    Arrays have one entry per ratio; ``sigma_p`` values are for ``a = a_m`` [m].
    """

    layout: str
    a_m: float
    sigma_rad: float
    convention: str
    ratios: NDArray[np.float64]
    mean_dop: NDArray[np.float64]
    std_dop: NDArray[np.float64]
    mean_sigma_p_m: NDArray[np.float64]
    std_sigma_p_m: NDArray[np.float64]
    coverage: NDArray[np.float64]

    def as_dict(self) -> dict[str, Any]:
        """Plain dict of lists (JSON-ready)."""
        return {key: value.tolist() if isinstance(value, np.ndarray) else value for key, value in asdict(self).items()}


def height_ratio_sweep(
    layout: str,
    ratios: ArrayLike,
    *,
    a_m: float = 1.0,
    sigma_rad: float = math.radians(1.0),
    step_m: float | None = None,
    convention: str | Convention = Convention.AZIMUTH_POLAR,
    fov: FieldOfView | None = None,
) -> HeightRatioSweep:
    """Paper 001 Fig. 6: mean and standard deviation of DOP and ``sigma_p`` against h/a.

    All ratios are evaluated in one call: beacons stay at ``z = a`` and the receiver plane moves to
    ``z = a (1 - h/a)``, which is the same relative geometry as beacons at ``h`` over ``z = 0``.

    Notes
    -----
    Paper 001 [1]_ section III and Fig. 6, the cells of Fig. 4; ``sigma_p = sigma_a * DOP`` (eq. (1)).

    References
    ----------
    .. [1] M. H. Bergen, A. Arafa, X. Jin, R. Klukas, and J. F. Holzman, "Characteristics of angular
       precision and dilution of precision for optical wireless positioning," *J. Lightw. Technol.*,
       vol. 33, no. 20, pp. 4253-4260, Oct. 2015 (DOI not verified).
    """
    kind = check_cell_layout(layout)
    sigma = positive_sigma(sigma_rad)
    ratio_values = np.atleast_1d(np.asarray(ratios, dtype=np.float64))
    if ratio_values.ndim != 1 or not np.all(np.isfinite(ratio_values)) or np.any(ratio_values <= 0.0):
        raise InputError(f"height ratios h/a must be positive finite numbers, got {ratio_values}")
    a = positive(a_m, "a_m")
    plane = cell_points(kind, a, step_m)
    points = np.broadcast_to(plane, (len(ratio_values), *plane.shape)).copy()  # a broadcast view is read-only
    points[..., 2] = a * (1.0 - ratio_values)[:, None]  # the plane moves down instead of the beacons up
    result = dop(points, cell_layout(kind, a, a), convention=convention, fov=fov)
    mean, std, _ = _masked_moments(result.dop, result.available, axis=1)
    counts = result.available.sum(axis=1)
    return HeightRatioSweep(
        layout=kind,
        a_m=a,
        sigma_rad=sigma,
        convention=as_convention(convention).value,
        ratios=ratio_values,
        mean_dop=mean,
        std_dop=std,
        mean_sigma_p_m=sigma * mean,
        std_sigma_p_m=sigma * std,
        coverage=counts / plane.shape[0],
    )


def min_height_ratio(layout: str, fov: FieldOfView, rule: MinRatioRule = "paper") -> float:
    """Smallest h/a at which a receiver in one corner of the cell still sees the opposite corner.

    Parameters
    ----------
    layout : {"triangle", "square", "hexagon"}
    fov : FieldOfView
        The receiver's field of view; its :attr:`~FieldOfView.max_polar_rad` is ``FOV / 2``.
    rule : {"paper", "geometric"}
        ``paper``: paper 001's formulas ``1/tan(FOV/2)``, ``sqrt(2)/tan(FOV/2)``, ``2/tan(FOV/2)``.
        ``geometric``: the largest vertex-to-vertex distance of the *equal-density* cell over ``a``,
        divided by ``tan(FOV/2)``.

    Returns
    -------
    float
        Minimum h/a [-]; 0 for a FOV of 180 deg or more.

    Notes
    -----
    The paper's [1]_ formulas (section III) are the corner-to-opposite-corner distances of cells with
    side ``a`` (triangle ``a``, square ``sqrt(2) a``, hexagon ``2 a``), not of its own equal-density
    cells of Fig. 4 (triangle side ``1.075 a``, hexagon diameter ``1.755 a``); only the square agrees.
    The ``geometric`` rule is the condition the paper states, applied to the cells it analyses.

    References
    ----------
    .. [1] M. H. Bergen, A. Arafa, X. Jin, R. Klukas, and J. F. Holzman, "Characteristics of angular
       precision and dilution of precision for optical wireless positioning," *J. Lightw. Technol.*,
       vol. 33, no. 20, pp. 4253-4260, Oct. 2015 (DOI not verified).
    """
    kind = check_cell_layout(layout)
    if fov.max_polar_rad >= math.pi / 2.0:  # tan(FOV/2) is infinite or negative: any height sees the corner
        return 0.0
    if rule == "paper":
        distance_per_a = _PAPER_CORNER_DISTANCE_PER_A[kind]
    elif rule == "geometric":
        vertices = cell_vertices(kind, 1.0)
        distance_per_a = float(np.max(np.linalg.norm(vertices[:, None] - vertices[None], axis=-1)))
    else:
        raise InputError(f"unknown minimum-ratio rule {rule!r}; expected 'paper' or 'geometric'")
    # the opposite corner, D away, is at polar angle atan(D / h): in view while h >= D / tan(FOV/2)
    return distance_per_a / math.tan(fov.max_polar_rad)


@dataclass(frozen=True)
class MinimumRatio:
    """The minimum h/a of one cell for a field of view by one rule, and the cell's statistics there.

    Attributes
    ----------
    layout : {"triangle", "square", "hexagon"}
    rule : {"paper", "geometric"}
    ratio : float
        :func:`min_height_ratio` [-].
    statistics : CellStatistics or None
        :func:`cell_statistics` at ``h = ratio * a`` (``a = 1 m``, ``sigma_a = 1 deg``, the papers'
        convention, the hemisphere in view); ``None`` where the ratio is 0 (a FOV of 180 deg or more).
    """

    layout: CellLayout
    rule: MinRatioRule
    ratio: float
    statistics: CellStatistics | None


def minimum_ratios(fov: FieldOfView) -> list[MinimumRatio]:
    """:func:`min_height_ratio` of every cell by every rule, and ``sigma_p`` over the cell at that ratio.

    Notes
    -----
    Paper 001 [1]_ section III: for a 120 deg FOV the paper reports a mean ``sigma_p`` of about 1.8 cm
    and a standard deviation of about 0.05 cm for all three cells at their minimum h/a. The
    ``geometric`` rule's ratios give that (1.76, 1.89, 1.89 cm); the paper's own formulas give 1.69,
    1.89 and 2.10 cm.

    References
    ----------
    .. [1] M. H. Bergen, A. Arafa, X. Jin, R. Klukas, and J. F. Holzman, "Characteristics of angular
       precision and dilution of precision for optical wireless positioning," *J. Lightw. Technol.*,
       vol. 33, no. 20, pp. 4253-4260, Oct. 2015 (DOI not verified).
    """
    rows = []
    for rule in get_args(MinRatioRule):
        for layout in LAYOUTS:
            ratio = min_height_ratio(layout, fov, rule)
            statistics = cell_statistics(layout, height_m=ratio) if ratio > 0.0 else None
            rows.append(MinimumRatio(layout, rule, ratio, statistics))
    return rows


@dataclass(frozen=True)
class RoomMap:
    """DOP over a horizontal plane of a room.

    Attributes
    ----------
    x_m, y_m : ndarray
        Grid coordinates [m]; :attr:`result` arrays have shape ``(len(y_m), len(x_m))``. The nodes
        include both edges of :attr:`area`, so the step is the requested one rounded to fit.
    z_m : float
        Height of the receiver plane [m].
    area : tuple
        The rectangle mapped, ``(x_min, y_min, x_max, y_max)`` [m].
    beacons : BeaconMap
    result : DopResult
    statistics : Statistics
        Over the available grid points (inside :attr:`region` if one is set), for :attr:`sigma_rad`.
    region : ndarray, shape (k, 2), optional
        Convex polygon [m] (a cell) the statistics are restricted to, and plots are clipped to.
    """

    x_m: NDArray[np.float64]
    y_m: NDArray[np.float64]
    z_m: float
    area: Area
    beacons: BeaconMap
    sigma_rad: float
    result: DopResult
    statistics: Statistics
    region: NDArray[np.float64] | None = None

    def sigma_p_m(self) -> NDArray[np.float64]:
        """``sigma_p`` [m] on the grid (NaN where no fix is available)."""
        return self.result.sigma_p(self.sigma_rad)

    def in_region(self) -> NDArray[np.bool_]:
        """Grid mask ``(len(y_m), len(x_m))`` of the points inside :attr:`region` (all if none)."""
        gx, gy = np.meshgrid(self.x_m, self.y_m)
        if self.region is None:
            return np.ones(gx.shape, dtype=bool)
        return _inside_convex(np.stack([gx, gy], axis=-1), self.region)


def _room_grid(
    positions: NDArray[np.float64],
    receiver_height_m: float,
    area: Area | None,
    step_m: float | None,
    min_beacons: int,
) -> tuple[NDArray[np.float64], NDArray[np.float64], float, Area, NDArray[np.float64]]:
    """Grid axes, plane height, area and points ``(ny, nx, 3)`` of a room map."""
    if len(positions) < min_beacons:
        raise InputError(f"a fix needs at least {min_beacons} beacons; the map has {len(positions)}")
    height = finite(receiver_height_m, "receiver height [m]")
    if area is None:
        (x_min, y_min), (x_max, y_max) = positions[:, :2].min(axis=0), positions[:, :2].max(axis=0)
        if x_max <= x_min or y_max <= y_min:
            raise InputError("the beacons span no area on the floor; give the area to map explicitly")
        area = (float(x_min), float(y_min), float(x_max), float(y_max))
    x_min, y_min, x_max, y_max = area
    if not all(map(math.isfinite, area)) or x_max <= x_min or y_max <= y_min:
        raise InputError(f"area must be x_min,y_min,x_max,y_max with x_max > x_min and y_max > y_min, got {area}")
    step = positive(step_m if step_m is not None else max(x_max - x_min, y_max - y_min) / 200.0, "step_m")
    n_x = max(2, round((x_max - x_min) / step) + 1)  # both edges are nodes: the step is rounded to fit
    n_y = max(2, round((y_max - y_min) / step) + 1)
    if n_x * n_y > MAX_GRID_POINTS:
        raise InputError(f"step_m = {step} m makes {n_x * n_y} grid points; choose a larger step")
    xs = np.linspace(x_min, x_max, n_x)
    ys = np.linspace(y_min, y_max, n_y)
    gx, gy = np.meshgrid(xs, ys)  # "xy" indexing: shape (ny, nx), x fastest, as RoomMap documents
    points = np.stack([gx, gy, np.full_like(gx, height)], axis=-1)
    return xs, ys, height, (float(x_min), float(y_min), float(x_max), float(y_max)), points


def _room(
    grid: tuple[NDArray[np.float64], NDArray[np.float64], float, Area, NDArray[np.float64]],
    beacons: BeaconMap,
    sigma: float,
    result: DopResult,
    region: NDArray[np.float64] | None,
) -> RoomMap:
    xs, ys, height, area, points = grid
    polygon = None if region is None else np.asarray(region, dtype=np.float64)
    inside = np.ones(points.shape[:-1], dtype=bool) if polygon is None else _inside_convex(points[..., :2], polygon)
    # the region restricts only the statistics: the map keeps the whole grid for plots
    picked = DopResult(
        result.dop[inside], result.available[inside], result.n_visible[inside], result.convention,
        result.undefined[inside],
    )  # fmt: skip
    return RoomMap(xs, ys, height, area, beacons, sigma, result, summarize(picked, sigma), polygon)


def room_map(
    beacons: BeaconMap,
    *,
    receiver_height_m: float = 0.0,
    area: Area | None = None,
    step_m: float | None = None,
    sigma_rad: float = math.radians(1.0),
    convention: str | Convention = Convention.AZIMUTH_POLAR,
    fov: FieldOfView | None = None,
    min_beacons: int = 2,
    region: NDArray[np.float64] | None = None,
) -> RoomMap:
    """DOP and ``sigma_p`` of any beacon map over a rectangle of the plane ``z = receiver_height_m``.

    ``area`` defaults to the beacons' bounding rectangle; ``step_m`` to 1/200 of its longer side.
    Grid nodes include the rectangle's edges. ``region`` (a convex polygon ``(k, 2)`` [m]) restricts
    the statistics to the points inside it.

    Notes
    -----
    The ``sigma_p(x, y, z)`` distribution of paper 001 [1]_ section III (there over the cells of
    Fig. 4), for any beacon map; ``sigma_p = sigma_a * DOP`` (eq. (1)).

    References
    ----------
    .. [1] M. H. Bergen, A. Arafa, X. Jin, R. Klukas, and J. F. Holzman, "Characteristics of angular
       precision and dilution of precision for optical wireless positioning," *J. Lightw. Technol.*,
       vol. 33, no. 20, pp. 4253-4260, Oct. 2015 (DOI not verified).
    """
    positions = beacon_positions(beacons)
    sigma = positive_sigma(sigma_rad)
    grid = _room_grid(positions, receiver_height_m, area, step_m, min_beacons)
    result = dop(grid[4], positions, convention=convention, fov=fov, min_beacons=min_beacons)
    return _room(grid, beacons, sigma, result, region)


def save_room_map_csv(room: RoomMap, path: str | Path) -> Path:
    """Write a room map as CSV, ``x_m,y_m,dop,sigma_p_m``, one row per grid point (x fastest; NaN
    where no fix is available); returns the path.

    Raises
    ------
    OutputError
        The path is a folder or cannot be written.
    """
    gx, gy = np.meshgrid(room.x_m, room.y_m)
    columns = np.column_stack([gx.ravel(), gy.ravel(), room.result.dop.ravel(), room.sigma_p_m().ravel()])
    buffer = io.StringIO()
    np.savetxt(buffer, columns, delimiter=",", header="x_m,y_m,dop,sigma_p_m", comments="", fmt="%.9g")
    return write_text(Path(path), buffer.getvalue())


def camera_weights(camera: CameraModel, sigma_px: float = 0.3) -> tuple[BearingWeights, float]:
    """A real camera's per-bearing weights for :func:`optiloc.dop.dop`, and the angular error they are
    relative to.

    Parameters
    ----------
    camera : CameraModel
        Its projection sets each bearing's angular error; its field of view and sensor, the bearings
        measured.
    sigma_px : float
        Centroid noise per image axis [px].

    Returns
    -------
    weights : BearingWeights
        For a body-frame bearing the camera sees, ``sigma_reference^2 B^T J^T J B / sigma_px^2``
        (:func:`optiloc.camera.bearing_information`); the mask is the camera's view.
    sigma_reference : float
        The camera's isotropic angular error on its optical axis for ``sigma_px`` [rad]:
        ``sigma_p = sigma_reference * dop`` [m].

    Notes
    -----
    Paper 001 [1]_ eq. (4) (paper 000 [2]_ eq. (7)) assumes one ``sigma_a`` for every angle of every
    beacon; a camera's error depends on where the bearing falls in its image (paper 000 section II.B.2:
    the azimuth error grows towards the centre). Each beacon in view contributes
    ``M B^T J^T J B M^T / (sigma_px^2 d^2)`` to the position information (``B`` the bearing's tangent
    basis, ``J`` the projection's Jacobian on it, ``M`` the body-to-global rotation, ``d`` the range)
    instead of the isotropic ``(I - u u^T) / (sigma_a^2 d^2)``.

    References
    ----------
    .. [1] M. H. Bergen, A. Arafa, X. Jin, R. Klukas, and J. F. Holzman, "Characteristics of angular
       precision and dilution of precision for optical wireless positioning," *J. Lightw. Technol.*,
       vol. 33, no. 20, pp. 4253-4260, Oct. 2015 (DOI not verified).
    .. [2] M. H. Bergen, F. S. Schaal, R. Klukas, J. Cheng, and J. F. Holzman, "Towards the implementation
       of a universal angle-based optical indoor positioning system," UBC Faculty Research and Publications
       (cIRcle), item 1.0396427 (journal, volume, pages, year and DOI not verified).
       https://open.library.ubc.ca/soa/cIRcle/collections/facultyresearchandpublications/52383/items/1.0396427
    """
    on_axis = max(camera.min_polar_rad + 1e-4, 1e-3)  # just inside the view: the azimuth needs a radius
    reference = float(angular_sigma(camera, [on_axis], sigma_px).isotropic_rad[0])

    def weights(directions_body: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        seen = camera.project(directions_body).visible
        information = np.zeros((*seen.shape, 3, 3))
        if seen.any():
            information[seen] = bearing_information(camera, directions_body[seen], sigma_px)
        # a step of the Jacobian's central difference past the lens's limit gives NaN: no information
        return reference**2 * np.nan_to_num(information), seen

    return weights, reference


def camera_room_map(
    beacons: BeaconMap,
    camera: CameraModel,
    *,
    sigma_px: float = 0.3,
    receiver_height_m: float = 0.0,
    area: Area | None = None,
    step_m: float | None = None,
    orientation: Rotation | None = None,
    min_beacons: int = 2,
) -> RoomMap:
    """:func:`room_map` with a real camera (:func:`camera_weights`): its ``sigma_rad`` is the camera's
    on-axis angular error, so ``sigma_p_m()`` is the camera's positioning error.

    Notes
    -----
    The DOP of paper 000 [1]_ eq. (7) and paper 001 [2]_ eq. (4) with each bearing weighted by the
    camera's angular error where it falls in the image, instead of one ``sigma_a`` for all
    (:func:`camera_weights`).

    References
    ----------
    .. [1] M. H. Bergen, F. S. Schaal, R. Klukas, J. Cheng, and J. F. Holzman, "Towards the implementation
       of a universal angle-based optical indoor positioning system," UBC Faculty Research and Publications
       (cIRcle), item 1.0396427 (journal, volume, pages, year and DOI not verified).
       https://open.library.ubc.ca/soa/cIRcle/collections/facultyresearchandpublications/52383/items/1.0396427
    .. [2] M. H. Bergen, A. Arafa, X. Jin, R. Klukas, and J. F. Holzman, "Characteristics of angular
       precision and dilution of precision for optical wireless positioning," *J. Lightw. Technol.*,
       vol. 33, no. 20, pp. 4253-4260, Oct. 2015 (DOI not verified).
    """
    positions = beacon_positions(beacons)
    grid = _room_grid(positions, receiver_height_m, area, step_m, min_beacons)
    weights, reference = camera_weights(camera, sigma_px)
    result = dop(
        grid[4],
        positions,
        convention=Convention.ISOTROPIC,
        orientation=orientation,
        min_beacons=min_beacons,
        weights=weights,
    )
    # the weights are relative to reference**2, so sigma_p = reference * dop
    return _room(grid, beacons, reference, result, None)


def cell_map(
    layout: str,
    *,
    a_m: float = 1.0,
    height_m: float = 1.0,
    sigma_rad: float = math.radians(1.0),
    step_m: float | None = None,
    convention: str | Convention = Convention.AZIMUTH_POLAR,
    fov: FieldOfView | None = None,
    tessellated: bool = False,
) -> RoomMap:
    """:func:`room_map` over a cell's bounding rectangle, statistics restricted to the cell (Fig. 5).

    Notes
    -----
    Paper 001 [1]_ section III and Fig. 5: ``sigma_p(x, y, 0)`` over the cells of Fig. 4;
    ``sigma_p = sigma_a * DOP`` (eq. (1)).

    References
    ----------
    .. [1] M. H. Bergen, A. Arafa, X. Jin, R. Klukas, and J. F. Holzman, "Characteristics of angular
       precision and dilution of precision for optical wireless positioning," *J. Lightw. Technol.*,
       vol. 33, no. 20, pp. 4253-4260, Oct. 2015 (DOI not verified).
    """
    kind = check_cell_layout(layout)
    vertices = cell_vertices(kind, a_m)
    (x_min, y_min), (x_max, y_max) = vertices.min(axis=0), vertices.max(axis=0)
    return room_map(
        _cell_beacons(kind, a_m, positive(height_m, "height_m"), tessellated),
        area=(float(x_min), float(y_min), float(x_max), float(y_max)),
        step_m=step_m if step_m is not None else default_cell_step_m(a_m),
        sigma_rad=sigma_rad,
        convention=convention,
        fov=fov,
        region=vertices,
    )
