"""The received-signal-strength model: what each LED's reading should be at a receiver pose.

A reading is the LED's tone amplitude (or DC level) at a photodiode, in any linear unit. Paper 002
eq. (2) for a Lambertian LED facing down, generalised to a detector of order ``k`` (a bare
photodiode ``k = 1``; a lens or a tube narrows it):

``RSS_i = G_i (m_i + 1) / (2 pi d_i^2) cos^{m_i}(psi_i) cos^k(phi_i)``

``G_i`` the LED's gain (its power times the receiver's area, responsivity and electronics, in the
reading's unit times m^2), ``m_i`` its Lambertian order, ``psi_i`` the emission angle, ``phi_i``
the angle of incidence on the receiver's normal. Each reading's noise is
``sigma_i = sqrt(absolute^2 + (relative RSS_i)^2)`` (a floor and a share of the reading).

An :class:`RssModel` holds the parameters per LED id; ``gains`` may be left out, and then one
common scale, unknown, is estimated with the position (the readings' unit is arbitrary). Files are
YAML (:func:`load_model`, :func:`save_model`)::

    detector_order: 1.0
    half_fov_deg: 90.0
    relative_sigma: 0.01
    absolute_sigma: 0.0
    saturation: null
    leds:
      - {id: L1, gain: 2.5, order: 1.0}
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import ArrayLike, NDArray
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from optiloc._files import field_path, parse_document, read_text, write_text
from optiloc.errors import FileFormatError, InputError

__all__ = [
    "RssModel",
    "load_model",
    "log_cosines",
    "log_unit_prediction",
    "model_document",
    "rss_crb",
    "rss_log_gradient",
    "rss_prediction",
    "save_model",
    "tilted_normals",
]

FloatArray = NDArray[np.float64]
_DOWN = np.array([0.0, 0.0, -1.0])
_TINY_COSINE = 1e-9
"""Cosines below this are light from behind: no reading (and no finite logarithm)."""


@dataclass(frozen=True)
class RssModel:
    """Parameters of the RSS model (module notes) per LED id.

    Attributes
    ----------
    gains : mapping of str to float, or None
        ``G_i`` per LED id [reading unit x m^2]; ``None``: one common scale, unknown.
    orders : mapping of str to float
        Lambertian order ``m_i`` per LED id; ids not listed have ``default_order``.
    default_order : float
        ``m`` of LEDs not in ``orders`` (1: a 60 deg semi-angle, paper 002).
    detector_order : float
        ``k``, the receiver's own order (1: a bare photodiode, cosine response).
    half_fov_rad : float
        Largest angle of incidence received [rad].
    relative_sigma, absolute_sigma : float
        Noise of a reading: a share of it and a floor [reading unit].
    saturation : float or None
        Readings at or above this are clipped by the front end and not used [reading unit].
    gain_sigmas, order_sigmas : mapping of str to float
        Standard errors of a calibration's gains and orders (informative; empty if not calibrated).
    detector_order_sigma : float
        Standard error of a calibrated ``k`` (NaN if not calibrated).
    """

    gains: Mapping[str, float] | None = None
    orders: Mapping[str, float] = field(default_factory=dict)
    default_order: float = 1.0
    detector_order: float = 1.0
    half_fov_rad: float = math.pi / 2
    relative_sigma: float = 0.01
    absolute_sigma: float = 0.0
    saturation: float | None = None
    gain_sigmas: Mapping[str, float] = field(default_factory=dict)
    order_sigmas: Mapping[str, float] = field(default_factory=dict)
    detector_order_sigma: float = math.nan

    def __post_init__(self) -> None:
        for name, value in (*(self.gains or {}).items(),):
            if not (math.isfinite(value) and value > 0.0):
                raise InputError(f"RSS model: gain of LED {name!r} must be > 0, got {value!r}")
        for name, value in (*self.orders.items(), ("default", self.default_order), ("detector", self.detector_order)):
            if not (math.isfinite(value) and 0.0 <= value <= 100.0):
                raise InputError(f"RSS model: {name} order must be in [0, 100], got {value!r}")
        if not (math.isfinite(self.half_fov_rad) and 0.0 < self.half_fov_rad <= math.pi / 2):
            raise InputError(f"RSS model: half field of view must be in (0, 90] deg, got {self.half_fov_rad!r} rad")
        if not (math.isfinite(self.relative_sigma) and self.relative_sigma >= 0.0):
            raise InputError(f"RSS model: relative_sigma must be >= 0, got {self.relative_sigma!r}")
        if not (math.isfinite(self.absolute_sigma) and self.absolute_sigma >= 0.0):
            raise InputError(f"RSS model: absolute_sigma must be >= 0, got {self.absolute_sigma!r}")
        if self.relative_sigma == 0.0 and self.absolute_sigma == 0.0:
            raise InputError("RSS model: relative_sigma and absolute_sigma cannot both be 0 (no noise model)")
        if self.saturation is not None and not (math.isfinite(self.saturation) and self.saturation > 0.0):
            raise InputError(f"RSS model: saturation must be > 0, got {self.saturation!r}")

    def parameters(self, ids: Sequence[str]) -> tuple[FloatArray | None, FloatArray]:
        """Gains ``(n,)`` (``None`` if unknown) and orders ``(n,)`` of the LEDs ``ids``.

        Raises
        ------
        InputError
            An LED without a gain in a model that has gains.
        """
        orders = np.array([self.orders.get(i, self.default_order) for i in ids], dtype=np.float64)
        if self.gains is None:
            return None, orders
        missing = [i for i in ids if i not in self.gains]
        if missing:
            raise InputError(f"RSS model has no gain for LED {', '.join(map(repr, missing))}")
        return np.array([self.gains[i] for i in ids], dtype=np.float64), orders

    def sigma(self, rss: ArrayLike) -> FloatArray:
        """Each reading's standard deviation [reading unit] under the model's noise."""
        values = np.asarray(rss, dtype=np.float64)
        return np.asarray(np.hypot(self.absolute_sigma, self.relative_sigma * values))


def tilted_normals(tilt: ArrayLike) -> FloatArray:
    """Receiver normals ``(..., 3)`` from tilts ``(..., 2)``: ``(a, b, 1) / |(a, b, 1)|`` (``a``, ``b``
    the normal's slopes along x and y; ``(0, 0)`` level)."""
    t = np.asarray(tilt, dtype=np.float64)
    w = np.concatenate([t, np.ones((*t.shape[:-1], 1))], axis=-1)
    return np.asarray(w / np.linalg.norm(w, axis=-1, keepdims=True))


def _geometry(
    leds_m: FloatArray, positions_m: FloatArray, normals: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Distances ``(..., n)``, unit vectors LED -> receiver ``(..., n, 3)``, emission and incidence
    cosines ``(..., n)``."""
    offset = positions_m[..., None, :] - leds_m
    distance = np.linalg.norm(offset, axis=-1)
    unit = offset / distance[..., None]
    emission = unit @ _DOWN
    incidence = -np.einsum("...nk,...k->...n", unit, normals)
    return distance, unit, emission, incidence


def rss_prediction(
    leds_m: ArrayLike,
    positions_m: ArrayLike,
    gains: ArrayLike,
    orders: ArrayLike,
    *,
    detector_order: float = 1.0,
    normals: ArrayLike = (0.0, 0.0, 1.0),
    half_fov_rad: float = math.pi / 2,
) -> FloatArray:
    """Predicted readings ``(..., n)`` of ``n`` LEDs ``(n, 3)`` [m] at receivers ``(..., 3)`` [m].

    Parameters
    ----------
    leds_m : array_like, shape (n, 3)
        LED positions (facing down) [m].
    positions_m : array_like, shape (..., 3)
        Receiver positions [m].
    gains, orders : array_like, shape (n,)
        ``G_i`` [reading unit x m^2] and ``m_i``.
    detector_order : float
        The receiver's order ``k``.
    normals : array_like, shape (..., 3)
        Receiver normals (unit; default level, facing up).
    half_fov_rad : float
        Largest angle of incidence received [rad]; 0 beyond it.

    Returns
    -------
    ndarray, shape (..., n)
        ``G_i (m_i + 1) / (2 pi d^2) cos^m_i(psi) cos^k(phi)``; 0 for light from behind or outside
        the field of view.

    Notes
    -----
    Paper 002 [1]_ eq. (2) with the receiver's cosine raised to a detector order ``k`` (the
    generalised Lambertian source of Kahn and Barry [2]_ at both ends); ``k = 1`` is
    :func:`optiloc.channel.lambertian_gain` times ``G_i``.

    References
    ----------
    .. [1] X. Zhao and J. Lin, "An algorithm for indoor photo diode-based visible light positioning" (venue,
       year and DOI not verified).
    .. [2] J. M. Kahn and J. R. Barry, "Wireless infrared communications," *Proc. IEEE*, vol. 85, no. 2,
       pp. 265-298, 1997. https://doi.org/10.1109/5.554222
    """
    leds = np.asarray(leds_m, dtype=np.float64)
    positions = np.asarray(positions_m, dtype=np.float64)
    normal = np.broadcast_to(np.asarray(normals, dtype=np.float64), positions.shape)
    distance, unit, _, incidence, logs = log_cosines(leds, positions, normal)
    emission = unit @ _DOWN
    seen = (emission > _TINY_COSINE) & (incidence > _TINY_COSINE) & (incidence >= math.cos(half_fov_rad) - 1e-12)
    log_value = log_unit_prediction(np.asarray(orders, dtype=np.float64), detector_order, distance, logs)
    return np.asarray(np.where(seen, np.asarray(gains, dtype=np.float64) * np.exp(log_value), 0.0))


def log_cosines(
    leds_m: FloatArray, positions_m: FloatArray, normals: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Distances ``(..., n)``, unit vectors LED -> receiver ``(..., n, 3)``, and the logarithms and values
    of the emission and incidence cosines ``(..., n)`` (clipped at 1e-9: light from behind has no
    finite logarithm), for receivers ``(..., 3)`` with normals ``(..., 3)`` (inputs unchecked)."""
    distance, unit, emission, incidence = _geometry(leds_m, positions_m, normals)
    emission = np.clip(emission, _TINY_COSINE, None)
    incidence = np.clip(incidence, _TINY_COSINE, None)
    return distance, unit, emission, incidence, np.stack([np.log(emission), np.log(incidence)])


def log_unit_prediction(
    orders: FloatArray, detector_order: float | FloatArray, distance: FloatArray, logs: FloatArray
) -> FloatArray:
    """``log((m + 1) / (2 pi d^2) cos^m(psi) cos^k(phi))``, the prediction of a unit gain, from
    :func:`log_cosines`' distances and logarithms."""
    return np.asarray(
        np.log((orders + 1.0) / (2.0 * math.pi)) - 2.0 * np.log(distance) + orders * logs[0] + detector_order * logs[1]
    )


def rss_log_gradient(
    leds_m: FloatArray, positions_m: FloatArray, orders: FloatArray, detector_order: float, tilt: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``log`` of the unit-gain prediction and its gradients, for the solvers (inputs unchecked).

    Parameters
    ----------
    leds_m : ndarray, shape (n, 3)
    positions_m : ndarray, shape (..., 3)
    orders : ndarray, shape (n,)
    detector_order : float
    tilt : ndarray, shape (..., 2)
        The receivers' tilts (:func:`tilted_normals`).

    Returns
    -------
    log_value : ndarray, shape (..., n)
        :func:`log_unit_prediction`.
    by_position : ndarray, shape (..., n, 3)
        Its gradient with respect to the position [1/m].
    by_tilt : ndarray, shape (..., n, 2)
        Its gradient with respect to the tilt.

    Notes
    -----
    With ``u`` the unit vector from the LED, ``d`` the distance, ``n_L`` the LED's normal and ``n_R``
    the receiver's: ``d log d = u / d``, ``d cos(psi) = (n_L - cos(psi) u) / d`` and
    ``d cos(phi) = -(n_R + cos(phi) u) / d``; for the tilt ``(a, b)``, ``n_R = w / |w|`` with
    ``w = (a, b, 1)``, ``d cos(phi) / da = -(u_x + cos(phi) n_x) / |w|`` (and ``b`` likewise).
    """
    normals = tilted_normals(tilt)
    distance, unit, emission, incidence, logs = log_cosines(leds_m, positions_m, normals)
    log_value = log_unit_prediction(orders, detector_order, distance, logs)
    inv_d = (1.0 / distance)[..., None]
    d_emission = (_DOWN - emission[..., None] * unit) * inv_d
    d_incidence = -(normals[..., None, :] + incidence[..., None] * unit) * inv_d
    by_position = (
        -2.0 * unit * inv_d
        + (orders / emission)[..., None] * d_emission
        + (detector_order / incidence)[..., None] * d_incidence
    )
    length = np.sqrt(1.0 + np.sum(np.asarray(tilt) ** 2, axis=-1))[..., None, None]
    d_incidence_tilt = -(unit[..., :2] + incidence[..., None] * normals[..., None, :2]) / length
    by_tilt = (detector_order / incidence)[..., None] * d_incidence_tilt
    return log_value, by_position, by_tilt


def rss_crb(
    leds_m: ArrayLike,
    positions_m: ArrayLike,
    gains: ArrayLike,
    orders: ArrayLike,
    sigma: ArrayLike,
    *,
    detector_order: float = 1.0,
    half_fov_rad: float = math.pi / 2,
    known_height: bool = False,
) -> FloatArray:
    """Cramer-Rao bound ``(..., 3, 3)`` [m^2] of a level receiver's position from RSS readings.

    Parameters
    ----------
    leds_m : array_like, shape (n, 3)
    positions_m : array_like, shape (..., 3)
        Receiver positions [m] (level, facing up).
    gains, orders : array_like, shape (n,)
        The model (known: a calibrated receiver).
    sigma : array_like, broadcast to (..., n)
        Each reading's standard deviation [reading unit].
    detector_order, half_fov_rad : float
        As for :func:`rss_prediction`.
    known_height : bool
        The height is known (a desk, a cart): the bound of ``(x, y)``, its ``z`` row and column 0.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        ``(J^T J)^-1`` with ``J`` the readings' derivatives over their sigmas; ``inf`` where the LEDs in
        view do not fix the position.

    Notes
    -----
    The bound of the Gaussian readings of paper 002's [1]_ eq. (2) model (:func:`rss_prediction`), for a
    designer to set beside the AOA and TDOA bounds; optiloc's.

    References
    ----------
    .. [1] X. Zhao and J. Lin, "An algorithm for indoor photo diode-based visible light positioning" (venue,
       year and DOI not verified).
    """
    leds = np.asarray(leds_m, dtype=np.float64)
    positions = np.asarray(positions_m, dtype=np.float64)
    m = np.asarray(orders, dtype=np.float64)
    predicted = rss_prediction(leds, positions, gains, m, detector_order=detector_order, half_fov_rad=half_fov_rad)
    _, by_position, _ = rss_log_gradient(leds, positions, m, detector_order, np.zeros((*positions.shape[:-1], 2)))
    axes = 2 if known_height else 3
    jacobian = (predicted / np.asarray(sigma, dtype=np.float64))[..., None] * by_position[..., :axes]
    normal = np.einsum("...ni,...nj->...ij", jacobian, jacobian)
    out = np.zeros((*positions.shape[:-1], 3, 3))
    singular = np.linalg.cond(normal) > 1e12
    safe = np.where(singular[..., None, None], np.eye(axes), normal)
    out[..., :axes, :axes] = np.where(singular[..., None, None], np.inf, np.linalg.inv(safe))
    return out


class _LedEntry(BaseModel):
    model_config = ConfigDict(extra="forbid", coerce_numbers_to_str=True, allow_inf_nan=False)

    id: str = Field(min_length=1)
    gain: float | None = Field(default=None, strict=True, gt=0.0)
    order: float | None = Field(default=None, strict=True, ge=0.0, le=100.0)
    gain_sigma: float | None = Field(default=None, strict=True, ge=0.0)
    order_sigma: float | None = Field(default=None, strict=True, ge=0.0)


class _ModelFile(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    description: str | None = None
    detector_order: float = Field(default=1.0, strict=True, ge=0.0, le=100.0)
    detector_order_sigma: float | None = Field(default=None, strict=True, ge=0.0)
    default_order: float = Field(default=1.0, strict=True, ge=0.0, le=100.0)
    half_fov_deg: float = Field(default=90.0, strict=True, gt=0.0, le=90.0)
    relative_sigma: float = Field(default=0.01, strict=True, ge=0.0)
    absolute_sigma: float = Field(default=0.0, strict=True, ge=0.0)
    saturation: float | None = Field(default=None, strict=True, gt=0.0)
    leds: list[_LedEntry] = Field(default_factory=list)


def load_model(path: str | Path) -> RssModel:
    """Read an RSS model (YAML or JSON, module notes).

    Raises
    ------
    FileFormatError
        Naming the file and the field: unknown fields, bad numbers, a duplicate LED, gains for some
        LEDs but not others.
    """
    file_path = Path(path)
    kind = "json" if file_path.suffix.lower() == ".json" else "yaml"
    document = parse_document(file_path, read_text(file_path), kind)
    if not isinstance(document, dict):
        raise FileFormatError(file_path, "", "expected a mapping of model fields (detector_order, leds, ...)")
    try:
        parsed = _ModelFile.model_validate(document)
    except ValidationError as error:
        first = error.errors()[0]
        raise FileFormatError(file_path, field_path(first["loc"]), first["msg"]) from None
    seen: set[str] = set()
    for index, entry in enumerate(parsed.leds):
        if entry.id in seen:
            raise FileFormatError(file_path, f"leds[{index}].id", f"LED {entry.id!r} appears twice")
        seen.add(entry.id)
    with_gain = [entry.gain is not None for entry in parsed.leds]
    if any(with_gain) and not all(with_gain):
        index = with_gain.index(False)
        raise FileFormatError(
            file_path, f"leds[{index}].gain", "give a gain for every LED, or for none (one common scale, estimated)"
        )
    try:
        return RssModel(
            gains={e.id: float(e.gain) for e in parsed.leds if e.gain is not None} if any(with_gain) else None,
            orders={e.id: float(e.order) for e in parsed.leds if e.order is not None},
            default_order=parsed.default_order,
            detector_order=parsed.detector_order,
            half_fov_rad=math.radians(parsed.half_fov_deg),
            relative_sigma=parsed.relative_sigma,
            absolute_sigma=parsed.absolute_sigma,
            saturation=parsed.saturation,
            gain_sigmas={e.id: float(e.gain_sigma) for e in parsed.leds if e.gain_sigma is not None},
            order_sigmas={e.id: float(e.order_sigma) for e in parsed.leds if e.order_sigma is not None},
            detector_order_sigma=math.nan if parsed.detector_order_sigma is None else parsed.detector_order_sigma,
        )
    except InputError as error:
        raise FileFormatError(file_path, "", str(error)) from None


def model_document(model: RssModel, ids: Sequence[str] = ()) -> dict[str, Any]:
    """The model as the file's document, LEDs in the order of ``ids`` (then any others)."""
    names = list(dict.fromkeys([*ids, *(model.gains or {}), *model.orders]))
    leds = []
    for name in names:
        entry: dict[str, Any] = {"id": name}
        if model.gains is not None and name in model.gains:
            entry["gain"] = float(model.gains[name])
        if name in model.orders:
            entry["order"] = float(model.orders[name])
        if name in model.gain_sigmas:
            entry["gain_sigma"] = float(model.gain_sigmas[name])
        if name in model.order_sigmas:
            entry["order_sigma"] = float(model.order_sigmas[name])
        leds.append(entry)
    document: dict[str, Any] = {
        "detector_order": float(model.detector_order),
        "default_order": float(model.default_order),
        "half_fov_deg": math.degrees(model.half_fov_rad),
        "relative_sigma": float(model.relative_sigma),
        "absolute_sigma": float(model.absolute_sigma),
        "saturation": None if model.saturation is None else float(model.saturation),
        "leds": leds,
    }
    if math.isfinite(model.detector_order_sigma):
        document["detector_order_sigma"] = float(model.detector_order_sigma)
    return document


def save_model(model: RssModel, path: str | Path, ids: Sequence[str] = ()) -> Path:
    """Write ``model`` as YAML (JSON for a ``.json`` suffix); LEDs in the order of ``ids``. Returns the path."""
    file_path = Path(path)
    document = model_document(model, ids)
    if file_path.suffix.lower() == ".json":
        return write_text(file_path, json.dumps(document, indent=2) + "\n")
    return write_text(file_path, yaml.safe_dump(document, sort_keys=False))
