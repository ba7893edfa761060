"""The tracker's Kalman estimator: an error-state extended Kalman filter on the same models as the graph.

The nominal state is the camera's orientation ``R`` (body to global), position ``p`` and velocity
``v`` (global), and with an IMU its biases ``b_a, b_g`` (IMU axes). The error state is
``(dtheta, dp, dv[, db_a, db_g])`` with the orientation perturbed on the right, ``R Exp(dtheta)``, as
GTSAM perturbs a pose (Sola, "Quaternion kinematics for the error-state Kalman filter", 2017, sections
5 and 7). Between frames it follows the same motion models as :mod:`optiloc.track.graph`: constant
velocity with an orientation random walk, or the IMU's pieces (:class:`optiloc.track.motion.ImuModel`)
integrated one by one (Sola's eqs. 260 and 270, with the IMU's mounting ``M``):
``w = M (w_imu - b_g)``, ``f = M (f_imu - b_a)``, ``R <- R Exp(w dt)``, ``v <- v + (R f + g) dt``,
``p <- p + v dt + (R f + g) dt^2 / 2``. A frame's bearings update it by an iterated EKF step (Gauss-
Newton on the prediction and the bearings, at most :data:`ITERATIONS` linearisations), with the
bearing errors and Jacobians of :func:`optiloc.track.factors.bearing_errors`.
"""

from __future__ import annotations

import math
from typing import Any

import gtsam
import numpy as np
from numpy.typing import NDArray

from optiloc.track.factors import bearing_errors, normal_axes
from optiloc.track.motion import ImuModel, velocity_covariance
from optiloc.track.state import Estimate, Linearised, TrackSettings

__all__ = ["ITERATIONS", "KalmanEstimator"]

FloatArray = NDArray[np.float64]
ITERATIONS = 3
"""Most linearisations of one frame's update: another only while the last moved the pose by more than
:data:`RELINEARISE`."""
RELINEARISE = 1e-2
"""[rad or m]."""
_EYE3 = np.eye(3)


def _skew(vector: FloatArray) -> FloatArray:
    x, y, z = vector
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _exp(rotation_vector: FloatArray) -> FloatArray:
    """Rodrigues: the rotation matrix of a rotation vector [rad]."""
    angle = math.sqrt(float(rotation_vector @ rotation_vector))
    if angle < 1e-12:
        return _EYE3 + _skew(rotation_vector)
    k = _skew(rotation_vector / angle)
    return _EYE3 + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


class KalmanEstimator:
    """The error-state EKF (module notes); one per (re)start.

    Parameters
    ----------
    settings : TrackSettings
    imu : ImuModel, optional
    rotation, position_m, time_s
        The start: a single-epoch pose at that frame (1 rad and 1 m of slack, as the graph's prior).
    """

    def __init__(self, settings: TrackSettings, imu: ImuModel | None, rotation: FloatArray, position_m: FloatArray,
                 time_s: float) -> None:  # fmt: skip
        self.settings, self.imu = settings, imu
        self._rotation, self._position = np.array(rotation, dtype=np.float64), np.array(position_m, dtype=np.float64)
        self._velocity = np.zeros(3)
        self._bias = np.zeros(6)  # accelerometer, gyro (IMU axes), GTSAM's order
        spread = [1.0] * 6 + [settings.initial_speed_m_s**2] * 3
        if imu is not None:
            spread += [settings.initial_accel_bias_m_s2**2] * 3 + [settings.initial_gyro_bias_rad_s**2] * 3
            self._mounting, self._densities = imu.mounting, imu.densities
            self._gravity = np.array([0.0, 0.0, -imu.spec.gravity_m_s2])
        self._covariance = np.diag(spread)
        self._time = time_s

    @property
    def velocity_m_s(self) -> FloatArray:
        """The velocity (global) [m/s] at the last prediction or correction."""
        return self._velocity

    # ------------------------------------------------------------------------------ motion

    def predict(self, time_s: float) -> tuple[Any, FloatArray]:
        """Step to ``time_s``: the predicted pose (``gtsam.Pose3``) and its covariance ``(6, 6)`` in
        GTSAM's tangent order and body frame (for the gate)."""
        start, self._time = self._time, time_s
        if self.imu is not None and self.imu.covers(start, time_s):
            for a, w, dt in zip(*self.imu.pieces(start, time_s), strict=True):
                self._integrate(a, w, float(dt))
        else:
            self._coast(time_s - start)
        rotation = self._rotation
        turn = np.zeros((6, 6))
        turn[:3, :3], turn[3:, 3:] = _EYE3, rotation.T
        body = turn @ self._covariance[:6, :6] @ turn.T
        return gtsam.Pose3(gtsam.Rot3(rotation), self._position), body

    def _coast(self, step: float) -> None:
        """Constant velocity and an orientation random walk (the biases, with an IMU, walk too)."""
        settings, size = self.settings, len(self._covariance)
        self._position = self._position + self._velocity * step
        transition = np.eye(size)
        transition[3:6, 6:9] = step * _EYE3
        noise = np.zeros((size, size))
        noise[:3, :3] = settings.turn_density * step * _EYE3
        noise[3:9, 3:9] = velocity_covariance(step, settings.accel_density)
        if self.imu is not None:
            _, _, gyro_walk, accel_walk = self.imu.densities
            noise[9:12, 9:12] = accel_walk**2 * step * _EYE3
            noise[12:15, 12:15] = gyro_walk**2 * step * _EYE3
        self._covariance = transition @ self._covariance @ transition.T + noise

    def _integrate(self, accel: FloatArray, gyro: FloatArray, dt: float) -> None:
        """One IMU piece (module notes) and its error's transition and noise."""
        mounting, rotation = self._mounting, self._rotation
        rate = mounting @ (gyro - self._bias[3:])
        force = mounting @ (accel - self._bias[:3])
        step = _exp(rate * dt)
        acceleration = rotation @ force + self._gravity
        self._position = self._position + self._velocity * dt + 0.5 * acceleration * dt * dt
        self._velocity = self._velocity + acceleration * dt
        self._rotation = rotation @ step
        transition = np.eye(15)
        turned = rotation @ _skew(force)
        transition[0:3, 0:3] = step.T
        transition[0:3, 12:15] = -mounting * dt
        transition[3:6, 0:3] = -0.5 * turned * dt * dt
        transition[3:6, 6:9] = _EYE3 * dt
        transition[3:6, 9:12] = -0.5 * rotation @ mounting * dt * dt
        transition[6:9, 0:3] = -turned * dt
        transition[6:9, 9:12] = -rotation @ mounting * dt
        gyro_density, accel_density, gyro_walk, accel_walk = self._densities
        gyro_var, accel_var = gyro_density**2 * dt, accel_density**2 * dt
        noise = np.zeros((15, 15))
        noise[0:3, 0:3] = gyro_var * _EYE3
        noise[3:6, 3:6] = accel_var * dt * dt / 3 * _EYE3
        noise[3:6, 6:9] = noise[6:9, 3:6] = accel_var * dt / 2 * _EYE3
        noise[6:9, 6:9] = accel_var * _EYE3
        noise[9:12, 9:12] = accel_walk**2 * dt * _EYE3
        noise[12:15, 12:15] = gyro_walk**2 * dt * _EYE3
        self._covariance = transition @ self._covariance @ transition.T + noise

    # ------------------------------------------------------------------------------ bearings

    def correct(self, directions: FloatArray, beacons_m: FloatArray, sigma_rad: FloatArray,
                linearised: Linearised | None = None) -> Estimate:  # fmt: skip
        """Update by the frame's bearings (none: coast) and report the state; ``linearised``: their
        axes, errors and Jacobian at the predicted pose, if the gate has them already."""
        if len(directions):
            self._update(directions, beacons_m, sigma_rad, linearised)
        return self._estimate()

    def _update(self, directions: FloatArray, beacons_m: FloatArray, sigma_rad: FloatArray,
                linearised: Linearised | None) -> None:  # fmt: skip
        axes = normal_axes(directions) if linearised is None else linearised[0]
        prior, size = self._covariance, len(self._covariance)
        noise = np.repeat(np.asarray(sigma_rad, dtype=np.float64) ** 2, 2)
        rotation0, position0 = self._rotation, self._position
        correction = np.zeros(size)
        for iteration in range(ITERATIONS):
            rotation = rotation0 @ _exp(correction[:3])
            position = position0 + correction[3:6]
            if iteration == 0 and linearised is not None:
                errors, jacobian = linearised[1], linearised[2]
            else:
                pose = gtsam.Pose3(gtsam.Rot3(rotation), position)
                errors, derivative = bearing_errors(pose, beacons_m, axes, jacobian=True)
                assert derivative is not None
                jacobian = derivative
            h = np.zeros((len(errors), size))
            h[:, :3] = jacobian[:, :3]
            h[:, 3:6] = jacobian[:, 3:] @ rotation.T  # the graph's v is the body's; here dp is global
            innovation = h @ prior @ h.T + np.diag(noise)
            gain = np.linalg.solve(innovation, h @ prior).T
            # Gauss-Newton about the prediction: the error at this iterate, carried back to the prediction
            updated = gain @ (h @ correction - errors)
            moved = float(np.max(np.abs(updated[:6] - correction[:6])))  # the pose: the bearings are linear in the rest
            correction = updated
            if moved < RELINEARISE:
                break
        self._rotation = rotation0 @ _exp(correction[:3])
        self._position = position0 + correction[3:6]
        self._velocity = self._velocity + correction[6:9]
        if size > 9:
            self._bias = self._bias + correction[9:15]
        keep = np.eye(size) - gain @ h
        # Joseph's form: symmetric and positive whatever the rounding
        self._covariance = keep @ prior @ keep.T + (gain * noise) @ gain.T

    def _estimate(self) -> Estimate:
        rotation, size = self._rotation, len(self._covariance)
        turn = np.zeros((9, size))
        turn[0:3, 3:6] = _EYE3  # position
        turn[3:6, 0:3] = rotation  # a small rotation about the global axes: R dtheta
        turn[6:9, 6:9] = _EYE3
        covariance = turn @ self._covariance @ turn.T
        bias = self._bias.copy() if self.imu is not None else None
        return Estimate(rotation.copy(), self._position.copy(), self._velocity.copy(), covariance, bias)
