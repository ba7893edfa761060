"""A tightly coupled tracking filter: a frame's bearings (not its fix) update a pose-and-velocity state.

:class:`PoseTracker` keeps a factor graph in GTSAM's incremental fixed-lag smoother (iSAM2 over the
last ``lag_s`` seconds, older states marginalised): at every frame one state (pose ``X``, velocity
``V``; with an IMU also its biases ``B``), the frame's bearings as one factor
(:func:`optiloc.track.factors.bearing_factor`), and a motion factor to the frame before:

* without an IMU, white-noise acceleration (constant velocity, :func:`~optiloc.track.factors.velocity_factor`)
  and a random walk of the orientation (``turn_density``);
* with an IMU, its samples between the two frames preintegrated on the manifold
  (``gtsam.PreintegratedCombinedMeasurements``, Forster et al. 2017) with the biases' random walk.

Before a bearing is used it is gated: its error at the predicted pose against its predicted covariance
(the state's, grown by the motion model, plus its own) must pass a chi-square test with 2 degrees of
freedom at ``gate_probability``; a reflection or a misnamed beacon fails and is listed in
``rejected_ids``. A frame with no bearing left is coasted through (status ``coasting``, the covariance
grows with the motion model). The filter has diverged when, for ``diverged_frames`` frames in a row,
at least three bearings were offered and more than half were gated out while a single-epoch pose
(:func:`optiloc.solve.pose`) of the same bearings is consistent: it restarts from that pose (status
``reinitialised``). It starts at the first frame whose single-epoch pose is consistent; frames before
have status ``waiting`` and no pose.

The result at each frame (:class:`TrackState`) is the causal estimate: that frame's state given the
frames up to it. :func:`smooth` gives every frame's state given all frames (a batch solve of the whole
graph, for offline files).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Any

import gtsam
import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation
from scipy.stats import chi2

from optiloc.beacons import BeaconMap
from optiloc.bearings import Bearings
from optiloc.errors import InputError
from optiloc.geometry import tangent_basis
from optiloc.imu import ImuSamples
from optiloc.scene import Imu
from optiloc.solve import pose
from optiloc.track.factors import bearing_errors, bearing_factor, velocity_factor

__all__ = ["PoseTracker", "TrackSettings", "TrackState", "TrackStatus", "smooth"]

FloatArray = NDArray[np.float64]


class TrackStatus(enum.Enum):
    """What the tracker did at a frame."""

    TRACKING = "tracking"
    """At least one bearing passed its gate and updated the state."""
    COASTING = "coasting"
    """No bearing was used (none in view, or every one gated out): the motion model's prediction."""
    REINITIALISED = "reinitialised"
    """The state restarted from this frame's single-epoch pose (first frame, or the filter diverged)."""
    WAITING = "waiting"
    """No state yet: no frame so far had a consistent single-epoch pose. No position."""


@dataclass(frozen=True)
class TrackSettings:
    """The tracker's models and tests.

    Attributes
    ----------
    accel_density : float
        Spectral density of the white-noise acceleration without an IMU [(m/s^2)^2/Hz]: 2 suits a
        walking person or a cart (accelerations of about 1.5 m/s^2 over a second).
    turn_density : float
        Spectral density of the orientation's random walk without an IMU [rad^2/s].
    gate_probability : float
        A bearing whose error is less likely than this under its predicted covariance is rejected.
    lag_s : float
        States older than this are marginalised out of the causal filter [s].
    diverged_frames : int
        Frames in a row with most bearings gated out before the filter restarts.
    initial_speed_m_s : float
        Standard deviation of each velocity component at a (re)start [m/s].
    initial_accel_bias_m_s2, initial_gyro_bias_rad_s : float
        Standard deviation of each IMU bias component at a (re)start.
    """

    accel_density: float = 2.0
    turn_density: float = 0.05
    gate_probability: float = 1e-3
    lag_s: float = 0.25
    diverged_frames: int = 3
    initial_speed_m_s: float = 2.0
    initial_accel_bias_m_s2: float = 0.2
    initial_gyro_bias_rad_s: float = 0.02

    def __post_init__(self) -> None:
        for name in ("accel_density", "turn_density", "lag_s", "initial_speed_m_s", "initial_accel_bias_m_s2",
                     "initial_gyro_bias_rad_s"):  # fmt: skip
            value = getattr(self, name)
            if not (math.isfinite(value) and 0 < value < 1e6):
                raise InputError(f"track settings: {name} must be a positive number, got {value!r}")
        if not (0 < self.gate_probability < 1):
            raise InputError(f"track settings: gate_probability must be in (0, 1), got {self.gate_probability!r}")
        if not (1 <= self.diverged_frames <= 1000):
            raise InputError(f"track settings: diverged_frames must be in [1, 1000], got {self.diverged_frames!r}")


@dataclass(frozen=True)
class TrackState:
    """The tracker's estimate at one frame.

    Attributes
    ----------
    time_s : float
    status : TrackStatus
    position_m : ndarray, shape (3,)
        Global [m]; NaN while ``waiting``.
    rotation : Rotation or None
        Body to global.
    velocity_m_s : ndarray, shape (3,)
        Global [m/s].
    covariance : ndarray, shape (9, 9)
        Of ``(x, y, z, rx, ry, rz, vx, vy, vz)``: position [m], a small rotation about the global axes
        [rad] and velocity [m/s], all in the global frame; its first 6x6 block is ROS's
        ``PoseWithCovariance`` order.
    used_ids, rejected_ids : tuple of str
        Bearings that updated the state, and those its gate refused.
    """

    time_s: float
    status: TrackStatus
    position_m: FloatArray
    rotation: Rotation | None
    velocity_m_s: FloatArray
    covariance: FloatArray
    used_ids: tuple[str, ...] = ()
    rejected_ids: tuple[str, ...] = ()

    @property
    def has_pose(self) -> bool:
        return self.status is not TrackStatus.WAITING


def _waiting(time_s: float, rejected: tuple[str, ...] = ()) -> TrackState:
    nan3 = np.full(3, math.nan)
    return TrackState(time_s, TrackStatus.WAITING, nan3, None, nan3.copy(), np.full((9, 9), math.nan), (), rejected)


@dataclass
class _Graph:
    """Everything added so far, kept for :func:`smooth`: factors, first values, the frames' times."""

    factors: Any = field(default_factory=gtsam.NonlinearFactorGraph)
    values: Any = field(default_factory=gtsam.Values)
    times_s: list[float] = field(default_factory=list)
    starts: list[int] = field(default_factory=list)
    """Frames at which the state restarted (the graph is cut there)."""


class PoseTracker:
    """The tracking filter (module notes); :meth:`update` once per frame, in time order.

    Parameters
    ----------
    beacons : BeaconMap
    settings : TrackSettings, optional
    imu : ImuSamples, optional
        The IMU's samples (its clock the frames'); frames outside their span use the motion model.
    imu_spec : Imu, optional
        The IMU's noise densities, bias walks and mounting (default: the ``walk`` scene's consumer
        MEMS figures); its ``misalignment_deg`` turns the IMU's axes into the camera's.
    keep_graph : bool
        Keep every factor for :func:`smooth` (memory grows with the run).
    """

    def __init__(self, beacons: BeaconMap, settings: TrackSettings | None = None, *, imu: ImuSamples | None = None,
                 imu_spec: Imu | None = None, keep_graph: bool = False) -> None:  # fmt: skip
        self.beacons = beacons
        self.settings = settings or TrackSettings()
        self.imu = imu
        self._imu_params = _imu_params(imu_spec or _CONSUMER_IMU) if imu is not None else None
        self._imu_spec = imu_spec or _CONSUMER_IMU
        self._gate = float(chi2.ppf(1.0 - self.settings.gate_probability, 2))
        self._smoother: Any = None
        self._frame = -1
        self._state: TrackState | None = None
        self._bias: Any = None
        self._suspect = 0
        self.graph: _Graph | None = _Graph() if keep_graph else None
        self.counts = {status: 0 for status in TrackStatus}
        self.rejected = 0
        """Bearings refused by the gate so far."""

    # ------------------------------------------------------------------------------ the frame loop

    def update(self, bearings: Bearings) -> TrackState:
        """The state at ``bearings.time_s`` given this frame's bearings (those of unknown beacons are
        ignored) and every frame before."""
        known = [k for k, name in enumerate(bearings.ids) if name in self.beacons.ids]
        ids = tuple(bearings.ids[k] for k in known)
        directions, sigma = bearings.directions[known], bearings.sigma_rad[known]
        time = bearings.time_s
        if self._state is not None and not time > self._state.time_s:
            raise InputError(f"track: frame time {time:g} s does not follow {self._state.time_s:g} s")
        if self._state is None or not self._state.has_pose:
            state = self._start(ids, directions, sigma, time)
        else:
            state = self._step(ids, directions, sigma, time)
        self._state = state
        self.counts[state.status] += 1
        self.rejected += len(state.rejected_ids)
        return state

    def _single_epoch(self, ids: tuple[str, ...], directions: FloatArray, sigma: FloatArray, time: float) -> Any:
        if len(ids) < 3:
            return None
        fix = pose(Bearings(ids, directions, sigma, time), self.beacons)
        return fix if fix.status.consistent and fix.orientation is not None else None

    def _start(self, ids: tuple[str, ...], directions: FloatArray, sigma: FloatArray, time: float) -> TrackState:
        fix = self._single_epoch(ids, directions, sigma, time)
        if fix is None:
            return _waiting(time)
        settings = self.settings
        self._frame += 1
        k = self._frame
        params = gtsam.ISAM2Params()
        # QR: an IMU step between frames is far stiffer (1e-6 m) than a bearing; Cholesky loses it
        params.setFactorization("QR")
        self._smoother = gtsam.IncrementalFixedLagSmoother(settings.lag_s, params)
        factors, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
        start = gtsam.Pose3(gtsam.Rot3(fix.orientation.as_matrix()), fix.position_m)
        # a loose prior: the frame's own bearings (its factor below) give the real information
        factors.add(gtsam.PriorFactorPose3(_x(k), start, gtsam.noiseModel.Isotropic.Sigma(6, 1.0)))
        speed = gtsam.noiseModel.Isotropic.Sigma(3, settings.initial_speed_m_s)
        factors.add(gtsam.PriorFactorVector(_v(k), np.zeros(3), speed))
        values.insert(_x(k), start)
        values.insert(_v(k), np.zeros(3))
        if self.imu is not None:
            spread = np.r_[np.full(3, settings.initial_accel_bias_m_s2), np.full(3, settings.initial_gyro_bias_rad_s)]
            self._bias = gtsam.imuBias.ConstantBias()
            factors.add(gtsam.PriorFactorConstantBias(_b(k), self._bias, gtsam.noiseModel.Diagonal.Sigmas(spread)))
            values.insert(_b(k), self._bias)
        factors.add(bearing_factor(_x(k), directions, self.beacons.positions_of(ids), sigma))
        if self.graph is not None:
            self.graph.starts.append(k)
        self._suspect = 0
        return self._solve(factors, values, time, TrackStatus.REINITIALISED, ids, ())

    def _step(self, ids: tuple[str, ...], directions: FloatArray, sigma: FloatArray, time: float) -> TrackState:
        previous = self._state
        assert previous is not None
        assert previous.rotation is not None
        k = self._frame + 1
        step = time - previous.time_s
        factors, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
        predicted, growth = self._motion(factors, k, previous, step)
        values.insert(_x(k), predicted.pose())
        values.insert(_v(k), predicted.velocity())
        if self.imu is not None:
            values.insert(_b(k), self._bias)
        beacons = self.beacons.positions_of(ids)
        passed = self._gated(predicted.pose(), growth, directions, beacons, sigma)
        used = tuple(name for name, ok in zip(ids, passed, strict=True) if ok)
        rejected = tuple(name for name, ok in zip(ids, passed, strict=True) if not ok)
        if len(ids) >= 3 and len(rejected) * 2 > len(ids):
            self._suspect += 1
            if self._suspect >= self.settings.diverged_frames:
                restarted = self._start(ids, directions, sigma, time)
                if restarted.has_pose:
                    return restarted
        else:
            self._suspect = 0
        if used:
            factors.add(bearing_factor(_x(k), directions[passed], beacons[passed], sigma[passed]))
        self._frame = k
        status = TrackStatus.TRACKING if used else TrackStatus.COASTING
        return self._solve(factors, values, time, status, used, rejected)

    def _motion(self, factors: Any, k: int, previous: TrackState, step: float) -> tuple[Any, FloatArray]:
        """Add the motion factor from frame ``k - 1`` to ``k``; the predicted state and the growth of
        the pose's covariance ``(6, 6)`` (GTSAM's tangent order, body frame)."""
        settings = self.settings
        assert previous.rotation is not None
        last = gtsam.NavState(gtsam.Rot3(previous.rotation.as_matrix()), previous.position_m, previous.velocity_m_s)
        rotation = previous.rotation.as_matrix()
        measurements = self._preintegrated(previous.time_s, previous.time_s + step)
        if measurements is not None:
            factors.add(gtsam.CombinedImuFactor(_x(k - 1), _v(k - 1), _x(k), _v(k), _b(k - 1), _b(k), measurements))
            predicted = measurements.predict(last, self._bias)
            cov = measurements.preintMeasCov()  # (15, 15): rotation, position, velocity, biases
            growth = np.zeros((6, 6))
            growth[:3, :3], growth[3:, 3:] = cov[:3, :3], cov[3:6, 3:6]
            return predicted, growth
        if self.imu is not None:  # outside the IMU's span: the biases hold, loosely
            walk = np.r_[np.full(3, self._imu_spec.accel_bias_walk), np.full(3, self._imu_spec.gyro_bias_walk)]
            noise = gtsam.noiseModel.Diagonal.Sigmas(np.maximum(walk, 1e-6) * math.sqrt(step))
            factors.add(gtsam.BetweenFactorConstantBias(_b(k - 1), _b(k), gtsam.imuBias.ConstantBias(), noise))
        factors.add(velocity_factor((_x(k - 1), _x(k)), (_v(k - 1), _v(k)), step, settings.accel_density))
        turn = math.sqrt(settings.turn_density * step)
        # the orientation's random walk; the translation is left to the velocity factor (a loose 1 km)
        noise = gtsam.noiseModel.Diagonal.Sigmas(np.r_[np.full(3, turn), np.full(3, 1e3)])
        factors.add(gtsam.BetweenFactorPose3(_x(k - 1), _x(k), gtsam.Pose3(), noise))
        predicted = gtsam.NavState(last.attitude(), previous.position_m + previous.velocity_m_s * step,
                                   previous.velocity_m_s)  # fmt: skip
        growth = np.zeros((6, 6))
        growth[:3, :3] = turn**2 * np.eye(3)
        # position: the velocity's uncertainty carried over the step, and the acceleration noise's own
        spread = previous.covariance[6:, 6:] * step**2 + settings.accel_density * step**3 / 3 * np.eye(3)
        growth[3:, 3:] = rotation.T @ spread @ rotation
        return predicted, growth

    def _preintegrated(self, start: float, end: float) -> Any:
        """The IMU's samples over ``[start, end]`` [s] preintegrated (each piece between sample times at
        the rates interpolated at its middle), or None if they do not cover it."""
        imu = self.imu
        if imu is None or self._imu_params is None or start < imu.times_s[0] or end > imu.times_s[-1]:
            return None
        inside = imu.times_s[(imu.times_s > start) & (imu.times_s < end)]
        edges = np.concatenate([[start], inside, [end]])
        middles = 0.5 * (edges[:-1] + edges[1:])
        gyro = np.column_stack([np.interp(middles, imu.times_s, imu.gyro_rad_s[:, j]) for j in range(3)])
        accel = np.column_stack([np.interp(middles, imu.times_s, imu.accel_m_s2[:, j]) for j in range(3)])
        measurements = gtsam.PreintegratedCombinedMeasurements(self._imu_params, self._bias)
        for a, w, dt in zip(accel, gyro, np.diff(edges), strict=True):
            measurements.integrateMeasurement(a, w, float(dt))
        return measurements

    def _gated(self, predicted: Any, growth: FloatArray, directions: FloatArray, beacons: FloatArray,
               sigma: FloatArray) -> NDArray[np.bool_]:  # fmt: skip
        """Which bearings pass the chi-square gate at the predicted pose."""
        if len(directions) == 0:
            return np.zeros(0, dtype=bool)
        assert self._state is not None
        covariance = _body_covariance(self._state) + growth
        e1, e2 = tangent_basis(directions)
        errors, jacobian = bearing_errors(predicted, beacons, np.stack([e1, e2], axis=1), jacobian=True)
        assert jacobian is not None
        h = jacobian.reshape(-1, 2, 6)
        innovation = h @ covariance @ h.transpose(0, 2, 1) + (sigma**2)[:, None, None] * np.eye(2)
        e = errors.reshape(-1, 2, 1)
        distance = (e.transpose(0, 2, 1) @ np.linalg.solve(innovation, e)).reshape(-1)
        return np.asarray(distance <= self._gate)

    def _solve(self, factors: Any, values: Any, time: float, status: TrackStatus, used: tuple[str, ...],
               rejected: tuple[str, ...]) -> TrackState:  # fmt: skip
        k = self._frame
        stamps = gtsam.FixedLagSmootherKeyTimestampMap()
        for key in values.keys():  # noqa: SIM118  # gtsam.Values is not iterable
            stamps.insert((key, time))
        self._smoother.update(factors, values, stamps)
        if self.graph is not None:
            self.graph.factors.push_back(factors)
            self.graph.values.insert(values)
            self.graph.times_s.append(time)
        smoother = self._smoother
        if self.imu is not None:
            self._bias = smoother.calculateEstimateConstantBias(_b(k))
        keys = gtsam.KeyVector([_x(k), _v(k)])
        joint = smoother.getISAM2().jointMarginalCovariance(keys).fullMatrix()
        estimate, velocity = smoother.calculateEstimatePose3(_x(k)), smoother.calculateEstimateVector(_v(k))
        return _state(time, status, estimate, velocity, joint, used, rejected)


def smooth(tracker: PoseTracker, states: list[TrackState]) -> list[TrackState]:
    """Every frame's state given all frames (the tracker made with ``keep_graph=True``): the whole graph
    solved by Levenberg-Marquardt from the causal estimates, the covariances from its marginals.

    ``states`` are the tracker's, in order; waiting frames stay as they were.
    """
    graph = tracker.graph
    if graph is None:
        raise InputError("smooth: the tracker was made without keep_graph=True")
    tracking = [s for s in states if s.has_pose]
    if len(tracking) != len(graph.times_s):
        raise InputError(f"smooth: {len(tracking)} states with a pose but the graph has {len(graph.times_s)} frames")
    if not tracking:
        return list(states)
    initial = gtsam.Values(graph.values)  # the biases' first values; the poses from the causal run
    for k, state in enumerate(tracking):
        assert state.rotation is not None
        initial.update(_x(k), gtsam.Pose3(gtsam.Rot3(state.rotation.as_matrix()), state.position_m))
        initial.update(_v(k), state.velocity_m_s)
    result = _gauss_newton(graph.factors, initial)
    marginals = gtsam.Marginals(graph.factors, result)
    smoothed, k = [], 0
    for state in states:
        if not state.has_pose:
            smoothed.append(state)
            continue
        keys = gtsam.KeyVector([_x(k), _v(k)])
        joint = marginals.jointMarginalCovariance(keys).fullMatrix()
        smoothed.append(_state(state.time_s, state.status, result.atPose3(_x(k)), result.atVector(_v(k)), joint,
                               state.used_ids, state.rejected_ids))  # fmt: skip
        k += 1
    return smoothed


# ---------------------------------------------------------------------------------- helpers


def _gauss_newton(factors: Any, values: Any, max_iterations: int = 10, tolerance: float = 1e-6) -> Any:
    """Gauss-Newton from a good start (the causal estimates): until the error falls by less than
    ``tolerance`` of itself, or rises (the last better values are kept).

    GTSAM's own optimizers take the same steps here in 1.9 s for 600 frames where this loop takes
    0.25 s (the time is spent inside GTSAM, not in the Python factors).
    """
    error = factors.error(values)
    for _ in range(max_iterations):
        candidate = values.retract(factors.linearize(values).optimize())
        new = factors.error(candidate)
        if new > error:
            break
        values, improvement, error = candidate, error - new, new
        if improvement <= tolerance * error:
            break
    return values


def _x(k: int) -> int:
    return int(gtsam.symbol("x", k))


def _v(k: int) -> int:
    return int(gtsam.symbol("v", k))


def _b(k: int) -> int:
    return int(gtsam.symbol("b", k))


_CONSUMER_IMU = Imu(gyro_noise_density=1.7e-4, accel_noise_density=2.0e-3, gyro_bias_walk=2.0e-5,
                    accel_bias_walk=3.0e-3)  # fmt: skip


def _imu_params(spec: Imu) -> Any:
    params = gtsam.PreintegrationCombinedParams.MakeSharedU(spec.gravity_m_s2)
    # a noiseless log still gets a little: GTSAM needs positive-definite covariances
    params.setGyroscopeCovariance(max(spec.gyro_noise_density, 1e-6) ** 2 * np.eye(3))
    params.setAccelerometerCovariance(max(spec.accel_noise_density, 1e-5) ** 2 * np.eye(3))
    params.setBiasOmegaCovariance(max(spec.gyro_bias_walk, 1e-7) ** 2 * np.eye(3))
    params.setBiasAccCovariance(max(spec.accel_bias_walk, 1e-6) ** 2 * np.eye(3))
    params.setIntegrationCovariance(1e-10 * np.eye(3))
    mounting = Rotation.from_euler("xyz", spec.misalignment_deg, degrees=True)  # IMU axes in the camera's
    params.setBodyPSensor(gtsam.Pose3(gtsam.Rot3(mounting.as_matrix()), np.zeros(3)))
    return params


def _state(time: float, status: TrackStatus, estimate: Any, velocity: FloatArray, joint: FloatArray,
           used: tuple[str, ...], rejected: tuple[str, ...]) -> TrackState:  # fmt: skip
    """A state from GTSAM's: its joint covariance ``(9, 9)`` of ``[w, v]`` (body) and the velocity
    turned to :class:`TrackState`'s global ``(position, rotation, velocity)``."""
    rotation = estimate.rotation().matrix()
    jacobian = np.zeros((9, 9))
    jacobian[0:3, 3:6] = rotation  # position: R v
    jacobian[3:6, 0:3] = rotation  # global small rotation: R w
    jacobian[6:9, 6:9] = np.eye(3)
    covariance = jacobian @ joint @ jacobian.T
    covariance = 0.5 * (covariance + covariance.T)
    position = np.array(estimate.translation())
    return TrackState(time, status, position, Rotation.from_matrix(rotation), np.array(velocity, dtype=np.float64),
                      covariance, used, rejected)  # fmt: skip


def _body_covariance(state: TrackState) -> FloatArray:
    """A state's pose covariance back in GTSAM's tangent order and body frame ``(6, 6)``."""
    assert state.rotation is not None
    rotation = state.rotation.as_matrix()
    jacobian = np.zeros((6, 6))
    jacobian[0:3, 3:6] = rotation.T  # w = R^T (global rotation)
    jacobian[3:6, 0:3] = rotation.T  # v = R^T (position)
    return np.asarray(jacobian @ state.covariance[:6, :6] @ jacobian.T)
