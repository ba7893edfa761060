"""``CameraModel``: a camera receiver's geometry, projection and files.

A camera file (YAML or JSON) names its projection model and gives that model's parameters::

    model: thin-lens            # or linear, opencv, fisheye
    width_px: 1920
    height_px: 1080
    pixel_pitch_m: 1.55e-6
    principal_point_px: [959.5, 539.5]   # thin-lens, linear (default: the image centre)
    focal_length_m: 2.92e-3              # thin-lens
    k: 1.0                               # thin-lens scale (calibrated)
    # k_rad_per_m: 3.0e3                 # linear
    # camera_matrix: [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]   # opencv, fisheye [px]
    # distortion: [k1, k2, p1, p2, k3]                       # opencv: 4, 5, 8 or 12; fisheye: 4
    fov_deg: 150                         # optional: full angle; default what the image holds
    min_polar_deg: 0
    row_rate_hz: 32400                   # optional, rolling shutter: rows read out per second
    readout: rows                        # rows (top to bottom) or columns (left to right)
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from numpy.typing import ArrayLike, NDArray
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from optiloc._files import parse_document, read_text, write_text
from optiloc._validate import MAX_SIDE_PX
from optiloc.camera import projection
from optiloc.errors import FieldError, FileFormatError, InputError
from optiloc.geometry import unit_vectors

__all__ = ["MODELS", "CameraModel", "Projection", "camera_from_document", "load_camera", "save_camera"]

ModelName = Literal["thin-lens", "linear", "opencv", "fisheye"]
MODELS: tuple[str, ...] = ("thin-lens", "linear", "opencv", "fisheye")
_PINHOLE_LIMIT_RAD = math.radians(89.9)
"""Largest polar angle of the models that project through ``tan`` (thin-lens, opencv)."""

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Projection:
    """Directions projected to pixels.

    Attributes
    ----------
    pixels : ndarray, shape (..., 2)
        ``(u, v)`` [px]; NaN where :attr:`visible` is ``False``.
    in_fov, in_image : ndarray of bool, shape (...)
        Inside the field of view; landing on the sensor.
    """

    pixels: FloatArray
    in_fov: NDArray[np.bool_]
    in_image: NDArray[np.bool_]

    @property
    def visible(self) -> NDArray[np.bool_]:
        """Inside the field of view and on the sensor."""
        return np.asarray(self.in_fov & self.in_image)


@dataclass(frozen=True)
class CameraModel:
    """A camera receiver: sensor, projection model, field of view, readout.

    Construct directly or with :func:`load_camera`; every field is validated (:class:`InputError`).
    Angles are radians inside; files and the constructor helpers take degrees where named ``*_deg``.
    """

    model: str
    width_px: int
    height_px: int
    pixel_pitch_m: float | None = None
    principal_point_px: Sequence[float] | None = None
    focal_length_m: float | None = None
    k: float | None = None
    k_rad_per_m: float | None = None
    camera_matrix: Sequence[Sequence[float]] | NDArray[np.float64] | None = None
    distortion: Sequence[float] | NDArray[np.float64] = ()
    image_inverted: bool | None = None
    fov_deg: float | None = None
    min_polar_deg: float = 0.0
    row_rate_hz: float | None = None
    readout: str = "rows"
    _cache: dict[str, Any] = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # frozen: normalise the fields in place once (tuples of floats, so cameras compare and hash by value)
        if self.camera_matrix is not None:
            matrix = _numbers(self.camera_matrix, "camera_matrix", (3, 3))
            object.__setattr__(self, "camera_matrix", tuple(tuple(float(v) for v in row) for row in matrix))
        if self.principal_point_px is not None:
            point = _numbers(self.principal_point_px, "principal_point_px", (2,))
            object.__setattr__(self, "principal_point_px", (float(point[0]), float(point[1])))
        object.__setattr__(self, "distortion", tuple(float(v) for v in _numbers(self.distortion, "distortion", None)))
        for name in ("pixel_pitch_m", "min_polar_deg", "focal_length_m", "k", "k_rad_per_m", "fov_deg", "row_rate_hz"):
            value = getattr(self, name)
            if value is not None or name == "min_polar_deg":  # never None
                object.__setattr__(self, name, float(_numbers(value, name, ())))
        for name in ("width_px", "height_px"):
            value = float(_numbers(getattr(self, name), name, ()))
            if not (math.isfinite(value) and value.is_integer()):
                raise FieldError(name, f"expected a positive integer, got {getattr(self, name)!r}", "camera")
            object.__setattr__(self, name, int(value))
        _check_fields(self)

    # ------------------------------------------------------------------------------ parameters

    @property
    def _pitch_m(self) -> float:
        """The pixel pitch [m] of a metric model (thin-lens, linear: always given)."""
        assert self.pixel_pitch_m is not None  # _check_fields requires it of these models
        return self.pixel_pitch_m

    @property
    def principal_point(self) -> tuple[float, float]:
        """``(c_u, c_v)`` [px]: from the camera matrix for opencv/fisheye, else the given one or the
        image centre."""
        if self.camera_matrix is not None:
            matrix = self.matrix
            return float(matrix[0, 2]), float(matrix[1, 2])
        if self.principal_point_px is not None:
            u, v = np.asarray(self.principal_point_px, dtype=np.float64)
            return float(u), float(v)
        return (self.width_px - 1) / 2.0, (self.height_px - 1) / 2.0

    @property
    def _thin_lens_k(self) -> float:
        """The thin lens's scale ``k`` of paper 000 eq. (2), 1 when not calibrated."""
        return self.k if self.k is not None else 1.0

    @property
    def inverted(self) -> bool:
        """Whether the image is point-reflected about the principal point (paper 001's ``-180 deg``);
        default ``True`` for ``linear``, ``False`` otherwise."""
        return self.model == "linear" if self.image_inverted is None else bool(self.image_inverted)

    @property
    def matrix(self) -> FloatArray:
        """The 3x3 camera matrix [px] (opencv, fisheye)."""
        if self.camera_matrix is None:
            raise InputError(f"camera: the {self.model} model has no camera matrix")
        return np.array(self.camera_matrix, dtype=np.float64)

    @property
    def distortion_coefficients(self) -> tuple[float, ...]:
        """The distortion coefficients, as a tuple."""
        return tuple(float(v) for v in np.ravel(self.distortion))

    def _focal_px(self) -> tuple[float, float]:
        """``(f_x, f_y)`` [px] from the camera matrix (opencv, fisheye)."""
        matrix = self.matrix
        return float(matrix[0, 0]), float(matrix[1, 1])

    @property
    def model_limit_rad(self) -> float:
        """Largest polar angle the projection model itself can represent [rad]: 89.9 deg through a
        pinhole (thin-lens, opencv), 180 deg otherwise, and never beyond the first fold of the
        distortion (where the image radius stops growing with the polar angle, a strong negative
        distortion: past it two directions share a pixel)."""
        if "fold" not in self._cache:
            self._cache["fold"] = self._fold_rad(self._formula_limit_rad)
        return float(self._cache["fold"])

    @property
    def _formula_limit_rad(self) -> float:
        """Where the projection formula itself ends: ``tan`` through a pinhole, else the backward axis."""
        return _PINHOLE_LIMIT_RAD if self.model in ("thin-lens", "opencv") else math.pi

    def _fold_rad(self, nominal: float) -> float:
        """First polar angle (scanned every 0.01 deg along 16 azimuths) past which the distance from the
        principal point decreases, or ``nominal``."""
        if not self.distortion_coefficients:
            return nominal
        theta = np.linspace(0.0, nominal, int(math.degrees(nominal) * 100) + 1)
        azimuth = np.linspace(0.0, 2 * math.pi, 16, endpoint=False)
        s, c = np.sin(theta)[:, None], np.cos(theta)[:, None]
        u = np.stack([s * np.cos(azimuth), s * np.sin(azimuth), np.broadcast_to(c, (len(theta), len(azimuth)))], -1)
        with np.errstate(invalid="ignore", over="ignore"):
            pixels = self.model_pixels(u[1:])  # the axis itself (theta = 0) has no azimuth to scan
            radius = np.hypot(pixels[..., 0] - self.principal_point[0], pixels[..., 1] - self.principal_point[1])
            # prepend 0: the first ring must lie off the centre; ~(> 0) also flags NaN (the formula gave up)
            bad = ~(np.diff(radius, axis=0, prepend=0.0) > 0.0)
        rows = np.flatnonzero(bad.any(axis=1))
        return nominal if len(rows) == 0 else float(theta[rows[0]])

    @property
    def max_polar_rad(self) -> float:
        """Half the field of view [rad]: ``fov_deg / 2`` if given, else the largest polar angle that
        still lands on the sensor (the farthest image corner), within the model's limit."""
        if self.fov_deg is not None:
            return min(math.radians(self.fov_deg) / 2.0, self.model_limit_rad)
        if "max_polar" not in self._cache:
            # the outer edges of the corner pixels, half a pixel beyond their centres
            corners = np.array(
                [[-0.5, -0.5], [self.width_px - 0.5, -0.5], [-0.5, self.height_px - 0.5],
                 [self.width_px - 0.5, self.height_px - 0.5]]
            )  # fmt: skip
            _, polar = _angles(self._unproject_unchecked(corners))
            polar = polar[np.isfinite(polar)]  # a corner beyond the model's limit: the limit binds
            reach = float(polar.max()) if len(polar) == 4 else self.model_limit_rad
            self._cache["max_polar"] = min(reach, self.model_limit_rad)
        return float(self._cache["max_polar"])

    @property
    def min_polar_rad(self) -> float:
        """Smallest usable polar angle [rad] (paper 001: 3 deg)."""
        return math.radians(self.min_polar_deg)

    # ------------------------------------------------------------------------------ projection

    def project(self, directions: ArrayLike) -> Projection:
        """Pixels ``(..., 2)`` of body-frame directions ``(..., 3)`` (any non-zero length).

        Directions outside the field of view (or beyond what the model represents) get NaN pixels and
        ``in_fov = False``; those landing off the sensor keep their pixels with ``in_image = False``.

        See Also
        --------
        optiloc.camera.projection.thin_lens_project : ``thin-lens``, paper 000 eqs. (1)-(2).
        optiloc.camera.projection.linear_microlens_project : ``linear``, paper 001 eqs. (2)-(3).
        optiloc.camera.projection.distort : ``opencv``, Brown-Conrady distortion.
        optiloc.camera.projection.fisheye_theta_d : ``fisheye``, Kannala-Brandt polynomial.
        """
        u = unit_vectors(directions)
        _, polar = _angles(u)
        # 1e-12 rad of slack: a beacon exactly on the edge of the field of view stays in it after rounding
        in_fov = (polar <= self.max_polar_rad + 1e-12) & (polar >= self.min_polar_rad - 1e-12)
        pixels = self.model_pixels(np.where(in_fov[..., None], u, np.nan))
        return Projection(pixels, np.asarray(in_fov), self.in_image(pixels))

    def model_pixels(self, directions: FloatArray) -> FloatArray:
        """The projection formula itself for unit directions ``(..., 3)``, with no field-of-view test
        (NaN only where the model cannot represent a direction, such as behind a pinhole)."""
        u = directions
        azimuth, polar = _angles(u)
        cu, cv = self.principal_point
        with np.errstate(invalid="ignore", divide="ignore"):
            if self.model == "opencv":
                # NaN z past the pinhole's limit: u/z would otherwise project backward rays in front
                z = np.where(polar <= self._formula_limit_rad, u[..., 2], np.nan)
                xd, yd = projection.distort(u[..., 0] / z, u[..., 1] / z, self.distortion_coefficients)
                fx, fy = self._focal_px()
                return np.stack([fx * xd + cu, fy * yd + cv], axis=-1)
            theta = np.where(polar <= self._formula_limit_rad, polar, np.nan)
            if self.model == "fisheye":
                radial = projection.fisheye_theta_d(theta, self.distortion_coefficients)
                fx, fy = self._focal_px()
                du, dv = fx * radial * np.cos(azimuth), fy * radial * np.sin(azimuth)
                return np.stack([du + cu, dv + cv], axis=-1)
            if self.model == "thin-lens":
                x_m, y_m = projection.thin_lens_project(
                    azimuth, theta, self.focal_length_m or 0.0, self._thin_lens_k, inverted=self.inverted
                )
            else:
                x_m, y_m = projection.linear_microlens_project(
                    azimuth, theta, self.k_rad_per_m or 0.0, inverted=self.inverted
                )
            return np.stack([x_m / self._pitch_m + cu, y_m / self._pitch_m + cv], axis=-1)

    def in_image(self, pixels: ArrayLike) -> NDArray[np.bool_]:
        """``True`` for pixels ``(..., 2)`` on the sensor (pixel edges included); ``False`` for NaN."""
        p = np.asarray(pixels, dtype=np.float64)
        with np.errstate(invalid="ignore"):
            inside = (p[..., 0] >= -0.5) & (p[..., 0] <= self.width_px - 0.5)
            inside &= (p[..., 1] >= -0.5) & (p[..., 1] <= self.height_px - 0.5)
        return np.asarray(inside)

    def unproject(self, pixels: ArrayLike) -> FloatArray:
        """Unit body-frame directions ``(..., 3)`` of pixels ``(..., 2)``.

        Raises
        ------
        InputError
            For NaN pixels, pixels off the sensor, or (opencv) where the distortion cannot be
            inverted.

        See Also
        --------
        optiloc.camera.projection.thin_lens_unproject : ``thin-lens``, paper 000 eqs. (1)-(2).
        optiloc.camera.projection.linear_microlens_unproject : ``linear``, paper 001 eqs. (2)-(3).
        optiloc.camera.projection.undistort : ``opencv``, the Brown-Conrady distortion inverted.
        optiloc.camera.projection.fisheye_theta : ``fisheye``, the Kannala-Brandt polynomial inverted.
        """
        p = np.asarray(pixels, dtype=np.float64)
        if p.ndim == 0 or p.shape[-1] != 2:
            raise InputError(f"pixels: expected shape (..., 2), got {p.shape}")
        if not np.all(np.isfinite(p)):
            raise InputError("pixels: NaN or infinite coordinates")
        if not np.all(self.in_image(p)):
            off = int(np.count_nonzero(~self.in_image(p)))
            raise InputError(f"pixels: {off} off the {self.width_px} x {self.height_px} sensor")
        directions = self._unproject_unchecked(p)
        if not np.all(np.isfinite(directions)):
            raise InputError("pixels: the distortion model cannot be inverted there")
        return directions

    def _unproject_unchecked(self, p: FloatArray) -> FloatArray:
        """Directions of pixels; NaN where the model has no direction on its valid branch (beyond its
        limit or a fold of the distortion)."""
        cu, cv = self.principal_point
        du, dv = p[..., 0] - cu, p[..., 1] - cv
        limit = self.model_limit_rad + 1e-9  # a corner pixel exactly at the limit must still unproject
        if self.model == "opencv":
            fx, fy = self._focal_px()
            x, y = projection.undistort(du / fx, dv / fy, self.distortion_coefficients)  # NaN where not invertible
            beyond = ~(np.arctan(np.hypot(x, y)) <= limit)  # ~(<=): NaN counts as beyond
            x, y = np.where(beyond, np.nan, x), np.where(beyond, np.nan, y)
            return np.stack([x, y, np.ones_like(x)], axis=-1) / np.sqrt(x * x + y * y + 1.0)[..., None]
        if self.model == "fisheye":
            fx, fy = self._focal_px()
            nx, ny = du / fx, dv / fy
            theta = projection.fisheye_theta(np.hypot(nx, ny), self.distortion_coefficients)
            azimuth = np.arctan2(ny, nx)
        elif self.model == "thin-lens":
            azimuth, theta = projection.thin_lens_unproject(
                du * self._pitch_m, dv * self._pitch_m, self.focal_length_m or 0.0, self._thin_lens_k,
                inverted=self.inverted,
            )  # fmt: skip
        else:
            azimuth, theta = projection.linear_microlens_unproject(
                du * self._pitch_m, dv * self._pitch_m, self.k_rad_per_m or 0.0, inverted=self.inverted
            )
        # roots past the limit (beyond a fold, or a pinhole's 89.9 deg) are not this pixel's direction
        theta = np.where(theta <= limit, theta, np.nan)
        sin_theta = np.sin(theta)
        return np.stack([sin_theta * np.cos(azimuth), sin_theta * np.sin(azimuth), np.cos(theta)], axis=-1)

    # ------------------------------------------------------------------------------ rolling shutter

    def row_times_s(self, rows: ArrayLike) -> FloatArray:
        """Readout time of image rows (``readout: rows``) or columns (``columns``) after the first [s]."""
        if self.row_rate_hz is None:
            raise InputError("camera: no row_rate_hz, so no rolling-shutter timing")
        return np.asarray(np.asarray(rows, dtype=np.float64) / self.row_rate_hz)

    def readout_times_s(self, pixels_px: ArrayLike) -> FloatArray:
        """Readout time of pixels ``(..., 2)`` (``u, v``) after the first line [s]: their row's, or
        their column's for ``readout: columns`` (:meth:`row_times_s`)."""
        pixels = np.asarray(pixels_px, dtype=np.float64)
        return self.row_times_s(pixels[..., 1] if self.readout == "rows" else pixels[..., 0])

    def scaled_to(self, width_px: int, height_px: int) -> CameraModel:
        """This camera for an image ``width_px`` x ``height_px`` that is its sensor scaled by a whole
        factor (a phone's downscaled output, or an upscaled one): focal lengths, principal point,
        pixel pitch and row rate scaled, the distortion (in normalised coordinates) kept.

        Raises
        ------
        InputError
            Any other size: another aspect ratio, or a scale that is neither a whole number nor one
            over a whole number.
        """
        scale = width_px / self.width_px
        whole = max(scale, 1.0 / scale)
        if height_px * self.width_px != width_px * self.height_px or abs(whole - round(whole)) > 1e-9:
            raise InputError(
                f"the image is {width_px}x{height_px} pixels but the camera is {self.width_px}x{self.height_px}: "
                "not the camera's sensor scaled by a whole factor"
            )
        changes: dict[str, Any] = {"width_px": width_px, "height_px": height_px}

        def centre(value: float) -> float:  # pixel centres at integers: edges at -0.5 scale
            return (value + 0.5) * scale - 0.5

        if self.camera_matrix is not None:
            (fx, skew, cx), (_, fy, cy), _ = self.camera_matrix
            changes["camera_matrix"] = [[fx * scale, skew * scale, centre(cx)], [0.0, fy * scale, centre(cy)],
                                        [0.0, 0.0, 1.0]]  # fmt: skip
        if self.principal_point_px is not None:
            changes["principal_point_px"] = (centre(self.principal_point_px[0]), centre(self.principal_point_px[1]))
        if self.pixel_pitch_m is not None:
            changes["pixel_pitch_m"] = self.pixel_pitch_m / scale
        if self.row_rate_hz is not None:  # the same readout time over fewer (or more) lines
            changes["row_rate_hz"] = self.row_rate_hz * scale
        return self.with_changes(**changes)

    def with_changes(self, **changes: Any) -> CameraModel:
        """A copy with some fields changed (validated)."""
        return replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        """The fields that define the camera (JSON/YAML-ready; ``None`` fields left out)."""
        document = {key: value for key, value in asdict(self).items() if not key.startswith("_")}
        document = {key: value for key, value in document.items() if value is not None and value != ()}
        for key in ("principal_point_px", "distortion"):
            if key in document:
                document[key] = list(document[key])
        if "camera_matrix" in document:
            document["camera_matrix"] = [list(row) for row in document["camera_matrix"]]
        return document


def _angles(u: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Azimuth and polar angle of unit vectors (NaN stays NaN)."""
    rho = np.hypot(u[..., 0], u[..., 1])
    return np.arctan2(u[..., 1], u[..., 0]), np.arctan2(rho, u[..., 2])


def _numbers(value: Any, name: str, shape: tuple[int, ...] | None) -> NDArray[np.float64]:
    """``value`` as floats of ``shape`` (any 1-D length for ``None``), or :class:`InputError` naming it."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        array = None
    if array is None or (array.shape != shape if shape is not None else array.ndim > 1):
        expected = {(): "a number", (2,): "two numbers", (3, 3): "a 3x3 matrix"}.get(shape or (0,), "a list of numbers")
        raise FieldError(name, f"expected {expected}, got {value!r}", "camera")
    return array


_USED_BY = {
    "focal_length_m": ("thin-lens",),
    "k": ("thin-lens",),
    "k_rad_per_m": ("linear",),
    "camera_matrix": ("opencv", "fisheye"),
    "principal_point_px": ("thin-lens", "linear"),  # opencv and fisheye take it from camera_matrix
    "image_inverted": ("thin-lens", "linear"),
}


_SHORTEST_FOCAL_PX = 1.0
_LARGEST_FOCAL_PX = 1e7
"""Focal lengths outside these [px] are typing errors, not lenses (and overflow the projections)."""


def _check_principal_point(camera: Any, point: Sequence[float], field: str) -> None:
    """The principal point within the image grown by its own size on every side, or a FieldError."""
    u, v = point
    width, height = camera.width_px, camera.height_px
    if not (-width <= u <= 2 * width and -height <= v <= 2 * height):
        raise FieldError(
            field, f"principal point ({u:g}, {v:g}) px lies far outside the {width} x {height} image", "camera"
        )


LARGEST_DISTORTION = 1e6
"""Largest magnitude of a distortion coefficient (calibrated lenses stay below about 10^3; beyond,
the projection's polynomials overflow)."""


def _check_fields(camera: CameraModel) -> None:
    """:class:`FieldError` naming the first of a camera's fields that is wrong."""
    if camera.model not in MODELS:
        raise FieldError(
            "model", f"unknown projection model {camera.model!r}; expected one of {', '.join(MODELS)}", "camera"
        )
    for name in ("width_px", "height_px"):
        value = getattr(camera, name)
        if int(value) != value or value < 1:
            raise FieldError(name, f"expected a positive integer, got {value!r}", "camera")
    if camera.pixel_pitch_m is None:
        if camera.model in ("thin-lens", "linear"):
            raise FieldError("pixel_pitch_m", f"required by the {camera.model} model (it works in metres)", "camera")
    elif not (math.isfinite(camera.pixel_pitch_m) and camera.pixel_pitch_m > 0):
        raise FieldError("pixel_pitch_m", f"expected a positive length [m], got {camera.pixel_pitch_m!r}", "camera")
    needs = {
        "thin-lens": ("focal_length_m",),
        "linear": ("k_rad_per_m",),
        "opencv": ("camera_matrix",),
        "fisheye": ("camera_matrix",),
    }[camera.model]
    for name in needs:
        if getattr(camera, name) is None:
            raise FieldError(name, f"required by the {camera.model} model", "camera")
    for name, models in _USED_BY.items():
        if getattr(camera, name) is not None and camera.model not in models:
            hint = " (it takes the principal point from camera_matrix)" if name == "principal_point_px" else ""
            raise FieldError(
                name, f"not a parameter of the {camera.model} model{hint}; used by {', '.join(models)}", "camera"
            )
    if camera.principal_point_px is not None and not all(math.isfinite(v) for v in camera.principal_point_px):
        raise FieldError(
            "principal_point_px", f"expected two finite pixel coordinates, got {camera.principal_point_px}", "camera"
        )
    if camera.principal_point_px is not None:
        _check_principal_point(camera, camera.principal_point_px, "principal_point_px")
    for name in ("focal_length_m", "k", "k_rad_per_m", "row_rate_hz"):
        value = getattr(camera, name)
        if value is not None and not (math.isfinite(value) and value > 0):
            raise FieldError(name, f"expected a positive number, got {value!r}", "camera")
    if camera.model in ("opencv", "fisheye"):
        matrix = np.asarray(camera.camera_matrix, dtype=np.float64)
        if matrix.shape != (3, 3) or not np.all(np.isfinite(matrix)) or matrix[0, 0] <= 0 or matrix[1, 1] <= 0:
            raise FieldError(
                "camera_matrix", "expected a 3x3 matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0", "camera"
            )
        if not all(_SHORTEST_FOCAL_PX <= f <= _LARGEST_FOCAL_PX for f in (matrix[0, 0], matrix[1, 1])):
            raise FieldError(
                "camera_matrix",
                f"focal lengths fx, fy must be in [{_SHORTEST_FOCAL_PX:g}, {_LARGEST_FOCAL_PX:g}] px, "
                f"got {matrix[0, 0]:g}, {matrix[1, 1]:g}",
                "camera",
            )
        _check_principal_point(camera, (float(matrix[0, 2]), float(matrix[1, 2])), "camera_matrix")
        allowed = (4, 5, 8, 12) if camera.model == "opencv" else (4,)
        given = len(camera.distortion_coefficients)
        if given and given not in allowed:
            counts = " or ".join(map(str, allowed))
            raise FieldError(
                "distortion", f"the {camera.model} model takes {counts} coefficients, not {given}", "camera"
            )
    elif camera.distortion_coefficients:
        raise FieldError("distortion", f"the {camera.model} model has none", "camera")
    if not all(math.isfinite(v) and abs(v) <= LARGEST_DISTORTION for v in camera.distortion_coefficients):
        raise FieldError("distortion", f"coefficients must be finite, within +-{LARGEST_DISTORTION:g}", "camera")
    if camera.fov_deg is not None and not (math.isfinite(camera.fov_deg) and 0 < camera.fov_deg <= 360):
        raise FieldError("fov_deg", f"expected a full angle in (0, 360] deg, got {camera.fov_deg!r}", "camera")
    if not (math.isfinite(camera.min_polar_deg) and camera.min_polar_deg >= 0):
        raise FieldError("min_polar_deg", f"expected >= 0 deg, got {camera.min_polar_deg!r}", "camera")
    if camera.fov_deg is not None and camera.min_polar_deg >= camera.fov_deg / 2:
        raise FieldError("min_polar_deg", "must be below half the fov_deg", "camera")
    if camera.readout not in ("rows", "columns"):
        raise FieldError("readout", f"expected 'rows' or 'columns', got {camera.readout!r}", "camera")


class _CameraFile(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    model: ModelName
    width_px: int = Field(gt=0, le=MAX_SIDE_PX)
    height_px: int = Field(gt=0, le=MAX_SIDE_PX)
    pixel_pitch_m: float | None = Field(default=None, gt=0)
    principal_point_px: tuple[float, float] | None = None
    focal_length_m: float | None = Field(default=None, gt=0)
    k: float | None = Field(default=None, gt=0)
    k_rad_per_m: float | None = Field(default=None, gt=0)
    camera_matrix: tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]] | None = (
        None
    )
    distortion: tuple[float, ...] = ()
    image_inverted: bool | None = None
    fov_deg: float | None = Field(default=None, gt=0, le=360)
    min_polar_deg: float = Field(default=0.0, ge=0)
    row_rate_hz: float | None = Field(default=None, gt=0)
    readout: Literal["rows", "columns"] = "rows"

    @field_validator("distortion", mode="before")
    @classmethod
    def _sequence(cls, value: Any) -> Any:
        return tuple(value) if isinstance(value, list) else value


def load_camera(path: str | Path) -> CameraModel:
    """Read a camera from YAML (``.yaml``, ``.yml``) or JSON (``.json``): optiloc's camera file, an
    OpenCV ``FileStorage`` (also ``.xml``) or a ROS ``camera_info`` (:mod:`optiloc.camera.formats`).

    Raises
    ------
    FileFormatError
        Naming the file and the field (missing, of the wrong type, or inconsistent with the model).
    """
    from optiloc.camera import formats

    file_path = Path(path)
    suffix = file_path.suffix.lower()
    if suffix not in (".json", ".yaml", ".yml", ".xml"):
        raise FileFormatError(file_path, "", "unknown camera file type; expected .yaml, .yml, .json or .xml")
    text = read_text(file_path)
    if suffix == ".xml" or formats.is_opencv_storage(text):
        return formats.load_opencv_camera(file_path)
    document = parse_document(file_path, text, "json" if suffix == ".json" else "yaml")
    if formats.is_ros_camera_info(document):
        return formats.ros_camera(document, file_path)
    return camera_from_document(document, file_path)


def camera_from_document(document: Any, path: str | Path, where: str = "") -> CameraModel:
    """A camera from a parsed mapping of camera fields (a camera file, or a scene's ``camera``).

    Raises
    ------
    FileFormatError
        Naming ``path`` and the field, prefixed with ``where`` (``camera.width_px``).
    """
    prefix = f"{where}." if where else ""
    if not isinstance(document, dict):
        raise FileFormatError(path, where, "expected a mapping of camera fields")
    try:
        parsed = _CameraFile.model_validate(document)
    except ValidationError as error:
        first = error.errors()[0]
        raise FileFormatError(path, prefix + ".".join(str(part) for part in first["loc"]), first["msg"]) from None
    try:
        return CameraModel(**parsed.model_dump())
    except FieldError as error:
        raise FileFormatError(path, prefix + error.field, error.message) from None


def save_camera(camera: CameraModel, path: str | Path) -> Path:
    """Write a camera as YAML or JSON (by suffix); returns the path."""
    file_path = Path(path)
    document = camera.as_dict()
    if file_path.suffix.lower() == ".json":
        return write_text(file_path, json.dumps(document, indent=2) + "\n")
    if file_path.suffix.lower() not in (".yaml", ".yml"):
        raise FileFormatError(file_path, "", "unknown camera file type; expected .yaml, .yml or .json")
    return write_text(file_path, yaml.safe_dump(document, sort_keys=False))
