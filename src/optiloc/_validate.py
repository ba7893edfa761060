"""Small checks shared by every module: one message for one mistake."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from optiloc.errors import InputError

__all__ = [
    "LARGEST_COORDINATE_M",
    "MAX_GRID_POINTS",
    "MAX_SIDE_PX",
    "SMALLEST_SIGMA_RAD",
    "angular_sigmas",
    "finite",
    "float_array",
    "kernel_array",
    "positive",
    "positive_sigma",
]

SMALLEST_SIGMA_RAD = 1e-12
"""Smallest angular standard deviation a bearing may state [rad] (a nano-arcsecond; a weight
``1/sigma^2`` of 1e24, far from overflowing)."""

LARGEST_COORDINATE_M = 1e5
"""Largest coordinate of a beacon, a receiver or a bound [m] (100 km: far beyond any building, far
from overflowing a squared distance)."""

MAX_GRID_POINTS = 50_000_000
"""Largest grid any search or map evaluates (its positions alone take 1.2 GB): a finer step is
refused, not left to run out of memory."""

MAX_SIDE_PX = 20_000
"""Widest and tallest image optiloc takes, in a camera file, a video or a photo [px] (a 7712 x 4352
phone photo fits; a frame of 20,000^2 px is 400 MP)."""


def float_array(values: Any, name: str) -> NDArray[np.float64]:
    """``values`` as a float64 array, or :class:`InputError` naming ``name`` when they are not numbers
    (text, ``None``, a mapping, ragged lists)."""
    try:
        return np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"{name}: expected numbers, got {type(values).__name__} {str(values)[:60]}") from None


def kernel_array(values: Any, shape: tuple[int, ...] | None = None) -> NDArray[np.float64]:
    """``values`` (broadcast to ``shape``) as a C-contiguous, writeable float array for a compiled
    kernel, copied only where needed: numba compiles a read-only or strided array as another type,
    hence once more."""
    array = np.asarray(values, dtype=np.float64)
    if shape is not None and array.shape != shape:
        array = np.broadcast_to(array, shape)
    if not (array.flags.c_contiguous and array.flags.writeable):
        array = array.copy()
    return array


def angular_sigmas(values: Any, shape: tuple[int, ...], name: str = "angular sigma") -> NDArray[np.float64]:
    """Angular standard deviations [rad] broadcast to ``shape`` (a writeable copy), or
    :class:`InputError` unless each is in [:data:`SMALLEST_SIGMA_RAD`, pi]; ``inf`` (a bearing left
    out) is allowed."""
    sigma = float_array(values, name)
    try:
        sigma = np.broadcast_to(sigma, shape).copy()
    except ValueError:
        raise InputError(f"{name}: shape {sigma.shape} does not fit {shape}") from None
    if not np.all((sigma >= SMALLEST_SIGMA_RAD) & ((sigma <= math.pi) | (sigma == math.inf))):  # NaN fails too
        raise InputError(f"{name} must be in [{SMALLEST_SIGMA_RAD:g}, pi] rad (inf leaves a bearing out)")
    return sigma


def finite(value: float, name: str) -> float:
    """``value`` as a float, or :class:`InputError` if it is NaN or infinite."""
    number = float(value)
    if not math.isfinite(number):
        raise InputError(f"{name} must be a finite number, got {value!r}")
    return number


def positive(value: float, name: str) -> float:
    """``value`` as a float, or :class:`InputError` unless it is finite and > 0."""
    number = float(value)
    if not math.isfinite(number) or number <= 0.0:
        raise InputError(f"{name} must be a positive number, got {value!r}")
    return number


def positive_sigma(sigma_rad: float) -> float:
    """An angular standard deviation [rad], or :class:`InputError` unless finite and > 0."""
    return positive(sigma_rad, "the angular error sigma [rad]")
