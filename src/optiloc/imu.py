"""Inertial samples: simulated from a scene's smooth trajectory, written, read and checked, dead-reckoned.

An IMU on the camera measures its body's angular rate and specific force (acceleration minus gravity,
``f = R^T (a - g)`` with ``g = (0, 0, -9.80665)`` in the global z-up frame), in its own axes (the
camera's turned by ``misalignment_deg``), plus slowly wandering biases and white noise. The samples of
:func:`simulate_imu` are exact for the trajectory (scipy's splines give its derivatives in closed form),
so integrating noiseless ones back (:func:`dead_reckon`) retraces it up to the integration's own error.

The file is CSV ``t_s,gx_rad_s,gy_rad_s,gz_rad_s,ax_m_s2,ay_m_s2,az_m_s2`` (body frame of the IMU).
:func:`load_imu` refuses what real logs get wrong: unsorted or repeated times, gaps, NaN, and rates in
degrees per second or accelerations in g (implausible magnitudes for a body a hand or a cart moves).
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from optiloc._files import read_text, write_text
from optiloc.errors import FileFormatError, InputError
from optiloc.scene import Imu, Scene

__all__ = ["IMU_COLUMNS", "ImuSamples", "dead_reckon", "load_imu", "save_imu", "simulate_imu"]

FloatArray = NDArray[np.float64]
IMU_COLUMNS = ("t_s", "gx_rad_s", "gy_rad_s", "gz_rad_s", "ax_m_s2", "ay_m_s2", "az_m_s2")
MAX_RATE_RAD_S = 35.0
"""Largest plausible angular rate [rad/s] (2000 deg/s, a MEMS gyro's widest range): more is deg/s."""
MAX_ACCEL_M_S2 = 16 * 9.80665
"""Largest plausible specific force [m/s^2] (16 g, an accelerometer's widest range)."""
_MIN_MEDIAN_FORCE = 4.0
"""A body a hand or a cart carries feels about 9.8 m/s^2 most of the time; a median under this is in g."""
MAX_GAP = 5.0
"""A step between samples longer than this many median steps is a gap in the log."""


@dataclass(frozen=True)
class ImuSamples:
    """Samples of an IMU: times [s], angular rates [rad/s] and specific forces [m/s^2], body frame."""

    times_s: FloatArray
    gyro_rad_s: FloatArray
    accel_m_s2: FloatArray

    def __len__(self) -> int:
        return len(self.times_s)


def simulate_imu(scene: Scene) -> ImuSamples:
    """The samples of the scene's IMU over its trajectory (module notes).

    Raises
    ------
    InputError
        The scene has no ``imu:`` block, or its trajectory is not a ``spline``.
    """
    spec = scene.imu
    if spec is None:
        raise InputError(f"scene {scene.name}: no imu: block (rate, noise densities, biases)")
    # 1e-9: the summed hold and move times' rounding drops no last sample
    times = np.arange(math.floor(scene.duration_s * spec.rate_hz + 1e-9) + 1) / spec.rate_hz
    state = scene.trajectory.kinematics(times)
    gravity = np.array([0.0, 0.0, -spec.gravity_m_s2])
    force = state.poses.rotations.inv().apply(state.accelerations_m_s2 - gravity)
    mounting = Rotation.from_euler("xyz", spec.misalignment_deg, degrees=True)  # IMU axes in the camera's
    gyro, accel = mounting.inv().apply(state.angular_rates_rad_s), mounting.inv().apply(force)
    rng = np.random.default_rng([scene.seed, 3])  # a stream of its own: the frames' noise stays as it was
    gyro = gyro + _bias(spec.gyro_bias, spec.gyro_bias_walk, spec.rate_hz, len(times), rng)
    accel = accel + _bias(spec.accel_bias, spec.accel_bias_walk, spec.rate_hz, len(times), rng)
    gyro = gyro + rng.normal(0.0, spec.gyro_noise_density * math.sqrt(spec.rate_hz), gyro.shape)
    accel = accel + rng.normal(0.0, spec.accel_noise_density * math.sqrt(spec.rate_hz), accel.shape)
    return ImuSamples(times, gyro, accel)


def _bias(initial: tuple[float, float, float], walk: float, rate_hz: float, count: int,
          rng: np.random.Generator) -> FloatArray:  # fmt: skip
    """A bias that starts at ``initial`` and random-walks by ``walk sqrt(1 / rate)`` per sample."""
    steps = rng.normal(0.0, walk / math.sqrt(rate_hz), (count, 3))
    steps[0] = 0.0
    return np.asarray(np.array(initial) + np.cumsum(steps, axis=0))


def save_imu(samples: ImuSamples, path: str | Path) -> Path:
    """Write samples as CSV :data:`IMU_COLUMNS` (each float as the shortest text that reads back)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(IMU_COLUMNS)
    for t, g, a in zip(samples.times_s, samples.gyro_rad_s, samples.accel_m_s2, strict=True):
        writer.writerow([repr(float(t)), *map(repr, g.tolist()), *map(repr, a.tolist())])
    return write_text(Path(path), buffer.getvalue())


def load_imu(path: str | Path) -> ImuSamples:
    """Read and check an IMU CSV (module notes).

    Raises
    ------
    FileFormatError
        Naming the file, the line and what was expected: other columns, a value that is no number,
        NaN, times not increasing, a gap, or magnitudes no IMU measures (deg/s, or g, for SI).
    """
    file_path = Path(path)
    lines = read_text(file_path).splitlines()
    if not lines or tuple(c.strip() for c in lines[0].split(",")) != IMU_COLUMNS:
        raise FileFormatError(file_path, "header", f"expected the columns {','.join(IMU_COLUMNS)}")
    rows = []
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        cells = line.split(",")
        try:
            values = [float(c) for c in cells]
        except ValueError:
            raise FileFormatError(file_path, f"line {number}", "expected 7 numbers") from None
        if len(values) != len(IMU_COLUMNS) or not all(math.isfinite(v) for v in values):
            raise FileFormatError(file_path, f"line {number}", "expected 7 finite numbers")
        rows.append(values)
    if len(rows) < 2:
        raise FileFormatError(file_path, "", "fewer than two samples")
    data = np.array(rows)
    times, gyro, accel = data[:, 0], data[:, 1:4], data[:, 4:7]
    steps = np.diff(times)
    if np.any(steps <= 0):
        k = int(np.flatnonzero(steps <= 0)[0])
        raise FileFormatError(file_path, f"line {k + 3}", f"t_s {times[k + 1]:g} does not follow {times[k]:g}: "
                              "times must increase (sorted, no repeats)")  # fmt: skip
    typical = float(np.median(steps))
    if np.any(steps > MAX_GAP * typical):
        k = int(np.flatnonzero(steps > MAX_GAP * typical)[0])
        raise FileFormatError(file_path, f"line {k + 3}", f"a gap of {steps[k]:g} s after t_s {times[k]:g} "
                              f"(samples come every {typical:g} s)")  # fmt: skip
    rate = np.linalg.norm(gyro, axis=1)
    if rate.max() > MAX_RATE_RAD_S:
        raise FileFormatError(file_path, "gx_rad_s", f"angular rates up to {rate.max():g}: more than any gyro "
                              f"measures in rad/s ({MAX_RATE_RAD_S:g}); degrees per second?")  # fmt: skip
    force = np.linalg.norm(accel, axis=1)
    if force.max() > MAX_ACCEL_M_S2 or float(np.median(force)) < _MIN_MEDIAN_FORCE:
        raise FileFormatError(file_path, "ax_m_s2", f"specific forces of median {np.median(force):g}: "
                              "expected m/s^2 (about 9.8 at rest), not g")  # fmt: skip
    return ImuSamples(times, gyro, accel)


def dead_reckon(samples: ImuSamples, position_m: FloatArray, velocity_m_s: FloatArray, rotation: Rotation,
                gravity_m_s2: float = Imu().gravity_m_s2) -> tuple[FloatArray, Rotation]:  # fmt: skip
    """Positions ``(n, 3)`` and orientations at the sample times from a known first state: each step
    turns by the mean of its two angular rates and moves under the mean of its two specific forces,
    rotated to the global frame and gravity added (second order in the step)."""
    count = len(samples)
    positions = np.empty((count, 3))
    rotations = [rotation]
    position, velocity = np.asarray(position_m, dtype=np.float64), np.asarray(velocity_m_s, dtype=np.float64)
    gravity = np.array([0.0, 0.0, -gravity_m_s2])
    positions[0] = position
    for k in range(count - 1):
        step = samples.times_s[k + 1] - samples.times_s[k]
        turn = Rotation.from_rotvec(0.5 * (samples.gyro_rad_s[k] + samples.gyro_rad_s[k + 1]) * step)
        after = rotations[-1] * turn
        accel = 0.5 * (rotations[-1].apply(samples.accel_m_s2[k]) + after.apply(samples.accel_m_s2[k + 1])) + gravity
        position = position + velocity * step + 0.5 * accel * step**2
        velocity = velocity + accel * step
        positions[k + 1] = position
        rotations.append(after)
    return positions, Rotation.concatenate(rotations)
