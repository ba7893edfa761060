"""The four projection models: body-frame unit direction <-> pixel, vectorized.

Body frame: x along the sensor's columns (pixel ``u``), y along its rows (pixel ``v``), +z the optical
axis. Pixel coordinates follow OpenCV: ``(0, 0)`` is the centre of the top-left pixel.

``thin-lens`` (paper 000 eqs. (1)-(2))
    polar angle ``theta = atan(k rho / f)``, ``rho`` the spot's distance from the principal point on
    the sensor [m], ``f`` the focal length [m], ``k`` a calibrated scale.
``linear`` (paper 001 eqs. (2)-(3))
    ``theta = k rho`` (a wide-FOV microlens), ``k`` [rad/m]; with the image inverted (the paper's
    ``- 180 deg`` in the azimuth) by default.
``opencv``
    pinhole with OpenCV's radial-tangential distortion (``k1, k2, p1, p2[, k3[, k4, k5, k6[, s1..s4]]]``),
    as produced by ``cv2.calibrateCamera``.
``fisheye``
    OpenCV's fisheye (equidistant) model, ``theta_d = theta (1 + k1 theta^2 + ... + k4 theta^8)``, here
    valid beyond 90 deg.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["Radial", "distort", "fisheye_theta_d", "radial_to_theta", "theta_to_radial", "undistort"]

FloatArray = NDArray[np.float64]
_NEWTON_STEPS = 50
_NEWTON_TOLERANCE = 1e-15


@dataclass(frozen=True)
class Radial:
    """Parameters of the radial models."""

    focal_length_m: float = 0.0
    """thin-lens focal length [m]"""
    k: float = 1.0
    """thin-lens scale [-]"""
    k_rad_per_m: float = 0.0
    """linear scale [rad/m]"""
    distortion: tuple[float, ...] = ()
    """fisheye coefficients k1..k4"""


def fisheye_theta_d(theta: FloatArray, coefficients: tuple[float, ...]) -> FloatArray:
    """OpenCV's fisheye ``theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8)``."""
    k1, k2, k3, k4 = (*coefficients, 0.0, 0.0, 0.0, 0.0)[:4]
    t2 = theta * theta
    return np.asarray(theta * (1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4)))))


def _fisheye_slope(theta: FloatArray, coefficients: tuple[float, ...]) -> FloatArray:
    k1, k2, k3, k4 = (*coefficients, 0.0, 0.0, 0.0, 0.0)[:4]
    t2 = theta * theta
    return np.asarray(1.0 + t2 * (3.0 * k1 + t2 * (5.0 * k2 + t2 * (7.0 * k3 + t2 * 9.0 * k4))))


def theta_to_radial(model: str, theta: FloatArray, parameters: Radial) -> FloatArray:
    """Radial image distance of a polar angle for the radial models.

    ``thin-lens`` and ``linear`` return sensor metres; ``fisheye`` returns normalised image units
    (multiply by the focal length in pixels).
    """
    if model == "thin-lens":
        return np.asarray(parameters.focal_length_m * np.tan(theta) / parameters.k)
    if model == "linear":
        return np.asarray(theta / parameters.k_rad_per_m)
    if model == "fisheye":
        return fisheye_theta_d(theta, parameters.distortion)
    raise ValueError(f"{model} is not a radial model")


def radial_to_theta(model: str, radial: FloatArray, parameters: Radial) -> FloatArray:
    """Inverse of :func:`theta_to_radial`; the fisheye polynomial by Newton's method to 1e-15 rad (NaN
    where it does not converge). Roots beyond a fold of the distortion are the caller's to reject."""
    if model == "thin-lens":
        return np.asarray(np.arctan(parameters.k * radial / parameters.focal_length_m))
    if model == "linear":
        return np.asarray(parameters.k_rad_per_m * radial)
    if model == "fisheye":
        distortion = parameters.distortion
        theta = np.array(radial, dtype=np.float64)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            for _ in range(_NEWTON_STEPS):
                step = (fisheye_theta_d(theta, distortion) - radial) / _fisheye_slope(theta, distortion)
                theta = theta - step
                if np.all(np.abs(step[np.isfinite(step)]) < _NEWTON_TOLERANCE):
                    break
            converged = np.abs(fisheye_theta_d(theta, distortion) - radial) < 1e-10
        return np.where(converged & (theta >= 0.0), theta, np.nan)
    raise ValueError(f"{model} is not a radial model")


def _coefficients(distortion: tuple[float, ...]) -> FloatArray:
    """OpenCV's 4/5/8/12 coefficients padded to 12: k1 k2 p1 p2 k3 k4 k5 k6 s1 s2 s3 s4."""
    padded = np.zeros(12)
    padded[: len(distortion)] = distortion
    return padded


def distort(x: FloatArray, y: FloatArray, distortion: tuple[float, ...]) -> tuple[FloatArray, FloatArray]:
    """OpenCV's radial-tangential (and thin-prism) distortion of normalised coordinates ``x/z, y/z``.

    Notes
    -----
    ``r^2 = x^2 + y^2``; ``x'' = x (1 + k1 r^2 + k2 r^4 + k3 r^6) / (1 + k4 r^2 + k5 r^4 + k6 r^6)
    + 2 p1 x y + p2 (r^2 + 2 x^2) + s1 r^2 + s2 r^4``, and ``y''`` likewise with ``p1 (r^2 + 2 y^2) +
    2 p2 x y + s3 r^2 + s4 r^4`` (OpenCV's ``projectPoints``; the tilt terms are not supported).
    """
    k1, k2, p1, p2, k3, k4, k5, k6, s1, s2, s3, s4 = _coefficients(distortion)
    r2 = x * x + y * y
    radial = (1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1.0 + r2 * (k4 + r2 * (k5 + r2 * k6)))
    xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x) + r2 * (s1 + r2 * s2)
    yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y + r2 * (s3 + r2 * s4)
    return xd, yd


def undistort(xd: FloatArray, yd: FloatArray, distortion: tuple[float, ...]) -> tuple[FloatArray, FloatArray]:
    """Invert :func:`distort` by Newton's method (numerical 2x2 Jacobian), to 1e-15 in normalised
    coordinates; NaN where it does not converge (outside the model's valid range)."""
    x, y = np.array(xd, dtype=np.float64), np.array(yd, dtype=np.float64)
    h = 1e-7
    for _ in range(_NEWTON_STEPS):
        fx, fy = distort(x, y, distortion)
        rx, ry = fx - xd, fy - yd
        ax, ay = distort(x + h, y, distortion)
        bx, by = distort(x, y + h, distortion)
        j11, j21 = (ax - fx) / h, (ay - fy) / h
        j12, j22 = (bx - fx) / h, (by - fy) / h
        det = j11 * j22 - j12 * j21
        with np.errstate(divide="ignore", invalid="ignore"):
            dx = (j22 * rx - j12 * ry) / det
            dy = (j11 * ry - j21 * rx) / det
        x, y = x - dx, y - dy
        if np.all(np.abs(dx) < _NEWTON_TOLERANCE) and np.all(np.abs(dy) < _NEWTON_TOLERANCE):
            break
    fx, fy = distort(x, y, distortion)
    bad = ~(np.hypot(fx - xd, fy - yd) < 1e-10)
    return np.where(bad, np.nan, x), np.where(bad, np.nan, y)
