"""The tracker's motion models, shared by its two estimators (:mod:`optiloc.track.ekf`,
:mod:`optiloc.track.graph`) and the smoother: constant velocity, and an IMU's samples between frames.

Constant velocity: white-noise acceleration of spectral density ``q`` [(m/s^2)^2/Hz] moves position
and velocity over a step ``dt`` with the covariance ``q [[dt^3/3, dt^2/2], [dt^2/2, dt]]`` per axis
(Bar-Shalom, Li and Kirubarajan, section 6.2.2); the orientation random-walks with ``turn_density``
[rad^2/s] per axis.

The IMU: its samples are read between two times in pieces, cut at the sample times, each piece at the
rates interpolated linearly at its middle (so a frame between two samples gets a share of each).

A rolling shutter reads a frame's rows one after another: a spot's bearing is taken at its row's time,
not the frame's. :func:`carried_to_frame` moves such bearings to the frame's time by the motion over
the offset.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from optiloc.imu import ImuSamples
from optiloc.scene import Imu

__all__ = ["CONSUMER_IMU", "ImuModel", "carried_to_frame", "imu_densities", "mounting", "velocity_covariance"]

FloatArray = NDArray[np.float64]

CONSUMER_IMU = Imu(gyro_noise_density=1.7e-4, accel_noise_density=2.0e-3, gyro_bias_walk=2.0e-5,
                   accel_bias_walk=3.0e-3)  # fmt: skip
"""Noise densities of a consumer MEMS IMU (the ``walk`` scene's), for a log that comes without its own."""


@functools.lru_cache(maxsize=64)
def velocity_covariance(step_s: float, accel_density: float) -> FloatArray:
    """``(6, 6)`` covariance of the position and velocity change [m, m/s] over ``step_s`` under
    white-noise acceleration (module notes), ordered ``(x, y, z, vx, vy, vz)``; cached (frames come at
    a few steps), so read-only."""
    dt = step_s
    block = accel_density * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
    covariance = np.kron(block, np.eye(3))
    covariance.flags.writeable = False
    return covariance


def imu_densities(spec: Imu) -> tuple[float, float, float, float]:
    """The gyro's and accelerometer's noise densities and bias walks, each at least a little (1e-6,
    1e-5, 1e-7, 1e-6): a noiseless log still needs positive-definite covariances in both estimators."""
    return (max(spec.gyro_noise_density, 1e-6), max(spec.accel_noise_density, 1e-5),
            max(spec.gyro_bias_walk, 1e-7), max(spec.accel_bias_walk, 1e-6))  # fmt: skip


def mounting(spec: Imu) -> FloatArray:
    """``(3, 3)`` rotation of the IMU's axes into the camera's (``misalignment_deg``, roll-pitch-yaw)."""
    return np.asarray(Rotation.from_euler("xyz", spec.misalignment_deg, degrees=True).as_matrix())


@dataclass(frozen=True)
class ImuModel:
    """An IMU's samples and its noise model.

    Attributes
    ----------
    samples : ImuSamples
        On the frames' clock.
    spec : Imu
        Noise densities, bias walks, gravity and mounting.
    """

    samples: ImuSamples
    spec: Imu

    @property
    def mounting(self) -> FloatArray:
        return mounting(self.spec)

    @property
    def densities(self) -> tuple[float, float, float, float]:
        """Gyro and accelerometer noise densities and their bias walks (:func:`imu_densities`)."""
        return imu_densities(self.spec)

    def covers(self, start: float, end: float) -> bool:
        times = self.samples.times_s
        return bool(times[0] <= start and end <= times[-1])

    def accel_at(self, time_s: float) -> FloatArray:
        """The specific force at ``time_s`` [m/s^2] (IMU axes), interpolated between samples."""
        return _interpolated(self.samples.times_s, self.samples.accel_m_s2, time_s)

    def rate_at(self, time_s: float) -> FloatArray:
        """The angular rate at ``time_s`` [rad/s] (IMU axes), interpolated between samples."""
        return _interpolated(self.samples.times_s, self.samples.gyro_rad_s, time_s)

    def pieces(self, start: float, end: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Specific forces ``(m, 3)`` [m/s^2], angular rates ``(m, 3)`` [rad/s] (IMU axes) and durations
        ``(m,)`` [s] of the pieces of ``[start, end]`` (module notes)."""
        times = self.samples.times_s
        inside = times[(times > start) & (times < end)]
        edges = np.concatenate([[start], inside, [end]])
        middles = 0.5 * (edges[:-1] + edges[1:])
        accel = np.column_stack([np.interp(middles, times, self.samples.accel_m_s2[:, j]) for j in range(3)])
        gyro = np.column_stack([np.interp(middles, times, self.samples.gyro_rad_s[:, j]) for j in range(3)])
        return accel, gyro, np.diff(edges)


def _interpolated(times: FloatArray, values: FloatArray, time_s: float) -> FloatArray:
    return np.array([np.interp(time_s, times, values[:, j]) for j in range(3)])


def carried_to_frame(directions: FloatArray, beacons_m: FloatArray, offsets_s: FloatArray, velocity_m_s: FloatArray,
                     rate_rad_s: FloatArray) -> tuple[FloatArray, FloatArray]:  # fmt: skip
    """Bearings taken ``offsets_s`` after a frame's time, turned into bearings at the frame's time.

    Parameters
    ----------
    directions : ndarray, shape (n, 3)
        Unit bearings in the body frame, each taken at its own offset.
    beacons_m : ndarray, shape (n, 3)
        Their beacons' positions [m].
    offsets_s : ndarray, shape (n,)
        Each bearing's time after the frame's [s] (a rolling shutter: its row's readout time).
    velocity_m_s : ndarray, shape (3,)
        The camera's velocity (global) [m/s].
    rate_rad_s : ndarray, shape (3,)
        Its angular rate (body axes) [rad/s].

    Returns
    -------
    directions, beacons_m
        The bearings in the body's axes at the frame's time, and the points they aim at from there.

    Notes
    -----
    Over an offset ``dt`` the pose moves from ``(R, p)`` to ``(R Exp(w dt), p + v dt)`` (constant
    rates). The bearing ``u`` taken then points along ``R Exp(w dt) u``, which is ``Exp(w dt) u`` in the
    frame's body axes; and the beacon ``b`` seen from ``p + v dt`` lies where ``b - v dt`` lies from
    ``p``. Both are exact for constant rates; the error of a rate is scaled by ``dt`` (milliseconds).
    """
    offsets = np.asarray(offsets_s, dtype=np.float64)
    turned = Rotation.from_rotvec(offsets[:, None] * np.asarray(rate_rad_s, dtype=np.float64)).apply(directions)
    return np.asarray(turned).reshape(-1, 3), beacons_m - offsets[:, None] * np.asarray(velocity_m_s)
