"""The tracker's factor-graph estimator (GTSAM), and the graph pieces the offline smoother shares.

The state at frame ``k`` is the camera's pose ``x(k)`` (``gtsam.Pose3``, body to global), its velocity
``v(k)`` [m/s] (global) and, with an IMU, its biases ``b(k)``. :class:`GraphEstimator` keeps them in
GTSAM's incremental fixed-lag smoother (iSAM2 over the last ``lag_s`` seconds, older states
marginalised); each frame adds its motion factors (:func:`motion_factors`) and its bearings as one
factor (:func:`optiloc.track.factors.bearing_factor`):

* without an IMU, white-noise acceleration (:func:`~optiloc.track.factors.velocity_factor`) and a
  random walk of the orientation;
* with an IMU, its samples between the two frames preintegrated on the manifold
  (``gtsam.PreintegratedCombinedMeasurements``, Forster et al. 2017) with the biases' random walk.
"""

from __future__ import annotations

import math
from typing import Any

import gtsam
import numpy as np
from numpy.typing import NDArray

from optiloc.scene import Imu
from optiloc.track.factors import bearing_factor, velocity_factor
from optiloc.track.motion import ImuModel, imu_densities, mounting
from optiloc.track.state import (
    Estimate,
    Linearised,
    TrackSettings,
    body_to_state_covariance,
    pose_covariance_to_body,
)

__all__ = ["GraphEstimator", "b", "imu_params", "motion_factors", "start_factors", "v", "x"]

FloatArray = NDArray[np.float64]


def x(k: int) -> int:
    """Key of frame ``k``'s pose."""
    return int(gtsam.symbol("x", k))


def v(k: int) -> int:
    """Key of frame ``k``'s velocity."""
    return int(gtsam.symbol("v", k))


def b(k: int) -> int:
    """Key of frame ``k``'s IMU biases."""
    return int(gtsam.symbol("b", k))


def imu_params(spec: Imu) -> Any:
    """GTSAM's preintegration parameters for an IMU (z up, gravity down, its mounting on the camera)."""
    params = gtsam.PreintegrationCombinedParams.MakeSharedU(spec.gravity_m_s2)
    gyro, accel, gyro_walk, accel_walk = imu_densities(spec)
    params.setGyroscopeCovariance(gyro**2 * np.eye(3))
    params.setAccelerometerCovariance(accel**2 * np.eye(3))
    params.setBiasOmegaCovariance(gyro_walk**2 * np.eye(3))
    params.setBiasAccCovariance(accel_walk**2 * np.eye(3))
    params.setIntegrationCovariance(1e-10 * np.eye(3))
    params.setBodyPSensor(gtsam.Pose3(gtsam.Rot3(mounting(spec)), np.zeros(3)))
    return params


def start_factors(k: int, rotation: FloatArray, position: FloatArray, settings: TrackSettings,
                  with_imu: bool) -> tuple[Any, Any]:  # fmt: skip
    """Priors and first values of a (re)start at frame ``k`` from a single-epoch pose: loose (1 m,
    1 rad), since that frame's own bearings follow as a factor; at rest within ``initial_speed_m_s``."""
    factors, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
    start = gtsam.Pose3(gtsam.Rot3(rotation), position)
    factors.add(gtsam.PriorFactorPose3(x(k), start, gtsam.noiseModel.Isotropic.Sigma(6, 1.0)))
    speed = gtsam.noiseModel.Isotropic.Sigma(3, settings.initial_speed_m_s)
    factors.add(gtsam.PriorFactorVector(v(k), np.zeros(3), speed))
    values.insert(x(k), start)
    values.insert(v(k), np.zeros(3))
    if with_imu:
        spread = np.r_[np.full(3, settings.initial_accel_bias_m_s2), np.full(3, settings.initial_gyro_bias_rad_s)]
        bias = gtsam.imuBias.ConstantBias()
        factors.add(gtsam.PriorFactorConstantBias(b(k), bias, gtsam.noiseModel.Diagonal.Sigmas(spread)))
        values.insert(b(k), bias)
    return factors, values


def motion_factors(k: int, start_s: float, end_s: float, settings: TrackSettings, imu: ImuModel | None,
                   params: Any, bias: Any) -> tuple[Any, Any]:  # fmt: skip
    """The factors from frame ``k - 1`` at ``start_s`` to ``k`` at ``end_s`` [s], and the IMU's
    preintegrated measurements (None without an IMU, or outside its samples' span)."""
    factors = gtsam.NonlinearFactorGraph()
    step = end_s - start_s
    if imu is not None and imu.covers(start_s, end_s):
        measurements = gtsam.PreintegratedCombinedMeasurements(params, bias)
        for a, w, dt in zip(*imu.pieces(start_s, end_s), strict=True):
            measurements.integrateMeasurement(a, w, float(dt))
        factors.add(gtsam.CombinedImuFactor(x(k - 1), v(k - 1), x(k), v(k), b(k - 1), b(k), measurements))
        return factors, measurements
    if imu is not None:  # outside the IMU's span: the biases hold, loosely
        _, _, gyro_walk, accel_walk = imu.densities
        walk = np.r_[np.full(3, accel_walk), np.full(3, gyro_walk)]
        noise = gtsam.noiseModel.Diagonal.Sigmas(walk * math.sqrt(step))
        factors.add(gtsam.BetweenFactorConstantBias(b(k - 1), b(k), gtsam.imuBias.ConstantBias(), noise))
    factors.add(velocity_factor((x(k - 1), x(k)), (v(k - 1), v(k)), step, settings.accel_density))
    turn = math.sqrt(settings.turn_density * step)
    # the orientation's random walk; the translation is left to the velocity factor (a loose 1 km)
    noise = gtsam.noiseModel.Diagonal.Sigmas(np.r_[np.full(3, turn), np.full(3, 1e3)])
    factors.add(gtsam.BetweenFactorPose3(x(k - 1), x(k), gtsam.Pose3(), noise))
    return factors, None


class GraphEstimator:
    """iSAM2's fixed-lag smoother over the tracker's states (module notes); one per (re)start.

    Parameters
    ----------
    settings : TrackSettings
    imu : ImuModel, optional
    rotation, position_m, time_s
        The start: a single-epoch pose at that frame.
    """

    def __init__(self, settings: TrackSettings, imu: ImuModel | None, rotation: FloatArray, position_m: FloatArray,
                 time_s: float) -> None:  # fmt: skip
        self.settings, self.imu = settings, imu
        self._params = imu_params(imu.spec) if imu is not None else None
        params = gtsam.ISAM2Params()
        # QR: an IMU step between frames is far stiffer (1e-6 m) than a bearing; Cholesky loses it
        params.setFactorization("QR")
        self._smoother = gtsam.IncrementalFixedLagSmoother(settings.lag_s, params)
        self._k, self._time = 0, time_s
        self._pending = start_factors(0, rotation, position_m, settings, imu is not None)
        self._bias = gtsam.imuBias.ConstantBias()
        self._last: Estimate | None = None
        self._velocity = np.zeros(3)

    @property
    def velocity_m_s(self) -> FloatArray:
        """The velocity (global) [m/s] at the last prediction or correction."""
        return self._velocity

    def predict(self, time_s: float) -> tuple[Any, FloatArray]:
        """Step to ``time_s``: the predicted pose (``gtsam.Pose3``) and its covariance ``(6, 6)`` in
        GTSAM's tangent order (body frame), the last state's grown by the motion model."""
        last = self._last
        assert last is not None
        k, start = self._k + 1, self._time
        step = time_s - start
        factors, measurements = motion_factors(k, start, time_s, self.settings, self.imu, self._params, self._bias)
        before = gtsam.NavState(gtsam.Rot3(last.rotation), last.position_m, last.velocity_m_s)
        body = pose_covariance_to_body(last.rotation, last.covariance)
        if measurements is not None:
            predicted = measurements.predict(before, self._bias)
            grown = measurements.preintMeasCov()  # (15, 15): rotation, position, velocity, biases
            body[:3, :3] += grown[:3, :3]
            body[3:, 3:] += grown[3:6, 3:6]
            # the velocity's own uncertainty carried over the step, as without the IMU
            body[3:, 3:] += last.rotation.T @ (last.covariance[6:, 6:] * step**2) @ last.rotation
        else:
            predicted = gtsam.NavState(before.attitude(), last.position_m + last.velocity_m_s * step, last.velocity_m_s)
            body[:3, :3] += self.settings.turn_density * step * np.eye(3)
            # position: the velocity's uncertainty carried over the step, and the acceleration noise's own
            spread = last.covariance[6:, 6:] * step**2 + self.settings.accel_density * step**3 / 3 * np.eye(3)
            body[3:, 3:] += last.rotation.T @ spread @ last.rotation
        values = gtsam.Values()
        values.insert(x(k), predicted.pose())
        values.insert(v(k), predicted.velocity())
        if self.imu is not None:
            values.insert(b(k), self._bias)
        self._pending, self._k, self._time = (factors, values), k, time_s
        self._velocity = np.asarray(predicted.velocity(), dtype=np.float64)
        return predicted.pose(), body

    def correct(self, directions: FloatArray, beacons_m: FloatArray, sigma_rad: FloatArray,
                linearised: Linearised | None = None) -> Estimate:  # fmt: skip
        """Add the frame's bearings (none: coast) and solve (``linearised`` is not needed: the factor
        linearises itself)."""
        factors, values = self._pending
        k = self._k
        if len(directions):
            factors.add(bearing_factor(x(k), directions, beacons_m, sigma_rad))
        stamps = gtsam.FixedLagSmootherKeyTimestampMap()
        for key in values.keys():  # noqa: SIM118  # gtsam.Values is not iterable
            stamps.insert((key, self._time))
        smoother = self._smoother
        smoother.update(factors, values, stamps)
        bias = None
        if self.imu is not None:
            self._bias = smoother.calculateEstimateConstantBias(b(k))
            bias = np.asarray(self._bias.vector(), dtype=np.float64)
        joint = smoother.getISAM2().jointMarginalCovariance(gtsam.KeyVector([x(k), v(k)])).fullMatrix()
        pose = smoother.calculateEstimatePose3(x(k))
        rotation = pose.rotation().matrix()
        self._last = Estimate(rotation, np.array(pose.translation()), np.array(smoother.calculateEstimateVector(v(k))),
                              body_to_state_covariance(rotation, joint), bias)  # fmt: skip
        self._velocity = self._last.velocity_m_s
        return self._last
