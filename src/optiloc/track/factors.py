"""GTSAM factors of the tracking filter: the bearings of one frame, and a constant-velocity motion.

The state at a frame is the camera's pose ``X`` (``gtsam.Pose3``, body to global, body +z the optical
axis as everywhere in optiloc) and its velocity ``V`` [m/s] in the global frame. GTSAM perturbs a pose
on the right, ``X Exp([w, v])``: ``w`` turns the body [rad], ``v`` moves it along its own axes [m].

:func:`bearing_factor` is one factor for all of a frame's bearings (one Python call per frame, not per
beacon). A bearing's error is the predicted unit direction resolved on two axes ``e1, e2`` normal to the
measured one, so it is zero at the measurement, isotropic, and defined for any polar angle (no pinhole
singularity at 90 deg).

:func:`velocity_factor` ties two frames' positions and velocities under white-noise acceleration
(the discrete constant-velocity model of Bar-Shalom, Li and Kirubarajan, section 6.2.2).
"""

from __future__ import annotations

from typing import Any

import gtsam
import numpy as np
from numpy.typing import NDArray

from optiloc.geometry import tangent_basis
from optiloc.track.motion import velocity_covariance

__all__ = ["bearing_errors", "bearing_factor", "normal_axes", "velocity_factor"]

FloatArray = NDArray[np.float64]


def normal_axes(directions: FloatArray) -> FloatArray:
    """Each bearing's two axes ``(n, 2, 3)`` normal to it (:func:`optiloc.geometry.tangent_basis`): its
    error is the predicted direction resolved on them."""
    e1, e2 = tangent_basis(directions)
    return np.stack([e1, e2], axis=1)


def bearing_errors(pose: Any, beacons_m: FloatArray, axes: FloatArray,
                   jacobian: bool = False) -> tuple[FloatArray, FloatArray | None]:  # fmt: skip
    """Errors ``(2n,)`` of bearings at ``pose``, and their Jacobian ``(2n, 6)`` on its tangent space.

    Parameters
    ----------
    pose : gtsam.Pose3
        Body to global.
    beacons_m : ndarray, shape (n, 3)
        The beacons' global positions [m].
    axes : ndarray, shape (n, 2, 3)
        Each measured bearing's two normal axes (body frame).

    Notes
    -----
    With ``d = R^T (b - t)`` the beacon in the body, a right perturbation ``[w, v]`` moves it to
    ``d + [d]x w - v`` to first order; the unit direction ``u = d / |d|`` changes by
    ``(I - u u^T) / |d|`` times that, and the error by ``axes`` times that.
    """
    rotation = pose.rotation().matrix()
    d = (beacons_m - pose.translation()) @ rotation
    distance = np.linalg.norm(d, axis=1)
    u = d / distance[:, None]
    errors = np.einsum("nkj,nj->nk", axes, u).reshape(-1)
    if not jacobian:
        return errors, None
    projector = (np.eye(3) - u[:, :, None] * u[:, None, :]) / distance[:, None, None]
    along = np.einsum("nkj,nji->nki", axes, projector)  # (n, 2, 3): d(error)/d(d)
    skew = np.zeros((len(d), 3, 3))
    skew[:, 0, 1], skew[:, 0, 2], skew[:, 1, 2] = -d[:, 2], d[:, 1], -d[:, 0]
    skew[:, 1, 0], skew[:, 2, 0], skew[:, 2, 1] = d[:, 2], -d[:, 1], d[:, 0]
    turn = np.einsum("nkj,nji->nki", along, skew)
    return errors, np.concatenate([turn, -along], axis=2).reshape(-1, 6)


def bearing_factor(key: int, directions: FloatArray, beacons_m: FloatArray, sigma_rad: FloatArray) -> Any:
    """One frame's bearings ``(n, 3)`` (body frame, unit) to beacons ``(n, 3)`` [m], each of angular
    standard deviation ``sigma_rad`` ``(n,)`` [rad], as one factor on the pose ``key``."""
    axes = normal_axes(directions)
    beacons = np.array(beacons_m, dtype=np.float64)
    noise = gtsam.noiseModel.Diagonal.Sigmas(np.repeat(np.asarray(sigma_rad, dtype=np.float64), 2))

    def error(factor: Any, values: Any, jacobians: list[Any] | None) -> FloatArray:
        errors, derivative = bearing_errors(values.atPose3(factor.keys()[0]), beacons, axes, jacobians is not None)
        if jacobians is not None:
            jacobians[0] = derivative
        return errors

    return gtsam.CustomFactor(noise, [key], error)


def velocity_factor(pose_keys: tuple[int, int], velocity_keys: tuple[int, int], step_s: float,
                    accel_density: float) -> Any:  # fmt: skip
    """Two frames ``step_s`` apart [s] under white-noise acceleration of spectral density
    ``accel_density`` [(m/s^2)^2/Hz]: the error ``[t2 - t1 - v1 dt, v2 - v1]`` [m, m/s].

    Notes
    -----
    Its covariance is :func:`optiloc.track.motion.velocity_covariance`.
    """
    dt = step_s
    noise = gtsam.noiseModel.Gaussian.Covariance(velocity_covariance(step_s, accel_density))
    on_velocity = np.vstack([-dt * np.eye(3), -np.eye(3)]), np.vstack([np.zeros((3, 3)), np.eye(3)])

    def error(factor: Any, values: Any, jacobians: list[Any] | None) -> FloatArray:
        keys = factor.keys()
        first, second = values.atPose3(keys[0]), values.atPose3(keys[2])
        v1, v2 = values.atVector(keys[1]), values.atVector(keys[3])
        if jacobians is not None:
            # a pose's right perturbation moves its position by R v: only the translation columns
            on_first, on_second = np.zeros((6, 6)), np.zeros((6, 6))
            on_first[:3, 3:] = -first.rotation().matrix()
            on_second[:3, 3:] = second.rotation().matrix()
            jacobians[0], jacobians[1], jacobians[2], jacobians[3] = on_first, on_velocity[0], on_second, on_velocity[1]
        return np.concatenate([second.translation() - first.translation() - v1 * dt, v2 - v1])

    return gtsam.CustomFactor(noise, [pose_keys[0], velocity_keys[0], pose_keys[1], velocity_keys[1]], error)
