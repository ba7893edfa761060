"""What a designer asks for: a room, a receiver and a requirement, read from YAML and checked.

A design file::

    name: office
    room:
      polygon_m: [[0, 0], [20, 0], [20, 10], [0, 10]]   # the floor plan, in order around it
      keep_out_m: [[[8, 4], [12, 4], [12, 6], [8, 6]]]  # ceiling areas where no beacon may go
      ceiling_m: 3.0
      zones:                    # optional: parts of the ceiling at another height (the first that holds a point)
        - {polygon_m: [[0, 0], [5, 0], [5, 10], [0, 10]], ceiling_m: 3.5}
      fixtures_m: [[2, 2], [18, 8, 2.9]]  # optional: beacons already installed ([x, y] on the ceiling, or [x, y, z])
    receiver:
      height_m: [0.8, 1.2]      # lowest and highest receiver
      max_tilt_deg: 0           # the receiver's axis within this of the vertical
      fov_deg: 120
      sigma_deg: 1.0            # angular error of one bearing
      # camera: phone.yaml      # or a camera file (beside the design file): its view and its angular
      # sigma_px: 0.3           # error where each bearing falls in the image, for this centroid noise
    requirement:
      sigma_p_m: 0.01           # positioning error sigma_p = sigma_a * DOP (or p95_error_m: the 95th
      coverage: 0.95            # percentile of the 3D error) met at this fraction of the floor
      method: aoa               # aoa (orientation known) or pose (orientation-free)
      min_in_view: 2            # beacons in view everywhere it is met (default: what the method needs)
    search:                     # optional
      layouts: [triangle, square, hexagon]
      step_m: 0.25              # floor grid the requirement is checked on
      free: true                # also prune the best lattice beacon by beacon (optiloc.design.prune)
    cost_per_beacon: 40         # optional: the cost of one new beacon, in any currency
    identification:             # optional: plan the beacons' codes for this camera
      fps: 240                  # temporal codes over a window of frames ...
      colours: 3
      window_s: 0.5
      # method: stripes         # ... or one frequency per beacon, read from a rolling-shutter photo's
      # row_rate_hz: 47500      # stripes (default: the camera file's row rate)
      # psf_sigma_px: 40        # the focal spot's size
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from optiloc._files import field_path, parse_document, read_text
from optiloc._validate import LARGEST_COORDINATE_M
from optiloc.beacons import LAYOUTS, CellLayout
from optiloc.camera import CameraModel
from optiloc.dop import BearingWeights
from optiloc.errors import FileFormatError, InputError
from optiloc.geometry import FieldOfView

__all__ = [
    "EMBEDDED_DESIGNS",
    "MAX_FLOOR_POINTS",
    "DesignProblem",
    "IdentificationSpec",
    "design_problem",
    "inside_polygon",
    "load_building",
    "load_design_problem",
    "on_boundary",
    "polygon_area",
]

FloatArray = NDArray[np.float64]

EMBEDDED_DESIGNS = {"office": "office_design.yaml"}
"""Design files that ship with optiloc, by name: ``optiloc design office``."""

MAX_FLOOR_POINTS = 10**6
"""Most points of the floor grid a design is checked on (``search.step_m`` over the room)."""

Point = tuple[float, float]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


class _Zone(_Strict):
    polygon_m: list[Point] = Field(min_length=3, max_length=1000)
    ceiling_m: float = Field(gt=0.0, le=LARGEST_COORDINATE_M)


class _Room(_Strict):
    polygon_m: list[Point] = Field(min_length=3, max_length=1000)
    keep_out_m: list[list[Point]] = Field(default_factory=list, max_length=1000)
    ceiling_m: float = Field(gt=0.0, le=LARGEST_COORDINATE_M)
    zones: list[_Zone] = Field(default_factory=list, max_length=1000)
    fixtures_m: list[tuple[float, float] | tuple[float, float, float]] = Field(default_factory=list, max_length=10000)


class _Receiver(_Strict):
    height_m: tuple[float, float] = (0.8, 1.2)
    max_tilt_deg: float = Field(0.0, ge=0.0, lt=90.0)
    fov_deg: float | None = Field(None, gt=0.0, le=360.0)
    sigma_deg: float | None = Field(None, gt=0.0, le=180.0)
    camera: str | None = Field(None, min_length=1, max_length=4096)
    sigma_px: float | None = Field(None, gt=0.0, le=1000.0)


class _Requirement(_Strict):
    sigma_p_m: float | None = Field(None, gt=0.0)
    p95_error_m: float | None = Field(None, gt=0.0)
    coverage: float = Field(0.95, gt=0.0, le=1.0)
    method: Literal["aoa", "pose"] = "aoa"
    min_in_view: int | None = Field(None, ge=2, le=1000)


class _Identification(_Strict):
    method: Literal["temporal", "stripes"] = "temporal"
    fps: float | None = Field(None, gt=0.0, le=1e5)
    colours: int = Field(3, ge=1, le=3)
    window_s: float = Field(0.5, gt=0.0, le=60.0)
    row_rate_hz: float | None = Field(None, gt=0.0, le=1e9)
    psf_sigma_px: float = Field(3.0, gt=0.0, le=1000.0)
    min_stripes: float = Field(4.0, gt=0.0, le=1000.0)


@dataclass(frozen=True)
class IdentificationSpec:
    """How a design's beacons are to be identified (the design file's ``identification``).

    Attributes
    ----------
    method : {"temporal", "stripes"}
        Codes decoded over a window of frames, or one frequency per beacon read from the stripes of
        a rolling-shutter photo.
    fps, colours, window_s
        Temporal: the frame rate [Hz], colour channels and decoder window [s].
    row_rate_hz, psf_sigma_px, min_stripes
        Stripes: rows read per second [Hz], the focal spot's sigma [px] and the stripes the lowest
        frequency draws across it (:func:`optiloc.scene.stripe_frequencies`).
    """

    method: str = "temporal"
    fps: float | None = 240.0
    colours: int = 3
    window_s: float = 0.5
    row_rate_hz: float | None = None
    psf_sigma_px: float = 3.0
    min_stripes: float = 4.0


class _Search(_Strict):
    layouts: list[CellLayout] = Field(default_factory=lambda: list(LAYOUTS), min_length=1)
    step_m: float = Field(0.25, gt=0.0)
    free: bool = True


class _DesignFile(_Strict):
    name: str = Field("", max_length=200)
    room: _Room
    receiver: _Receiver = _Receiver()
    requirement: _Requirement
    search: _Search = _Search()
    identification: _Identification | None = None
    cost_per_beacon: float | None = Field(None, ge=0.0, le=1e12)


@dataclass(frozen=True, eq=False)
class DesignProblem:
    """A room, a receiver and a requirement (module notes), checked.

    Attributes
    ----------
    name : str
    polygon_m : ndarray, shape (k, 2)
        The floor plan [m], a simple polygon.
    keep_out_m : tuple of ndarray
        Ceiling areas where no beacon may go, each ``(k, 2)`` [m], inside the room.
    ceiling_m : float
        Height of the beacons [m].
    heights_m : tuple of float
        Lowest and highest receiver [m], below the ceiling.
    max_tilt_rad, fov, sigma_rad
        Largest tilt of the receiver's axis [rad], its field of view, one bearing's angular error [rad]
        (with a camera: its error on the optical axis, which the camera's weights are relative to).
    zones : tuple of (ndarray, float)
        Parts of the ceiling at another height: a polygon ``(k, 2)`` [m] and its height [m].
    fixtures_m : ndarray, shape (f, 3)
        Beacons already installed [m]: part of every design, never moved.
    measure : {"sigma_p", "p95"}
        What the requirement bounds at a floor point (:data:`optiloc.design.information.ERROR_MEASURES`).
    required_m, coverage : float
        The requirement: that measure at most ``required_m`` [m] on this fraction of the floor.
    method : {"aoa", "pose"}
    min_in_view : int
        Beacons a floor point must see for the requirement to count as met there.
    layouts : tuple of str
    step_m : float
        Floor grid of the check [m].
    free : bool
        Whether the search also prunes its best lattice (:mod:`optiloc.design.prune`).
    cost_per_beacon : float or None
        The cost of one new beacon.
    camera : CameraModel or None
        A real camera: its view and the angular error of each bearing where it falls in the image
        (:func:`optiloc.planning.camera_weights`) replace a cone and one ``sigma_rad``.
    sigma_px : float
        The camera's centroid noise per image axis [px].
    identification : IdentificationSpec or None
        What the codes are planned for (:mod:`optiloc.design.identification`); ``None``: no plan.
    """

    name: str
    polygon_m: FloatArray
    keep_out_m: tuple[FloatArray, ...]
    ceiling_m: float
    heights_m: tuple[float, float]
    max_tilt_rad: float
    fov: FieldOfView
    sigma_rad: float
    measure: str
    required_m: float
    coverage: float
    method: str
    min_in_view: int
    layouts: tuple[CellLayout, ...]
    step_m: float
    zones: tuple[tuple[FloatArray, float], ...] = ()
    fixtures_m: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))
    free: bool = True
    cost_per_beacon: float | None = None
    camera: CameraModel | None = None
    sigma_px: float = 0.3
    identification: IdentificationSpec | None = None

    @property
    def requirement_label(self) -> str:
        """The requirement in words: ``"sigma_p <= 1 cm"``, or ``"95 % error <= 2 cm"``."""
        name = "sigma_p" if self.measure == "sigma_p" else "95 % error"
        return f"{name} <= {100 * self.required_m:g} cm"

    @property
    def highest_ceiling_m(self) -> float:
        """The highest beacon position there can be [m]: the ceiling's, its zones' and the fixtures'."""
        heights = [self.ceiling_m, *(height for _, height in self.zones), *self.fixtures_m[:, 2].tolist()]
        return max(heights)

    def ceiling_at(self, xy: FloatArray) -> FloatArray:
        """The ceiling's height [m] above each point ``(m, 2)`` [m]: the first zone that holds it, else
        the room's."""
        heights = np.full(len(xy), self.ceiling_m)
        unassigned = np.ones(len(xy), dtype=bool)
        for polygon, height in self.zones:
            inside = unassigned & inside_polygon(xy, polygon)
            heights[inside] = height
            unassigned &= ~inside
        return heights

    @property
    def guaranteed_fov(self) -> FieldOfView:
        """The cone every receiver sees, however it tilts within :attr:`max_tilt_rad`: the field of
        view narrowed by the tilt on each side (a tilted camera: the cone inside its sensor's edges)."""
        if self.camera is not None and self.max_tilt_rad > 0.0:
            return FieldOfView(inscribed_polar_rad(self.camera) - self.max_tilt_rad)
        return FieldOfView(self.fov.max_polar_rad - self.max_tilt_rad)

    @cached_property
    def bearing_weights(self) -> BearingWeights | None:
        """The camera's per-bearing information (:func:`optiloc.planning.camera_weights`), or ``None``
        for an isotropic ``sigma_rad``."""
        if self.camera is None:
            return None
        from optiloc.planning import camera_weights

        return camera_weights(self.camera, self.sigma_px)[0]

    def floor_grid(self) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
        """Cell centres ``x (nx,)``, ``y (ny,)`` [m] of a grid of about ``step_m`` over the room's
        bounding box, and which of them ``(ny, nx)`` lie inside the polygon."""
        low, high = self.polygon_m.min(axis=0), self.polygon_m.max(axis=0)
        counts = np.maximum(np.ceil((high - low) / self.step_m).astype(int), 1)
        xs = low[0] + (np.arange(counts[0]) + 0.5) * (high[0] - low[0]) / counts[0]
        ys = low[1] + (np.arange(counts[1]) + 0.5) * (high[1] - low[1]) / counts[1]
        grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
        return xs, ys, inside_polygon(grid, self.polygon_m).reshape(len(ys), len(xs))

    def floor_points(self) -> FloatArray:
        """The floor points ``(m, 2)`` [m] the requirement is checked on: :meth:`floor_grid`'s inside
        the polygon, row by row."""
        xs, ys, inside = self.floor_grid()
        grid = np.stack(np.meshgrid(xs, ys), axis=-1)
        return np.asarray(grid[inside])


def inscribed_polar_rad(camera: CameraModel) -> float:
    """The polar angle [rad] of the widest cone about the optical axis inside the camera's sensor:
    the nearest of its edges' midpoints."""
    width, height = camera.width_px, camera.height_px
    edges = np.array([[width / 2 - 0.5, -0.5], [width / 2 - 0.5, height - 0.5], [-0.5, height / 2 - 0.5],
                      [width - 0.5, height / 2 - 0.5]])  # fmt: skip
    directions = camera.unproject(edges)
    polar = np.arccos(np.clip(directions[:, 2] / np.linalg.norm(directions, axis=1), -1.0, 1.0))
    finite = polar[np.isfinite(polar)]
    return float(min(finite.min(), camera.max_polar_rad)) if len(finite) else camera.max_polar_rad


def on_boundary(points: FloatArray, polygon: FloatArray, tolerance_m: float = 1e-9) -> NDArray[np.bool_]:
    """Whether each point ``(m, 2)`` lies on an edge of the polygon ``(k, 2)``, to ``tolerance_m`` [m]."""
    start, end = polygon[None], np.roll(polygon, -1, axis=0)[None]
    edge = end - start
    length2 = np.maximum(np.sum(edge**2, axis=-1), 1e-300)
    t = np.clip(np.sum((points[:, None] - start) * edge, axis=-1) / length2, 0.0, 1.0)
    nearest = start + t[..., None] * edge
    return np.asarray(np.min(np.linalg.norm(points[:, None] - nearest, axis=-1), axis=1) <= tolerance_m)


def inside_polygon(points: FloatArray, polygon: FloatArray) -> NDArray[np.bool_]:
    """Whether each point ``(m, 2)`` lies inside a simple polygon ``(k, 2)`` (even-odd rule; a point
    on an edge may fall either way)."""
    x, y = points[:, 0:1], points[:, 1:2]
    start, end = polygon, np.roll(polygon, -1, axis=0)
    crosses = (start[:, 1] > y) != (end[:, 1] > y)
    with np.errstate(divide="ignore", invalid="ignore"):  # horizontal edges never cross: masked out
        at = start[:, 0] + (y - start[:, 1]) * (end[:, 0] - start[:, 0]) / (end[:, 1] - start[:, 1])
    return np.asarray(np.count_nonzero(crosses & (x < at), axis=1) % 2 == 1)


def polygon_area(polygon: FloatArray) -> float:
    """Area [m^2] of a simple polygon ``(k, 2)`` (the shoelace formula)."""
    x, y = polygon[:, 0], polygon[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def _segments_cross(polygon: FloatArray) -> tuple[int, int] | None:
    """The first pair of non-adjacent edges that touch or cross, or ``None`` for a simple polygon."""
    count = len(polygon)
    start, end = polygon, np.roll(polygon, -1, axis=0)

    def side(a: FloatArray, b: FloatArray, c: FloatArray) -> FloatArray:
        return np.asarray(np.sign((b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1])
                                  - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0])))  # fmt: skip

    for i in range(count):
        others = np.array([j for j in range(i + 1, count) if j != i + 1 and not (i == 0 and j == count - 1)])
        if not len(others):
            continue
        p, q, r, s = start[i], end[i], start[others], end[others]
        crossing = (side(p, q, r) * side(p, q, s) <= 0) & (side(r, s, p) * side(r, s, q) <= 0)
        # edges on one line meet only where their extents along it overlap
        collinear = (side(p, q, r) == 0) & (side(p, q, s) == 0)
        axis = q - p
        t_r, t_s = (r - p) @ axis, (s - p) @ axis
        overlap = (np.maximum(t_r, t_s) >= 0.0) & (np.minimum(t_r, t_s) <= float(axis @ axis))
        crossing &= ~collinear | overlap
        if crossing.any():
            return i, int(others[np.argmax(crossing)])
    return None


def _checked_polygon(path: str | Path, where: str, vertices: list[Point]) -> FloatArray:
    """``vertices`` as an array, refused (naming ``path`` and ``where``) unless a simple polygon of
    positive area within the coordinate limit."""
    polygon = np.asarray(vertices, dtype=np.float64)
    if np.abs(polygon).max() > LARGEST_COORDINATE_M:
        raise FileFormatError(path, where, f"coordinates must be within +-{LARGEST_COORDINATE_M:g} m")
    area = polygon_area(polygon)
    crossing = _segments_cross(polygon) if area > 0.0 else None
    if crossing is not None:
        first, second = crossing
        raise FileFormatError(path, where, f"the polygon crosses itself: edges {first + 1} and {second + 1} meet")
    if not area > 0.0:
        raise FileFormatError(path, where, "the polygon encloses no area (or crosses itself)")
    return polygon


def _problem(parsed: _DesignFile, path: str | Path) -> DesignProblem:
    room, receiver, requirement = parsed.room, parsed.receiver, parsed.requirement
    polygon = _checked_polygon(path, "room.polygon_m", room.polygon_m)
    keep_outs = []
    for index, zone in enumerate(room.keep_out_m):
        where = f"room.keep_out_m[{index}]"
        if len(zone) < 3:
            raise FileFormatError(path, where, "expected a polygon of at least 3 points")
        shape = _checked_polygon(path, where, zone)
        if not (inside_polygon(shape, polygon) | on_boundary(shape, polygon, 1e-9 * LARGEST_COORDINATE_M)).all():
            raise FileFormatError(path, where, "a keep-out zone must lie inside the room's polygon")
        keep_outs.append(shape)
    zones = []
    for index, part in enumerate(room.zones):
        shape = _checked_polygon(path, f"room.zones[{index}].polygon_m", part.polygon_m)
        if not (inside_polygon(shape, polygon) | on_boundary(shape, polygon, 1e-9 * LARGEST_COORDINATE_M)).all():
            raise FileFormatError(path, f"room.zones[{index}].polygon_m", "a zone must lie inside the room's polygon")
        zones.append((shape, part.ceiling_m))
    low, high = receiver.height_m
    if not (math.isfinite(low) and 0.0 <= low <= high):
        raise FileFormatError(path, "receiver.height_m", f"expected [lowest, highest] >= 0 m, got {[low, high]}")
    for where, ceiling in [("room.ceiling_m", room.ceiling_m)] + [
        (f"room.zones[{index}].ceiling_m", part.ceiling_m) for index, part in enumerate(room.zones)
    ]:
        if high >= ceiling:
            raise FileFormatError(
                path, where, f"the ceiling ({ceiling:g} m) must be above the highest receiver ({high:g} m)"
            )
    fixtures = _fixtures(path, room.fixtures_m, polygon, zones, room.ceiling_m, high)
    if requirement.sigma_p_m is not None and requirement.p95_error_m is None:
        measure, required = "sigma_p", requirement.sigma_p_m
    elif requirement.p95_error_m is not None and requirement.sigma_p_m is None:
        measure, required = "p95", requirement.p95_error_m
    else:
        raise FileFormatError(path, "requirement", "give one of sigma_p_m and p95_error_m")
    camera, sigma_px = _camera(path, receiver)
    tilt = math.radians(receiver.max_tilt_deg)
    if camera is None:
        fov_deg = 120.0 if receiver.fov_deg is None else receiver.fov_deg
        half, sigma_rad = math.radians(fov_deg) / 2.0, math.radians(receiver.sigma_deg or 1.0)
        inner, where = half, "receiver.fov_deg"
    else:
        from optiloc.planning import camera_weights

        half, sigma_rad = camera.max_polar_rad, camera_weights(camera, sigma_px)[1]
        inner, where = (inscribed_polar_rad(camera) if tilt > 0.0 else half), "receiver.camera"
        fov_deg = 2.0 * math.degrees(half)
    if inner - tilt <= 0.0:
        raise FileFormatError(
            path, where,
            f"a {fov_deg:g} deg field of view tilted by up to {receiver.max_tilt_deg:g} deg guarantees no "
            "direction in view; widen it or tilt less",
        )  # fmt: skip
    step = parsed.search.step_m
    extent = polygon.max(axis=0) - polygon.min(axis=0)
    if float(np.prod(np.ceil(extent / step))) > MAX_FLOOR_POINTS:
        raise FileFormatError(
            path, "search.step_m", f"a {step:g} m grid over this room has more than {MAX_FLOOR_POINTS:.0e} points"
        )
    needed = 2 if requirement.method == "aoa" else 3
    in_view = needed if requirement.min_in_view is None else requirement.min_in_view
    if in_view < needed:
        raise FileFormatError(path, "requirement.min_in_view", f"{requirement.method} needs {needed} beacons in view")
    problem = DesignProblem(
        name=parsed.name or Path(str(path)).stem,
        polygon_m=polygon,
        keep_out_m=tuple(keep_outs),
        ceiling_m=room.ceiling_m,
        heights_m=(low, high),
        max_tilt_rad=tilt,
        fov=FieldOfView(min(half, math.pi), camera.min_polar_rad if camera is not None else 0.0),
        sigma_rad=sigma_rad,
        measure=measure,
        required_m=required,
        coverage=requirement.coverage,
        method=requirement.method,
        min_in_view=in_view,
        layouts=tuple(dict.fromkeys(parsed.search.layouts)),
        step_m=step,
        zones=tuple(zones),
        fixtures_m=fixtures,
        free=parsed.search.free,
        cost_per_beacon=parsed.cost_per_beacon,
        camera=camera,
        sigma_px=sigma_px,
        identification=_identification(path, parsed.identification, camera),
    )
    if not len(problem.floor_points()):
        raise FileFormatError(
            path, "search.step_m", f"a {step:g} m grid puts no point inside the room; use a finer step"
        )
    return problem


def _identification(
    path: str | Path, given: _Identification | None, camera: CameraModel | None
) -> IdentificationSpec | None:
    """The identification asked for, with what its method needs: a frame rate (temporal), a row rate
    (stripes: given, or the camera file's)."""
    if given is None:
        return None
    if given.method == "temporal":
        if given.fps is None:
            raise FileFormatError(path, "identification.fps", "temporal codes need the camera's frame rate")
        return IdentificationSpec("temporal", given.fps, given.colours, given.window_s)
    row_rate = given.row_rate_hz if given.row_rate_hz is not None else (camera.row_rate_hz if camera else None)
    if row_rate is None:
        raise FileFormatError(
            path, "identification.row_rate_hz", "stripes need the rows read per second (here or in the camera file)"
        )
    return IdentificationSpec("stripes", None, 1, given.window_s, row_rate, given.psf_sigma_px, given.min_stripes)


def _camera(path: str | Path, receiver: _Receiver) -> tuple[CameraModel | None, float]:
    """The receiver's camera (a file beside the design file, or a path), and its centroid noise [px];
    refused with ``fov_deg`` or ``sigma_deg``, which the camera sets."""
    sigma_px = 0.3 if receiver.sigma_px is None else receiver.sigma_px
    if receiver.camera is None:
        if receiver.sigma_px is not None:
            raise FileFormatError(path, "receiver.sigma_px", "the centroid noise of a camera: give receiver.camera")
        return None, sigma_px
    for field_name in ("fov_deg", "sigma_deg"):
        if getattr(receiver, field_name) is not None:
            raise FileFormatError(
                path, f"receiver.{field_name}", "the camera sets the field of view and the error; leave this out"
            )
    from optiloc.camera import load_camera

    camera_path = Path(receiver.camera)
    if not camera_path.is_absolute() and Path(str(path)).is_file():
        camera_path = Path(str(path)).parent / camera_path
    if not camera_path.is_file():
        raise FileFormatError(path, "receiver.camera", f"no camera file {camera_path}")
    return load_camera(camera_path), sigma_px


def _fixtures(
    path: str | Path,
    given: list[tuple[float, float] | tuple[float, float, float]],
    polygon: FloatArray,
    zones: list[tuple[FloatArray, float]],
    ceiling_m: float,
    highest_receiver_m: float,
) -> FloatArray:
    """The installed beacons ``(f, 3)`` [m]: inside the room, above the highest receiver; an ``[x, y]``
    sits on the ceiling there (its zone's height, or the room's)."""
    fixtures = np.zeros((len(given), 3))
    for index, point in enumerate(given):
        where = f"room.fixtures_m[{index}]"
        xy = np.array(point[:2], dtype=np.float64)
        if np.abs(np.asarray(point)).max() > LARGEST_COORDINATE_M:
            raise FileFormatError(path, where, f"coordinates must be within +-{LARGEST_COORDINATE_M:g} m")
        if not (inside_polygon(xy[None], polygon) | on_boundary(xy[None], polygon, 1e-9 * LARGEST_COORDINATE_M))[0]:
            raise FileFormatError(path, where, "a fixture must lie inside the room's polygon")
        height = ceiling_m
        for shape, zone_height in zones:
            if inside_polygon(xy[None], shape)[0]:
                height = zone_height
                break
        z = float(point[2]) if len(point) == 3 else height
        if z <= highest_receiver_m:
            raise FileFormatError(path, where, f"a fixture at {z:g} m is not above the highest receiver")
        fixtures[index] = (xy[0], xy[1], z)
    return fixtures


def design_problem(document: Any, path: str | Path) -> DesignProblem:
    """A design problem from a parsed document (module notes).

    Raises
    ------
    FileFormatError
        Naming ``path``, the field and what was expected: unknown or missing fields, a polygon that
        crosses itself or encloses nothing, a keep-out zone outside the room, a receiver at or above
        the ceiling, a field of view that the tilt leaves empty.
    """
    if not isinstance(document, dict):
        raise FileFormatError(path, "", "expected a mapping with room, receiver and requirement")
    try:
        parsed = _DesignFile.model_validate(document)
    except ValidationError as error:
        first = error.errors()[0]
        raise FileFormatError(path, field_path(first["loc"]), first["msg"]) from None
    return _problem(parsed, path)


def load_building(path: str | Path) -> list[DesignProblem]:
    """The rooms of a building: every design file in a folder (``.yaml``, ``.yml``, ``.json``, by
    name), a file whose ``rooms`` lists design documents (each taking the sections of ``defaults``
    it does not give, field by field), or one design file or embedded design.

    Raises
    ------
    FileFormatError
        As :func:`design_problem`, naming ``rooms[i]`` and the field; two rooms of one name.
    InputError
        An empty folder, or neither a file nor an embedded design.
    """
    folder = Path(path)
    if folder.is_dir():
        files = sorted(p for p in folder.iterdir() if p.suffix.lower() in (".yaml", ".yml", ".json"))
        if not files:
            raise InputError(f"{folder}: no design files (.yaml, .yml, .json) in the folder")
        problems = [load_design_problem(file) for file in files]
    elif str(path) not in EMBEDDED_DESIGNS and folder.is_file():
        kind = "json" if folder.suffix.lower() == ".json" else "yaml"
        document = parse_document(folder, read_text(folder), kind)
        if not (isinstance(document, dict) and "rooms" in document):
            return [design_problem(document, folder)]
        rooms, defaults = document["rooms"], document.get("defaults", {})
        if not isinstance(rooms, list) or not rooms or not isinstance(defaults, dict):
            raise FileFormatError(folder, "rooms", "expected a list of design documents (and defaults a mapping)")
        problems = []
        for index, room in enumerate(rooms):
            if not isinstance(room, dict):
                raise FileFormatError(folder, f"rooms[{index}]", "expected a design document")
            merged = {**defaults, **room}
            for key, value in defaults.items():
                if isinstance(value, dict) and isinstance(room.get(key), dict):
                    merged[key] = {**value, **room[key]}
            merged.setdefault("name", f"room {index + 1}")
            try:
                problems.append(design_problem(merged, folder))
            except FileFormatError as error:
                where = f"rooms[{index}]" + (f".{error.where}" if error.where else "")
                raise FileFormatError(folder, where, error.message) from None
    else:
        problems = [load_design_problem(path)]
    names = [problem.name for problem in problems]
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise FileFormatError(str(path), "name", f"two rooms are called {repeated[0]!r}; names must differ")
    return problems


def load_design_problem(path: str | Path) -> DesignProblem:
    """Read a design file (``.yaml``, ``.yml`` or ``.json``), or an embedded one by name
    (:data:`EMBEDDED_DESIGNS`).

    Raises
    ------
    FileFormatError
        As :func:`design_problem`, or an unreadable file.
    InputError
        Neither a file nor an embedded design's name.
    """
    name = str(path)
    if name in EMBEDDED_DESIGNS:
        text = resources.files("optiloc").joinpath(f"data/{EMBEDDED_DESIGNS[name]}").read_text(encoding="utf-8")
        return design_problem(parse_document(Path(name), text, "yaml"), name)
    file_path = Path(path)
    if not file_path.exists():
        raise InputError(f"no design file {name}; expected a path or one of {', '.join(EMBEDDED_DESIGNS)}")
    kind = "json" if file_path.suffix.lower() == ".json" else "yaml"
    return design_problem(parse_document(file_path, read_text(file_path), kind), file_path)
