"""A tightly coupled tracking filter: each frame's bearings (not its fix) update a pose-and-velocity state.

:class:`PoseTracker` runs one of two estimators on the same models (:mod:`optiloc.track.motion`):
``ekf`` (:class:`optiloc.track.ekf.KalmanEstimator`, the default: an iterated error-state EKF) or
``graph`` (:class:`optiloc.track.graph.GraphEstimator`, GTSAM's iSAM2 fixed-lag smoother). Both give
the causal estimate: each frame's state given the frames up to it. ``optiloc bench --only track``
measures them side by side (DESIGN.md records the choice).

Before a bearing is used it is gated: its error at the predicted pose against its predicted covariance
(the state's, grown by the motion model, with the systematic part's consider covariance, plus its own)
must pass a chi-square test with 2 degrees of
freedom at ``gate_probability``; a reflection or a misnamed beacon fails and is listed in
``rejected_ids``. A frame with no bearing left is coasted through (status ``coasting``; the covariance
grows with the motion model). The filter has diverged when, for ``diverged_frames`` frames in a row,
at least three bearings were offered and more than half were gated out while a single-epoch pose
(:func:`optiloc.solve.pose`) of the same bearings is consistent: it restarts from that pose (status
``reinitialised``). It starts at the first frame whose single-epoch pose is consistent (with an IMU,
an ambiguous one is resolved by the accelerometer's up direction:
:func:`optiloc.solve.gravity.pose_with_gravity`); frames before have status ``waiting`` and no pose.

A rolling shutter's bearings are taken at their rows' times: given those offsets, each frame's bearings
are carried to the frame's time (:func:`optiloc.track.motion.carried_to_frame`) by the predicted
velocity and, with an IMU, its angular rate less the estimated gyro bias. Without one the orientation
is held over the readout: the constant-velocity model has no angular rate, and the difference of
consecutive states' orientations, tried, was noisier than none (on 10 s of the walk with a 4.2 ms
readout, mean error 25.5-26.1 mm against 21.3-21.7 mm holding it, at frames with 4 or more beacons).

:func:`smooth` gives every frame's state given all frames: the whole run as one GTSAM factor graph
(the same factors as the ``graph`` estimator's), solved from the causal estimates.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from time import perf_counter
from typing import Any, Literal

import gtsam
import numpy as np
from numpy.typing import NDArray
from scipy.stats import chi2

from optiloc.beacons import BeaconMap
from optiloc.bearings import Bearings
from optiloc.errors import InputError
from optiloc.imu import ImuSamples
from optiloc.scene import Imu
from optiloc.solve import FixStatus, pose
from optiloc.solve.gravity import pose_with_gravity
from optiloc.track.ekf import KalmanEstimator
from optiloc.track.factors import bearing_errors, bearing_factor, normal_axes
from optiloc.track.graph import GraphEstimator, b, imu_params, motion_factors, start_factors, v, x
from optiloc.track.motion import CONSUMER_IMU, ImuModel, carried_to_frame
from optiloc.track.state import (
    Estimate,
    Linearised,
    TrackSettings,
    TrackState,
    TrackStatus,
    body_to_state_covariance,
    waiting,
)

__all__ = ["ESTIMATORS", "PoseTracker", "smooth"]

FloatArray = NDArray[np.float64]
ESTIMATORS = {"ekf": KalmanEstimator, "graph": GraphEstimator}
"""The tracker's estimators by name."""


@dataclass(frozen=True)
class _Frame:
    """What a frame gave the tracker, kept for :func:`smooth`."""

    time_s: float
    start: bool
    """The state (re)started here."""
    directions: FloatArray
    beacons_m: FloatArray
    sigma_rad: FloatArray
    estimate: Estimate
    systematic: FloatArray | None
    """The consider covariance reported with the frame (:meth:`PoseTracker._consider`)."""


@dataclass
class _History:
    frames: list[_Frame] = field(default_factory=list)


class PoseTracker:
    """The tracking filter (module notes); :meth:`update` once per frame, in time order.

    Parameters
    ----------
    beacons : BeaconMap
    settings : TrackSettings, optional
    imu : ImuSamples, optional
        The IMU's samples on the frames' clock; frames outside their span use the constant-velocity
        model.
    imu_spec : Imu, optional
        The IMU's noise densities, bias walks and mounting (default: a consumer MEMS IMU's,
        :data:`optiloc.track.motion.CONSUMER_IMU`).
    estimator : {"ekf", "graph"}
    keep_history : bool
        Keep every frame's bearings for :func:`smooth` (memory grows with the run).
    """

    def __init__(self, beacons: BeaconMap, settings: TrackSettings | None = None, *, imu: ImuSamples | None = None,
                 imu_spec: Imu | None = None, estimator: Literal["ekf", "graph"] = "ekf",
                 keep_history: bool = False) -> None:  # fmt: skip
        if estimator not in ESTIMATORS:
            raise InputError(f"estimator: expected one of {', '.join(ESTIMATORS)}, got {estimator!r}")
        self.beacons = beacons
        self.settings = settings or TrackSettings()
        self.imu = ImuModel(_checked(imu), imu_spec or CONSUMER_IMU) if imu is not None else None
        self.estimator = estimator
        self._gate = float(chi2.ppf(1.0 - self.settings.gate_probability, 2))
        self._filter: Any = None
        self._state: TrackState | None = None
        self._suspect = 0
        self._systematic: FloatArray | None = None
        self.history: _History | None = _History() if keep_history else None
        self.counts = {status: 0 for status in TrackStatus}
        self.rejected = 0
        """Bearings refused by the gate so far."""
        self.latencies_s: list[float] = []
        """Each frame's time from its bearings to its state [s]: the causal filter's latency."""
        self._bias: FloatArray | None = None

    def update(self, bearings: Bearings, offsets_s: FloatArray | None = None) -> TrackState:
        """The state at ``bearings.time_s`` given this frame's bearings (those of unknown beacons are
        ignored) and every frame before; ``offsets_s`` ``(n,)``: each bearing's time after the frame's
        [s] (a rolling shutter's row times, :meth:`optiloc.camera.CameraModel.row_times_s`; module notes)."""
        started = perf_counter()
        known = [k for k, name in enumerate(bearings.ids) if name in self.beacons.ids]
        ids = tuple(bearings.ids[k] for k in known)
        directions, sigma = bearings.directions[known], bearings.sigma_rad[known]
        time = bearings.time_s
        if self._state is not None and not time > self._state.time_s:
            raise InputError(f"track: frame time {time:g} s does not follow {self._state.time_s:g} s")
        offsets = _offsets(offsets_s, len(bearings.ids))[known]
        if self._state is None or not self._state.has_pose:
            state = self._start(ids, directions, sigma, time)
        else:
            state = self._step(ids, directions, sigma, time, offsets)
        state = replace(state, latency_s=perf_counter() - started)
        self._state = state
        self.counts[state.status] += 1
        self.rejected += len(state.rejected_ids)
        self.latencies_s.append(state.latency_s)
        return state

    def _start(self, ids: tuple[str, ...], directions: FloatArray, sigma: FloatArray, time: float) -> TrackState:
        if len(ids) < 3:
            return waiting(time)
        bearings = Bearings(ids, directions, sigma, time)
        fix = pose(bearings, self.beacons)
        if fix.status is FixStatus.AMBIGUOUS and self.imu is not None and self.imu.covers(time, time):
            # the accelerometer's reading (the body's up, near rest) fixes the tilt: most such poses resolve
            aided = pose_with_gravity(bearings, self.beacons, self.imu.mounting @ self.imu.accel_at(time))
            fix = aided if aided.status.consistent else fix
        if not fix.status.consistent or fix.orientation is None:
            return waiting(time)
        kind = ESTIMATORS[self.estimator]
        self._filter = kind(self.settings, self.imu, fix.orientation.as_matrix(), fix.position_m, time)
        self._suspect = 0
        self._systematic = None
        beacons = self.beacons.positions_of(ids)
        return self._record(time, True, directions, beacons, sigma, TrackStatus.REINITIALISED, ids, ())

    def _step(self, ids: tuple[str, ...], directions: FloatArray, sigma: FloatArray, time: float,
              offsets: FloatArray) -> TrackState:  # fmt: skip
        predicted, covariance = self._filter.predict(time)
        # lost (the filter's own covariance, not the systematic part that no frame removes): restart or coast
        if float(np.trace(covariance[3:, 3:])) > self.settings.lost_sigma_m**2:
            if len(ids) >= 3:
                restarted = self._start(ids, directions, sigma, time)
                if restarted.has_pose:
                    return restarted
            none = np.zeros((0, 3))
            return self._record(time, False, none, none, np.zeros(0), TrackStatus.COASTING, (), ())
        beacons = self.beacons.positions_of(ids)
        if np.any(offsets):
            directions, beacons = carried_to_frame(directions, beacons, offsets, self._filter.velocity_m_s,
                                                   self._turn_rate(time))  # fmt: skip
        if self._systematic is not None:
            covariance = covariance + self._systematic
        passed, linearised = self._gated(predicted, covariance, directions, beacons, sigma)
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
        status = TrackStatus.TRACKING if used else TrackStatus.COASTING
        axes, errors, jacobian = linearised
        kept = (
            axes[passed],
            errors.reshape(-1, 2)[passed].reshape(-1),
            jacobian.reshape(-1, 2, 6)[passed].reshape(-1, 6),
        )
        return self._record(time, False, directions[passed], beacons[passed], sigma[passed], status, used, rejected,
                            kept)  # fmt: skip

    def _turn_rate(self, time: float) -> FloatArray:
        """The body's angular rate at ``time`` [rad/s]: the IMU's less its estimated gyro bias, else zero
        (module notes)."""
        imu = self.imu
        if imu is None or self._bias is None or not imu.covers(time, time):
            return np.zeros(3)
        return imu.mounting @ (imu.rate_at(time) - self._bias[3:])

    def _record(self, time: float, start: bool, directions: FloatArray, beacons: FloatArray, sigma: FloatArray,
                status: TrackStatus, used: tuple[str, ...], rejected: tuple[str, ...],
                linearised: Linearised | None = None) -> TrackState:  # fmt: skip
        estimate: Estimate = self._filter.correct(directions, beacons, sigma, linearised)
        self._bias = estimate.bias
        if self.settings.systematic_sigma_rad > 0 and len(directions) >= 4:
            self._systematic = self._consider(estimate, directions, beacons, linearised)
        if self.history is not None:
            self.history.frames.append(_Frame(time, start, directions, beacons, sigma, estimate, self._systematic))
        return estimate.state(time, status, used, rejected, self._systematic)

    def _consider(self, estimate: Estimate, directions: FloatArray, beacons: FloatArray,
                  linearised: Linearised | None) -> FloatArray | None:  # fmt: skip
        """The pose covariance ``(6, 6)`` (GTSAM's order) a systematic error of every bearing gives one
        epoch of this geometry; with fewer than four bearings (three fix a pose exactly, often nearly
        singular: its covariance, thousands of times a filter's, says nothing of the frames before), or a
        geometry that does not fix the pose, the last one is kept (the systematic error of the beacons
        last seen, carried while coasting); a track that never sees four has none."""
        if linearised is None:
            at = gtsam.Pose3(gtsam.Rot3(estimate.rotation), estimate.position_m)
            jacobian = bearing_errors(at, beacons, normal_axes(directions), jacobian=True)[1]
        else:
            jacobian = linearised[2]
        assert jacobian is not None
        information = jacobian.T @ jacobian
        if np.linalg.cond(information) > 1e12:
            return self._systematic
        return np.asarray(np.linalg.inv(information) * self.settings.systematic_sigma_rad**2)

    def _gated(self, predicted: Any, covariance: FloatArray, directions: FloatArray, beacons: FloatArray,
               sigma: FloatArray) -> tuple[NDArray[np.bool_], Linearised]:  # fmt: skip
        """Which bearings pass the chi-square gate at the predicted pose (covariance in GTSAM's order),
        and the bearings linearised there."""
        axes = normal_axes(directions)
        errors, jacobian = bearing_errors(predicted, beacons, axes, jacobian=True)
        assert jacobian is not None
        if len(directions) == 0:
            return np.zeros(0, dtype=bool), (axes, errors, jacobian)
        h = jacobian.reshape(-1, 2, 6)
        s = h @ covariance @ h.transpose(0, 2, 1)
        a, c, d = s[:, 0, 0] + sigma**2, s[:, 0, 1], s[:, 1, 1] + sigma**2
        e = errors.reshape(-1, 2)
        # e^T S^-1 e of each 2x2 innovation covariance S = [[a, c], [c, d]], in closed form
        distance = (d * e[:, 0] ** 2 - 2 * c * e[:, 0] * e[:, 1] + a * e[:, 1] ** 2) / (a * d - c * c)
        return np.asarray(distance <= self._gate), (axes, errors, jacobian)


def _offsets(offsets_s: FloatArray | None, count: int) -> FloatArray:
    """Bearings' time offsets as the tracker takes them: ``(count,)``, finite, within a second."""
    if offsets_s is None:
        return np.zeros(count)
    offsets = np.asarray(offsets_s, dtype=np.float64)
    if offsets.shape != (count,) or not np.all(np.abs(offsets) <= 1.0):
        raise InputError(f"track: expected {count} time offsets within 1 s of the frame's, one per bearing")
    return offsets


def _checked(imu: ImuSamples) -> ImuSamples:
    """IMU samples as the filter needs them (what :func:`optiloc.imu.load_imu` checks of a file)."""
    times, gyro, accel = (np.asarray(a, dtype=np.float64) for a in (imu.times_s, imu.gyro_rad_s, imu.accel_m_s2))
    if times.ndim != 1 or len(times) < 2 or gyro.shape != (len(times), 3) or accel.shape != (len(times), 3):
        raise InputError("imu: expected at least two samples, times (n,) with rates and forces (n, 3)")
    if not (np.all(np.isfinite(times)) and np.all(np.isfinite(gyro)) and np.all(np.isfinite(accel))):
        raise InputError("imu: NaN or infinite samples")
    if np.any(np.diff(times) <= 0):
        raise InputError("imu: sample times must increase")
    return ImuSamples(times, gyro, accel)


def smooth(tracker: PoseTracker, states: list[TrackState]) -> list[TrackState]:
    """Every frame's state given all frames (the tracker made with ``keep_history=True``).

    The frames the tracker kept become one GTSAM graph: at each (re)start the priors of
    :func:`optiloc.track.graph.start_factors`, between frames :func:`~optiloc.track.graph.motion_factors`,
    and each frame's bearings that passed the gate. It is solved by Gauss-Newton from the causal
    estimates, the covariances from its marginals. ``states`` are the tracker's, in order; waiting
    frames stay as they were, statuses and ids too.
    """
    history = tracker.history
    if history is None:
        raise InputError("smooth: the tracker was made without keep_history=True")
    posed = [s for s in states if s.has_pose]
    if len(posed) != len(history.frames):
        raise InputError(f"smooth: {len(posed)} states with a pose but the tracker kept {len(history.frames)} frames")
    if not posed:
        return list(states)
    settings, imu = tracker.settings, tracker.imu
    params = imu_params(imu.spec) if imu is not None else None
    factors, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
    for k, frame in enumerate(history.frames):
        estimate = frame.estimate
        if frame.start:
            first, _ = start_factors(k, estimate.rotation, estimate.position_m, settings, imu is not None)
            factors.push_back(first)
        else:
            before = history.frames[k - 1]
            bias = _bias(before.estimate)
            step, _ = motion_factors(k, before.time_s, frame.time_s, settings, imu, params, bias)
            factors.push_back(step)
        if len(frame.directions):
            factors.add(bearing_factor(x(k), frame.directions, frame.beacons_m, frame.sigma_rad))
        values.insert(x(k), gtsam.Pose3(gtsam.Rot3(estimate.rotation), estimate.position_m))
        values.insert(v(k), estimate.velocity_m_s)
        if imu is not None:
            values.insert(b(k), _bias(estimate))
    result = _gauss_newton(factors, values)
    marginals = gtsam.Marginals(factors, result)
    smoothed, k = [], 0
    for state in states:
        if not state.has_pose:
            smoothed.append(state)
            continue
        joint = marginals.jointMarginalCovariance(gtsam.KeyVector([x(k), v(k)])).fullMatrix()
        pose_k = result.atPose3(x(k))
        rotation = pose_k.rotation().matrix()
        estimate = Estimate(rotation, np.array(pose_k.translation()), np.array(result.atVector(v(k))),
                            body_to_state_covariance(rotation, joint))  # fmt: skip
        systematic = history.frames[k].systematic
        smoothed.append(estimate.state(state.time_s, state.status, state.used_ids, state.rejected_ids, systematic))
        k += 1
    return smoothed


def _bias(estimate: Estimate) -> Any:
    """An estimate's IMU biases as GTSAM's (zero without an IMU)."""
    if estimate.bias is None:
        return gtsam.imuBias.ConstantBias()
    return gtsam.imuBias.ConstantBias(estimate.bias[:3], estimate.bias[3:])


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
