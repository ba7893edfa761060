"""What a user would run instead of optiloc's solvers, timed beside them in the same process.

* OpenCV's perspective-n-point solvers on the bearings as normalised image points of a pinhole camera
  along the body +z axis: SQPnP refined by Levenberg-Marquardt, and RANSAC (for the orientation-free
  methods).
* The least-squares intersection of the lines of position in plain numpy, one epoch and vectorised
  over a batch (for the known-orientation method).
* scipy's ``least_squares`` on the tangent-plane bearing residuals (for both).
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

__all__ = [
    "lines_of_position",
    "lines_of_position_batch",
    "opencv_pose",
    "opencv_ransac_pose",
    "scipy_aoa",
    "scipy_pose",
    "sqpnp_then_scipy",
]

FloatArray = NDArray[np.float64]
_CAMERA = np.eye(3)


def _image_points(bearings: FloatArray) -> FloatArray:
    """Normalised image coordinates ``(x/z, y/z)`` of body-frame bearings (in front: ``z > 0``)."""
    return np.ascontiguousarray(bearings[:, :2] / bearings[:, 2:3])


def _camera_centre(rvec: Any, tvec: Any) -> FloatArray:
    """The camera's position from OpenCV's world-to-camera pose: ``-R^T t``."""
    return np.asarray(-cv2.Rodrigues(rvec)[0].T @ np.asarray(tvec, dtype=np.float64).reshape(3))


def _sqpnp(beacons: FloatArray, bearings: FloatArray) -> tuple[Any, Any, FloatArray, FloatArray] | None:
    """OpenCV ``solvePnP(SQPNP)``: its rotation and translation vectors and its inputs, or ``None``."""
    world, image = np.ascontiguousarray(beacons), _image_points(bearings)
    ok, rvec, tvec = cv2.solvePnP(world, image, _CAMERA, None, flags=cv2.SOLVEPNP_SQPNP)
    return (rvec, tvec, world, image) if ok else None


def opencv_pose(beacons: FloatArray, bearings: FloatArray) -> FloatArray | None:
    """Position [m] from OpenCV ``solvePnP(SQPNP)`` then ``solvePnPRefineLM``; ``None`` on failure."""
    found = _sqpnp(beacons, bearings)
    if found is None:
        return None
    rvec, tvec, world, image = found
    rvec, tvec = cv2.solvePnPRefineLM(world, image, _CAMERA, None, rvec, tvec)
    return _camera_centre(rvec, tvec)


def sqpnp_then_scipy(beacons: FloatArray, bearings: FloatArray) -> FloatArray | None:
    """Position [m] from OpenCV ``solvePnP(SQPNP)`` refined by :func:`scipy_pose`; ``None`` on failure."""
    found = _sqpnp(beacons, bearings)
    if found is None:
        return None
    rvec, tvec = found[0], found[1]
    world_to_camera = cv2.Rodrigues(rvec)[0]
    start = (_camera_centre(rvec, tvec), Rotation.from_matrix(world_to_camera.T))  # body = camera frame
    return scipy_pose(beacons, bearings, start)


def opencv_ransac_pose(beacons: FloatArray, bearings: FloatArray, sigma_rad: float) -> FloatArray | None:
    """Position [m] from OpenCV ``solvePnPRansac`` (SQPnP on its inliers) with a reprojection threshold
    of 3 sigma in normalised image units; ``None`` on failure."""
    world, image = np.ascontiguousarray(beacons), _image_points(bearings)
    ok, rvec, tvec, _ = cv2.solvePnPRansac(
        world, image, _CAMERA, None, reprojectionError=3.0 * sigma_rad, flags=cv2.SOLVEPNP_SQPNP
    )
    return _camera_centre(rvec, tvec) if ok else None


def lines_of_position(beacons: FloatArray, directions: FloatArray) -> FloatArray:
    """Least-squares intersection of the lines ``b_i + t u_i`` (global-frame unit ``u_i``): the plain
    numpy closed form, ``sum (I - u u^T) p = sum (I - u u^T) b``."""
    projectors = np.eye(3) - directions[:, :, None] * directions[:, None, :]
    return np.asarray(np.linalg.solve(projectors.sum(axis=0), np.einsum("nij,nj->i", projectors, beacons)))


def lines_of_position_batch(beacons: FloatArray, directions: FloatArray, used: NDArray[np.bool_]) -> FloatArray:
    """:func:`lines_of_position` for ``T`` epochs ``(T, n, 3)`` at once (``used``: ``(T, n)``)."""
    projectors = np.eye(3) - np.einsum("tni,tnj->tnij", directions, directions)
    projectors *= used[:, :, None, None]
    normal = projectors.sum(axis=1)
    right = np.einsum("tnij,nj->ti", projectors, beacons)
    return np.asarray(np.linalg.solve(normal, right[..., None])[..., 0])


def _tangent_residuals(predicted: FloatArray, measured: FloatArray) -> FloatArray:
    """``measured x predicted``: its length is the sine of the angle between them."""
    return np.cross(measured, predicted).ravel()


def scipy_aoa(beacons: FloatArray, directions: FloatArray) -> FloatArray:
    """scipy ``least_squares`` (Levenberg-Marquardt) on the bearing residuals of a known orientation,
    from the plain closed form."""

    def residuals(p: FloatArray) -> FloatArray:
        offsets = beacons - p
        return _tangent_residuals(offsets / np.linalg.norm(offsets, axis=1, keepdims=True), directions)

    return np.asarray(least_squares(residuals, lines_of_position(beacons, directions), method="lm").x)


def scipy_pose(beacons: FloatArray, bearings: FloatArray, start: tuple[FloatArray, Rotation]) -> FloatArray:
    """scipy ``least_squares`` on the 6-DoF bearing residuals from ``start`` (position, body-to-global
    rotation), the rotation as a rotation vector."""
    position, rotation = start

    def residuals(x: FloatArray) -> FloatArray:
        offsets = beacons - x[:3]
        global_dirs = offsets / np.linalg.norm(offsets, axis=1, keepdims=True)
        return _tangent_residuals(Rotation.from_rotvec(x[3:]).inv().apply(global_dirs), bearings)

    x0 = np.concatenate([position, rotation.as_rotvec()])
    return np.asarray(least_squares(residuals, x0, method="lm").x[:3])
