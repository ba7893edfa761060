"""Small checks shared by every module: one message for one mistake."""

from __future__ import annotations

import math

from optiloc.errors import InputError

__all__ = ["finite", "positive", "positive_sigma"]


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
