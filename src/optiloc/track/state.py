"""What the tracker estimates and reports: its settings, each frame's state and status."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import gtsam
import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from optiloc.errors import InputError

__all__ = [
    "Estimate",
    "Linearised",
    "TrackSettings",
    "TrackState",
    "TrackStatus",
    "body_to_state_covariance",
    "pose_covariance_to_body",
    "waiting",
]

FloatArray = NDArray[np.float64]
Linearised = tuple[FloatArray, FloatArray, FloatArray]
"""A frame's bearings linearised at a pose: their normal axes ``(n, 2, 3)``, errors ``(2n,)`` and
Jacobian ``(2n, 6)`` (:func:`optiloc.track.factors.bearing_errors`)."""


class TrackStatus(enum.Enum):
    """What the tracker did at a frame."""

    TRACKING = "tracking"
    """At least one bearing passed its gate and updated the state."""
    COASTING = "coasting"
    """No bearing was used (none in view, or every one gated out): the motion model's prediction."""
    REINITIALISED = "reinitialised"
    """The state restarted from this frame's single-epoch pose: the first frame, a diverged filter, or
    a lost track (its 3D sigma beyond ``lost_sigma_m``)."""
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
        The ``graph`` estimator's window: states older than this are marginalised out [s].
    diverged_frames : int
        Frames in a row with most bearings gated out before the filter restarts.
    systematic_sigma_rad : float
        The part of each bearing's sigma that is systematic [rad] (a camera's calibration: the same
        error frame after frame, which no filter averages away). Its single-epoch covariance at the
        frame's geometry is added to the filter's (a consider covariance, Schmidt's): to the states
        reported and to the gate. 0: the bearings' errors are independent from frame to frame.
    lost_sigma_m : float
        A state whose 3D position standard deviation exceeds this [m] has lost the track (it coasted
        too long): bearings no longer update it (linearised that far off they would mislead it), and
        it restarts at the first frame with a consistent single-epoch pose.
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
    systematic_sigma_rad: float = 0.0
    lost_sigma_m: float = 0.25
    initial_speed_m_s: float = 2.0
    initial_accel_bias_m_s2: float = 0.2
    initial_gyro_bias_rad_s: float = 0.02

    def __post_init__(self) -> None:
        for name in ("accel_density", "turn_density", "lag_s", "lost_sigma_m", "initial_speed_m_s",
                     "initial_accel_bias_m_s2", "initial_gyro_bias_rad_s", "systematic_sigma_rad",
                     "gate_probability", "diverged_frames"):  # fmt: skip
            if not isinstance(getattr(self, name), int | float) or isinstance(getattr(self, name), bool):
                raise InputError(f"track settings: {name} must be a number, got {getattr(self, name)!r}")
        for name in ("accel_density", "turn_density", "lag_s", "lost_sigma_m", "initial_speed_m_s",
                     "initial_accel_bias_m_s2", "initial_gyro_bias_rad_s"):  # fmt: skip
            value = getattr(self, name)
            if not (math.isfinite(value) and 0 < value < 1e6):
                raise InputError(f"track settings: {name} must be a positive number, got {value!r}")
        if not (math.isfinite(self.systematic_sigma_rad) and 0 <= self.systematic_sigma_rad < 1):
            raise InputError(
                f"track settings: systematic_sigma_rad must be in [0, 1), got {self.systematic_sigma_rad!r}"
            )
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
    latency_s : float
        The causal filter's time from the frame's bearings to this state [s] (NaN where not measured:
        a smoothed state).
    """

    time_s: float
    status: TrackStatus
    position_m: FloatArray
    rotation: Rotation | None
    velocity_m_s: FloatArray
    covariance: FloatArray
    used_ids: tuple[str, ...] = ()
    rejected_ids: tuple[str, ...] = ()
    latency_s: float = math.nan

    @property
    def has_pose(self) -> bool:
        return self.status is not TrackStatus.WAITING


def waiting(time_s: float, rejected: tuple[str, ...] = ()) -> TrackState:
    """A frame with no state yet."""
    nan3 = np.full(3, math.nan)
    return TrackState(time_s, TrackStatus.WAITING, nan3, None, nan3.copy(), np.full((9, 9), math.nan), (), rejected)


@dataclass(frozen=True)
class Estimate:
    """An estimator's state after a frame: pose, velocity, their covariance in :class:`TrackState`'s
    order and frame, and the IMU's biases (accelerometer, gyro; IMU axes) if it has one."""

    rotation: FloatArray
    """(3, 3) body to global."""
    position_m: FloatArray
    velocity_m_s: FloatArray
    covariance: FloatArray
    bias: FloatArray | None = None

    def state(self, time_s: float, status: TrackStatus, used: tuple[str, ...], rejected: tuple[str, ...],
              systematic: FloatArray | None = None) -> TrackState:  # fmt: skip
        """The state reported, with a systematic error's pose covariance ``(6, 6)`` (GTSAM's order, body
        frame) added to its own, if given."""
        covariance = 0.5 * (self.covariance + self.covariance.T)
        if systematic is not None:
            covariance = covariance.copy()
            covariance[:6, :6] += body_to_state_covariance(self.rotation, systematic)
        # through GTSAM's quaternion: scipy's from_matrix re-orthogonalises, at 8x the cost
        rotation = Rotation.from_quat(gtsam.Rot3(self.rotation).toQuaternion().coeffs())  # type: ignore[attr-defined]
        return TrackState(time_s, status, self.position_m.copy(), rotation, self.velocity_m_s.copy(), covariance,
                          used, rejected)  # fmt: skip


def pose_covariance_to_body(rotation: FloatArray, covariance: FloatArray) -> FloatArray:
    """A :class:`TrackState` covariance's pose block ``(x, y, z, rx, ry, rz)``, global, in GTSAM's
    tangent order and body frame ``(w, v)`` (a pose perturbed as ``X Exp([w, v])``)."""
    turn = np.zeros((6, 6))
    turn[0:3, 3:6] = rotation.T  # w = R^T (global rotation)
    turn[3:6, 0:3] = rotation.T  # v = R^T (position)
    return np.asarray(turn @ covariance[:6, :6] @ turn.T)


def body_to_state_covariance(rotation: FloatArray, joint: FloatArray) -> FloatArray:
    """The inverse of :func:`pose_covariance_to_body`: ``(w, v)`` ``(6, 6)`` or ``(w, v, velocity)``
    ``(9, 9)`` in :class:`TrackState`'s order and frame."""
    size = len(joint)
    turn = np.zeros((size, size))
    turn[0:3, 3:6] = rotation  # position: R v
    turn[3:6, 0:3] = rotation  # global small rotation: R w
    if size == 9:
        turn[6:9, 6:9] = np.eye(3)
    return np.asarray(turn @ joint @ turn.T)
