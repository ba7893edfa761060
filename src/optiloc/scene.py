"""Scenes: beacons, a camera and a receiver's path, described in one YAML file.

A scene is what the renderer films and what the pipeline needs to know to position in it: the beacon
map and its identifier codes (planned, or given per beacon), how the LEDs are modulated and how bright
they are, the camera the pipeline assumes and how the real one differs from it (``calibration_error``),
the sensor (exposure, shutter, focal spot, noise, bit depth) and the trajectory. ``optiloc scene
default`` writes the embedded default scene (paper 000's experiment), which documents every field::

    name: my-room
    fps: 240
    seed: 0
    beacons: beacons.yaml            # a beacon file (paths are relative to the scene), or a list
    identification: {method: temporal, colours: 1, window_s: 0.5, hop_s: 0.25, waveform: sine, depth: 0.8}
    led: {flux_e_per_s: 7.0e+6, lambertian_order: 1, colour: [1, 1, 1]}
    camera: camera.yaml              # a camera file, or its fields
    sensor: {colour: mono, exposure_s: 0.002, shutter: global, psf_sigma_px: 1.5, ...}
    calibration_error: {k_scale: 1.0, principal_point_offset_px: [0, 0]}
    trajectory:
      - {position_m: [0.5, 0.5, 0.2], rotation_deg: [0, 0, 0], hold_s: 1.0}
      - {position_m: [1.0, 0.5, 0.2], move_s: 1.0}

Every field is validated (pydantic); an error names the file and the field path
(``trajectory[2].hold_s``) and what was expected.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import BaseModel, ConfigDict, Field, ValidationError
from scipy.interpolate import BSpline, make_interp_spline
from scipy.spatial.transform import Rotation

from optiloc._files import field_path, parse_document, read_text
from optiloc.beacons import BeaconMap, beacons_from_document, load_beacons
from optiloc.camera import CameraModel, camera_from_document, load_camera
from optiloc.errors import FieldError, FileFormatError, InputError
from optiloc.geometry import angle_between, global_to_body, unit_vectors
from optiloc.ids import Plan, plan_frequencies, plan_from_codes
from optiloc.photo import check_separable, stripe_identifiers

__all__ = [
    "DEFAULT_SCENE",
    "MAX_FPS",
    "MAX_SCENE_S",
    "CalibrationError",
    "Distractor",
    "Identification",
    "Imu",
    "Kinematics",
    "Led",
    "Motion",
    "Poses",
    "Reflection",
    "Scene",
    "Sensor",
    "Trajectory",
    "Waypoint",
    "default_scene",
    "embedded_scene_text",
    "load_scene",
    "stripe_frequencies",
]

MAX_SCENE_S = 86_400.0
"""Longest scene [s]: a day (its frames are rendered one at a time, so memory does not grow with it)."""
MAX_FPS = 100_000.0
"""Highest frame rate of a scene [Hz]."""

DEFAULT_SCENE = "default"
"""The name that stands for the embedded default scene wherever a scene file is expected."""
EMBEDDED_SCENES = {
    "default": "default_scene.yaml",
    "imperfect": "imperfect_scene.yaml",
    "rolling-photo": "rolling_photo_scene.yaml",
    "phone-photo": "phone_photo_scene.yaml",
    "walk": "walk_scene.yaml",
}
"""Scenes shipped with optiloc, by the name that stands for them: paper 000's experiment filmed at 240
fps, the same filmed by a camera whose calibration is off by about the paper's 1 deg, and one
rolling-shutter photo of the same beacons (stripe identification), and a 12 MP phone JPEG of five PWM
LEDs with a window and a reflection (what a real phone records), and a 30 s handheld walk with an IMU."""
FloatArray = NDArray[np.float64]


class _Settings(BaseModel):
    # a misspelt field is an error rather than silently ignored; NaN and inf are refused as values
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


class Identification(_Settings):
    """How beacons say who they are."""

    method: Literal["temporal", "stripes"] = "temporal"
    """``temporal``: frequencies decoded over a window of video frames (global shutter); ``stripes``: one
    frequency per beacon, read from the stripes of a rolling-shutter photo."""
    colours: Literal[1, 2, 3] = 1
    """Planned codes: 1 (luma of white LEDs), 2 or 3 (colour channels of RGB LEDs)."""
    window_s: float = Field(0.5, gt=0, le=60)
    """Analysis window of the temporal decoder [s], at most a minute."""
    hop_s: float | None = Field(None, gt=0)
    """Time between fixes [s]; default half the window."""
    waveform: Literal["sine", "square"] = "sine"
    depth: float = Field(0.8, gt=0, le=1)
    """Modulation depth: the LED swings between ``1 - depth`` and ``1 + depth`` times its mid level."""
    duty_cycle: float = Field(0.5, ge=0.05, le=0.95)
    """Square wave (PWM): the share of each period the LED is at its high level."""
    guard_bins: int = Field(2, ge=1)
    min_stripes: float = Field(4.0, gt=0)
    """Stripes: the lowest identifier draws this many stripes across a spot; the others one more each."""
    frequency_error_hz: float = Field(0.0, ge=0)
    """Each LED runs off its planned frequencies by a random amount up to this [Hz] (a real driver)."""
    frequency_error_fraction: float = Field(0.0, ge=0, le=0.2)
    """... and by up to this share of each frequency (a driver's clock tolerance, e.g. 0.03)."""


class Led(_Settings):
    """The beacons' light."""

    flux_e_per_s: float = Field(gt=0)
    """Electrons per second the camera collects from a beacon 1 m away, on its axis and on the camera's,
    at the mean modulation level."""
    lambertian_order: float = Field(1.0, ge=0)
    colour: tuple[float, float, float] = (1.0, 1.0, 1.0)
    """Relative power of the red, green and blue emitters (each carries its colour's code)."""
    diameter_m: float = Field(0.0, ge=0, le=2)
    """A round, uniformly bright emitter this wide, facing down [m]; 0: a point (the spot is the PSF)."""


class Sensor(_Settings):
    """The image sensor and its readout."""

    colour: Literal["mono", "rgb"] = "mono"
    exposure_s: float = Field(gt=0)
    shutter: Literal["global", "rolling"] = "global"
    psf_sigma_px: float = Field(1.5, gt=0)
    """Standard deviation of the Gaussian focal spot [px]."""
    full_well_e: float = Field(6000.0, gt=0)
    read_noise_e: float = Field(3.0, ge=0)
    gain_dn_per_e: float = Field(0.04, gt=0)
    black_level_dn: float = Field(16.0, ge=0)
    bit_depth: Literal[8, 10, 12, 16] = 8
    ambient_e_per_s: float = Field(0.0, ge=0)
    """Background light on every pixel [electrons/s]."""
    crosstalk: tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]] | None = None
    """RGB sensors: ``observed = crosstalk @ emitted`` (default none)."""
    vignetting: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Relative illumination ``1 + a1 r^2 + a2 r^4 + a3 r^6`` of every light (``r``: distance from the
    principal point over the half-diagonal), e.g. ``[-0.3, 0, 0]`` for a 30 % darker corner."""
    jpeg_quality: int = Field(95, ge=1, le=100)
    """Quality of a JPEG still (``optiloc render -o photo.jpg``; chroma subsampled 4:2:0 for RGB)."""

    @property
    def max_dn(self) -> int:
        """Largest pixel value."""
        return int(2**self.bit_depth - 1)


class CalibrationError(_Settings):
    """How the rendering camera differs from the one the pipeline assumes."""

    k_scale: float = Field(1.0, gt=0)
    """The true radial scale over the assumed one (``k``, ``k_rad_per_m`` or the focal length in pixels)."""
    principal_point_offset_px: tuple[float, float] = (0.0, 0.0)
    row_rate_scale: float = Field(1.0, ge=0.5, le=2.0)
    """The true rolling-shutter row rate over the camera file's (a readout clock off by some percent)."""


class Distractor(_Settings):
    """A bright, unmodulated rectangle that is not a beacon: a window, a screen, a lamp."""

    name: str = "distractor"
    centre_m: tuple[float, float, float]
    size_m: tuple[float, float] = Field(description="width along ``along``, and height")
    normal: tuple[float, float, float] = (0.0, 0.0, -1.0)
    """The side it shines to (a ceiling lamp: down)."""
    along: tuple[float, float, float] = (1.0, 0.0, 0.0)
    """The direction of its width (made perpendicular to the normal)."""
    radiance_e_per_s: float = Field(gt=0)
    """Electrons per second it puts in each pixel it covers (a uniform radiance images to a uniform level)."""


class Reflection(_Settings):
    """A beacon's mirror image in a glossy plane (a floor, a wall, a glass pane): its code and a share of
    its light, from where no beacon is."""

    beacon: str
    plane_point_m: tuple[float, float, float]
    plane_normal: tuple[float, float, float]
    """Pointing to the side the camera and the beacon are on."""
    reflectance: float = Field(gt=0, le=1)


class Waypoint(_Settings):
    """A pose on the trajectory: reached in ``move_s`` from the previous one, then held ``hold_s``."""

    position_m: tuple[float, float, float]
    rotation_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Roll, pitch, yaw [deg]: body-to-global ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    move_s: float = Field(0.0, ge=0, le=MAX_SCENE_S)
    hold_s: float = Field(0.0, ge=0, le=MAX_SCENE_S)

    @property
    def rotation(self) -> Rotation:
        # lower-case "xyz" is extrinsic: roll about x first, then pitch, then yaw, R = Rz Ry Rx
        return Rotation.from_euler("xyz", self.rotation_deg, degrees=True)


class Motion(_Settings):
    """How the receiver moves between waypoints."""

    interpolation: Literal["linear", "spline"] = "linear"
    """``linear``: straight, at constant speed; ``spline``: smoothly, at rest at each hold and at both ends."""


class Imu(_Settings):
    """An IMU rigidly on the camera: what ``optiloc render --imu`` samples (needs a ``spline`` motion).

    Noise densities are continuous-time (Kalibr's convention): a sample's white noise is the density
    times ``sqrt(rate)``; a bias random walk adds the walk times ``sqrt(1 / rate)`` per sample.
    """

    rate_hz: float = Field(200.0, gt=0, le=10_000)
    gyro_noise_density: float = Field(0.0, ge=0, le=1)
    """[rad/s/sqrt(Hz)], e.g. 1.7e-4 for a consumer MEMS gyro."""
    accel_noise_density: float = Field(0.0, ge=0, le=10)
    """[m/s^2/sqrt(Hz)], e.g. 2.0e-3."""
    gyro_bias_walk: float = Field(0.0, ge=0, le=1)
    """[rad/s^2/sqrt(Hz)], e.g. 2.0e-5."""
    accel_bias_walk: float = Field(0.0, ge=0, le=10)
    """[m/s^3/sqrt(Hz)], e.g. 3.0e-3."""
    gyro_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Initial gyro bias [rad/s]."""
    accel_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Initial accelerometer bias [m/s^2]."""
    misalignment_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Roll, pitch, yaw of the IMU's axes in the camera's body frame [deg] (the lever arm is neglected)."""
    gravity_m_s2: float = Field(9.80665, gt=0, le=30)


class _SceneFile(_Settings):
    name: str = "scene"
    description: str = ""
    fps: float = Field(gt=0, le=MAX_FPS)
    seed: int = 0
    beacons: str | list[Any]
    identification: Identification = Identification()
    led: Led
    camera: str | dict[str, Any]
    sensor: Sensor
    calibration_error: CalibrationError = CalibrationError()
    distractors: list[Distractor] = []
    reflections: list[Reflection] = []
    motion: Motion = Motion()
    imu: Imu | None = None
    trajectory: list[Waypoint] = Field(min_length=1)


@dataclass(frozen=True)
class Poses:
    """Receiver poses at some times."""

    times_s: FloatArray
    positions_m: FloatArray
    rotations: Rotation
    segment: NDArray[np.int64]
    """Index of the waypoint being held or approached."""
    moving: NDArray[np.bool_]


@dataclass(frozen=True)
class Kinematics:
    """A smooth trajectory's poses and their derivatives at some times."""

    poses: Poses
    velocities_m_s: FloatArray
    """(n, 3) in the global frame [m/s]."""
    accelerations_m_s2: FloatArray
    """(n, 3) in the global frame [m/s^2]."""
    angular_rates_rad_s: FloatArray
    """(n, 3) in the body frame [rad/s]: what a gyro on the body measures."""


def _resting_spline(times_s: FloatArray, values: FloatArray) -> BSpline:
    """The quintic spline through ``values`` at ``times_s`` with zero first and second derivatives at
    both ends: it starts and stops at rest without a jump in acceleration (no infinite jerk)."""
    rest = [(1, np.zeros(values.shape[1])), (2, np.zeros(values.shape[1]))]
    return make_interp_spline(times_s, values, k=5, bc_type=(rest, rest))  # type: ignore[arg-type]  # scipy's stubs lag


@dataclass(frozen=True)
class _Run:
    """A stretch of a spline trajectory between stops: knots (times, waypoint indices) and its splines."""

    times_s: FloatArray
    indices: NDArray[np.int64]
    positions: BSpline
    quaternions: BSpline
    """Of the knots' quaternions (signs kept continuous), at rest at the ends: normalised, the orientation."""

    def orientation(self, times_s: FloatArray) -> tuple[Rotation, FloatArray]:
        """The orientations and body angular rates [rad/s] at ``times_s`` (inside the run).

        Notes
        -----
        With ``s`` the spline and ``q = s / |s|``, ``dq/dt = (s' - q (q . s')) / |s|`` and the body rate
        is ``omega = 2 vec(q* (x) dq/dt)`` (``dq/dt = q (x) (omega, 0) / 2`` for a body-to-global ``q``).
        """
        spline, slope = self.quaternions(times_s), self.quaternions(times_s, 1)
        size = np.linalg.norm(spline, axis=1, keepdims=True)
        q = spline / size
        dq = (slope - q * np.sum(q * slope, axis=1, keepdims=True)) / size
        v, w, dv, dw = q[:, :3], q[:, 3:], dq[:, :3], dq[:, 3:]
        rates = 2.0 * (w * dv - dw * v - np.cross(v, dv))
        return Rotation.from_quat(q), np.asarray(rates)


ROW_TIME_ITERATIONS = 2
"""Fixed-point steps of :meth:`Trajectory.row_timed_poses`."""


@dataclass(frozen=True)
class Trajectory:
    """Waypoints in time: each reached in ``move_s``, then held ``hold_s``.

    ``interpolation``: ``linear`` moves straight (orientation slerped), at constant speed;
    ``spline`` passes through the waypoints smoothly, as a hand or a cart moves: quintic splines of the
    positions and of the orientations' quaternions (normalised), both at rest (no velocity, no
    acceleration) at each hold and at both ends; its velocities, accelerations and angular rates are
    exact (:meth:`kinematics`), so an IMU can be simulated whose readings never jump.

    Raises
    ------
    FieldError
        Naming the field: no waypoints, a first waypoint that moves, or zero duration.
    """

    waypoints: tuple[Waypoint, ...]
    interpolation: str = "linear"

    def __post_init__(self) -> None:
        if not self.waypoints:
            raise FieldError("trajectory", "at least one waypoint is needed")
        if self.waypoints[0].move_s > 0:
            raise FieldError("trajectory[0].move_s", "the first waypoint has nowhere to move from; use hold_s")
        if self.duration_s <= 0:
            raise FieldError("trajectory", "zero duration; give some waypoint a hold_s or move_s")
        if self.duration_s > MAX_SCENE_S:
            raise FieldError("trajectory", f"{self.duration_s:g} s; a scene lasts at most {MAX_SCENE_S:g} s")

    @property
    def duration_s(self) -> float:
        return float(sum(w.move_s + w.hold_s for w in self.waypoints))

    @cached_property
    def _spline(self) -> tuple[list[_Run], list[tuple[float, float, int]]]:
        """The runs between stops, and the stops ``(start, end, waypoint index)``."""
        runs: list[_Run] = []
        holds: list[tuple[float, float, int]] = []
        clock, knots, indices = 0.0, [0.0], [0]

        def close() -> None:
            if len(knots) > 1:
                times = np.array(knots)
                at = [self.waypoints[i] for i in indices]
                positions = _resting_spline(times, np.array([w.position_m for w in at]))
                quaternions = np.array([w.rotation.as_quat() for w in at])
                for k in range(1, len(quaternions)):  # q and -q are one orientation: the nearer to the last
                    if np.dot(quaternions[k], quaternions[k - 1]) < 0:
                        quaternions[k] = -quaternions[k]
                runs.append(_Run(times, np.array(indices), positions, _resting_spline(times, quaternions)))

        for index, waypoint in enumerate(self.waypoints):
            if waypoint.move_s > 0:
                clock += waypoint.move_s
                knots.append(clock)
                indices.append(index)
            if waypoint.hold_s > 0:
                if waypoint.move_s == 0:  # a hold somewhere else without a move: the pose jumps there
                    knots[-1:], indices[-1:] = [clock], [index]
                close()
                holds.append((clock, clock + waypoint.hold_s, index))
                clock += waypoint.hold_s
                knots, indices = [clock], [index]
        close()
        return runs, holds

    def kinematics(self, times_s: ArrayLike) -> Kinematics:
        """Poses, velocities, accelerations and body angular rates at ``times_s`` [s] (clamped to the
        trajectory) of a ``spline`` trajectory.

        Raises
        ------
        InputError
            A ``linear`` trajectory: its corners have no acceleration to sample.
        """
        if self.interpolation != "spline":
            raise InputError("the trajectory moves in straight lines (no acceleration at its corners): "
                             "give the scene motion: {interpolation: spline}")  # fmt: skip
        times = np.clip(np.atleast_1d(np.asarray(times_s, dtype=np.float64)), 0.0, self.duration_s)
        count = len(times)
        positions, velocities, accelerations, rates = (np.zeros((count, 3)) for _ in range(4))
        rotations = [Rotation.identity()] * count if count else []
        segment, moving = np.zeros(count, dtype=np.int64), np.zeros(count, dtype=bool)
        runs, holds = self._spline
        done = np.zeros(count, dtype=bool)
        for run in runs:
            inside = ~done & (times >= run.times_s[0]) & (times <= run.times_s[-1])
            t = times[inside]
            positions[inside], velocities[inside] = run.positions(t), run.positions(t, 1)
            turned, rates[inside] = run.orientation(t)
            accelerations[inside] = run.positions(t, 2)
            for k, r in zip(np.flatnonzero(inside), turned, strict=True):
                rotations[k] = r
            knot = np.clip(np.searchsorted(run.times_s, t, side="left"), 1, len(run.times_s) - 1)
            segment[inside], moving[inside] = run.indices[knot], True
            done |= inside
        for start, end, index in holds:
            inside = ~done & (times >= start) & (times <= end)
            waypoint = self.waypoints[index]
            positions[inside] = waypoint.position_m
            for k in np.flatnonzero(inside):
                rotations[k] = waypoint.rotation
            segment[inside] = index
            done |= inside
        rotation = Rotation.concatenate(rotations) if count else Rotation.identity(0)
        poses = Poses(times, positions, rotation, segment, moving)
        return Kinematics(poses, velocities, accelerations, rates)

    def poses(self, times_s: ArrayLike) -> Poses:
        """Poses at ``times_s`` [s] (clamped to the trajectory)."""
        if self.interpolation == "spline":
            return self.kinematics(times_s).poses
        times = np.atleast_1d(np.asarray(times_s, dtype=np.float64))
        starts, ends, begin, finish, segment, moving = [], [], [], [], [], []
        clock = 0.0
        for index, waypoint in enumerate(self.waypoints):
            previous = self.waypoints[index - 1] if index else waypoint
            for duration, origin, is_move in ((waypoint.move_s, previous, True), (waypoint.hold_s, waypoint, False)):
                if duration > 0:  # no zero-length segment: ``fraction`` below divides by its length
                    starts.append(clock)
                    ends.append(clock + duration)
                    begin.append(origin)
                    finish.append(waypoint)
                    segment.append(index)
                    moving.append(is_move)
                    clock += duration
        # the segment that began last at or before each time; times before 0 or after the end are clamped
        which = np.clip(np.searchsorted(np.array(starts), times, side="right") - 1, 0, len(starts) - 1)
        start, end = np.array(starts)[which], np.array(ends)[which]
        fraction = np.clip((times - start) / (end - start), 0.0, 1.0)
        # reshape: no times at all still gives positions of shape (0, 3)
        a = np.array([begin[i].position_m for i in which], dtype=np.float64).reshape(-1, 3)
        b = np.array([finish[i].position_m for i in which], dtype=np.float64).reshape(-1, 3)
        positions = a + fraction[:, None] * (b - a)
        r0 = Rotation.concatenate([begin[i].rotation for i in which])
        r1 = Rotation.concatenate([finish[i].rotation for i in which])
        turn = (r0.inv() * r1).as_rotvec()  # slerp: the same fraction of the relative rotation, after r0
        rotations = r0 * Rotation.from_rotvec(fraction[:, None] * turn)
        return Poses(times, positions, rotations, np.array(segment)[which], np.array(moving, dtype=bool)[which])

    def row_timed_poses(self, camera: CameraModel, times_s: ArrayLike, points_m: ArrayLike) -> tuple[FloatArray, Poses]:
        """When a rolling shutter reads each point's image, and the poses then.

        Parameters
        ----------
        camera : CameraModel
            With ``row_rate_hz`` and ``readout``.
        times_s : array_like, shape (K,)
            The frames' times [s]: their first row's.
        points_m : array_like, shape (n, 3)
            Global points [m] (beacons).

        Returns
        -------
        offsets_s : ndarray, shape (K, n)
            Each point's time after its frame's [s]: its image's row (or column) over the row rate; 0
            where it is not imaged (out of the field of view or off the sensor).
        poses : Poses
            At those times, ``K * n`` of them (frame-major).

        Notes
        -----
        A point's row depends on the pose at that row's time: a fixed-point iteration from the
        frame's pose, :data:`ROW_TIME_ITERATIONS` times (a receiver turning 1 rad/s under a 1 ms
        readout moves its images by about a thousandth of a frame's height).
        """
        times = np.atleast_1d(np.asarray(times_s, dtype=np.float64))
        points = np.asarray(points_m, dtype=np.float64).reshape(-1, 3)
        offsets = np.zeros((len(times), len(points)))
        tiled = np.tile(points, (len(times), 1))
        for _ in range(ROW_TIME_ITERATIONS):
            poses = self.poses((times[:, None] + offsets).reshape(-1))
            body = unit_vectors(global_to_body(poses.rotations, tiled - poses.positions_m))
            projection = camera.project(body)
            pixels = np.where(projection.visible[:, None], projection.pixels, np.nan).reshape(len(times), -1, 2)
            offsets = np.nan_to_num(camera.readout_times_s(pixels))  # 0 where not imaged
        return offsets, self.poses((times[:, None] + offsets).reshape(-1))


@dataclass(frozen=True)
class Scene:
    """A validated scene (:func:`load_scene`, :func:`default_scene`).

    Attributes
    ----------
    beacons : BeaconMap
        With every beacon's code.
    camera : CameraModel
        The camera the pipeline assumes.
    true_camera : CameraModel
        The camera that films: ``camera`` with the calibration error.
    plan : Plan or None
        The temporal decoder's plan (``identification.method == "temporal"``).
    """

    name: str
    description: str
    fps: float
    seed: int
    beacons: BeaconMap
    camera: CameraModel
    true_camera: CameraModel
    identification: Identification
    led: Led
    sensor: Sensor
    calibration_error: CalibrationError
    trajectory: Trajectory
    plan: Plan | None
    source: str
    distractors: tuple[Distractor, ...] = ()
    reflections: tuple[Reflection, ...] = ()
    imu: Imu | None = None

    @property
    def duration_s(self) -> float:
        return self.trajectory.duration_s

    @property
    def frame_count(self) -> int:
        """Frames in the clip: every ``1 / fps`` from 0 while the trajectory lasts."""
        # 1e-9: rounding in the summed hold and move times adds no frame
        return max(1, math.ceil(self.duration_s * self.fps - 1e-9))

    @property
    def hop_s(self) -> float:
        return self.identification.hop_s or self.identification.window_s / 2.0

    @property
    def temporal_plan(self) -> Plan:
        """The temporal decoder's plan (:class:`InputError` for a scene identified by stripes)."""
        if self.plan is None:
            raise InputError(f"scene {self.name}: identified by stripes (one photo), not by a temporal plan")
        return self.plan

    @property
    def colour_channels(self) -> int:
        return 3 if self.sensor.colour == "rgb" else 1

    def calibration_error_rad(self, samples: int = 200) -> float:
        """RMS angle [rad] between the true bearings of the beacons in view and those the assumed camera
        reads from their true pixels (``samples`` frames spread over the clip): what the calibration
        error alone costs a bearing."""
        poses = self.trajectory.poses(np.linspace(0.0, self.duration_s, samples, endpoint=False))
        offsets = self.beacons.positions[None, :, :] - poses.positions_m[:, None, :]
        body = unit_vectors(global_to_body(poses.rotations, offsets))
        projected = self.true_camera.project(body)
        seen = projected.visible & self.camera.in_image(projected.pixels)
        if not seen.any():
            return math.nan
        angle = angle_between(self.camera.unproject(projected.pixels[seen]), body[seen])
        return float(np.sqrt(np.mean(angle**2)))

    @property
    def frequency_tolerance(self) -> float:
        """The largest share by which an LED's frequency may be off its nominal one, as the scene's
        drivers are declared (``frequency_error_fraction``, and ``frequency_error_hz`` at the lowest
        identifier)."""
        ids = self.identification
        lowest = min((f for code in self.beacons.codes.values() for v in code.values() for f in v), default=math.inf)
        return ids.frequency_error_fraction + (ids.frequency_error_hz / lowest if lowest > 0 else 0.0)

    def identifiers(self) -> dict[float, str]:
        """Stripes: identifier frequency [Hz] -> beacon id."""
        return {float(code["luma"][0]): beacon_id for beacon_id, code in self.beacons.codes.items()}


def stripe_frequencies(
    count: int, row_rate_hz: float | None, psf_sigma_px: float, min_stripes: float, tolerance: float = 0.0
) -> list[float]:
    """Identifier frequencies [Hz] for a rolling-shutter camera reading ``row_rate_hz`` rows a second:
    the lowest draws ``min_stripes`` stripes across a focal spot's 10 %-of-peak extent
    (``2 sigma sqrt(2 ln 10)``), each next one a stripe more (what the rolling-shutter decoder tells
    apart: :func:`optiloc.ids.roc.rolling_rates`), or farther when LEDs ``tolerance`` off their
    frequency need it (:func:`optiloc.photo.separable_spacing_hz`)."""
    if row_rate_hz is None:
        raise InputError("camera: row_rate_hz is needed for stripe identification (rows read per second)")
    if not 0 <= tolerance < 0.5:
        raise InputError(f"stripes: LEDs {100 * tolerance:g} % off their frequencies cannot be told apart")
    extent = 2.0 * psf_sigma_px * math.sqrt(2.0 * math.log(10.0))
    # in stripes across the spot: the next s with (s - previous) rate / extent >= 2 (tolerance s rate /
    # extent + rate / (4 extent)), and at least a stripe more (exactly min_stripes + k for exact LEDs)
    stripes = [float(min_stripes)]
    for _ in range(count - 1):
        stripes.append(max(stripes[-1] + 1.0, (stripes[-1] + 0.5) / (1.0 - 2.0 * tolerance)))
    return [s * row_rate_hz / extent for s in stripes]


def _spot_extent_rows(camera: CameraModel, beacons: BeaconMap, led: Led, sensor: Sensor, position: FloatArray) -> float:
    """Rows a beacon's spot spans, seen from ``position``: the focal spot's 10 %-of-peak extent, or a round
    LED's image at the median distance to the beacons."""
    extent = 2.0 * sensor.psf_sigma_px * math.sqrt(2.0 * math.log(10.0))
    if led.diameter_m > 0:
        point = np.array(camera.principal_point)
        centre, beside = camera.unproject(point), camera.unproject(point + np.array([0.0, 1.0]))
        focal = 1.0 / max(float(angle_between(centre, beside)), 1e-12)
        distance = float(np.median(np.linalg.norm(beacons.positions - position, axis=1)))
        extent = max(extent, focal * led.diameter_m / distance)
    return extent


def _true_camera(camera: CameraModel, error: CalibrationError) -> CameraModel:
    if error.row_rate_scale != 1.0 and camera.row_rate_hz is not None:
        camera = camera.with_changes(row_rate_hz=camera.row_rate_hz * error.row_rate_scale)
    du, dv = error.principal_point_offset_px
    if camera.camera_matrix is not None:
        matrix = camera.matrix  # a fresh array: changing it leaves the assumed camera as it is
        matrix[0, 0] *= error.k_scale
        matrix[1, 1] *= error.k_scale
        matrix[0, 2] += du
        matrix[1, 2] += dv
        return camera.with_changes(camera_matrix=matrix)
    cu, cv = camera.principal_point
    changes: dict[str, Any] = {"principal_point_px": (cu + du, cv + dv)}
    if camera.model == "thin-lens":
        changes["k"] = (camera.k or 1.0) * error.k_scale  # an unset k is 1 in the thin-lens model
    else:
        changes["k_rad_per_m"] = (camera.k_rad_per_m or 0.0) * error.k_scale
    return camera.with_changes(**changes)


def _build(document: Any, path: Path, base: Path) -> Scene:
    if not isinstance(document, dict):
        raise FileFormatError(path, "", "expected a mapping of scene fields (fps, beacons, camera, ...)")
    try:
        parsed = _SceneFile.model_validate(document)
    except ValidationError as error:
        first = error.errors()[0]
        # pydantic names the member of a union (``beacons: str | list``) it tried in the path: not a field
        location = tuple(part for part in first["loc"] if part not in ("str", "list[any]", "dict[str,any]"))

        raise FileFormatError(path, field_path(location), first["msg"]) from None
    if isinstance(parsed.beacons, str):
        beacons = load_beacons(base / parsed.beacons)
    else:
        beacons = beacons_from_document({"beacons": parsed.beacons}, path)
    camera = (
        load_camera(base / parsed.camera)
        if isinstance(parsed.camera, str)
        else camera_from_document(parsed.camera, path, "camera")
    )
    ids = parsed.identification
    if parsed.sensor.colour == "mono" and ids.colours > 1:
        raise FileFormatError(path, "identification.colours", "a mono sensor sees one colour; use colours: 1")
    if parsed.sensor.shutter == "rolling" and camera.row_rate_hz is None:
        raise FileFormatError(path, "camera.row_rate_hz", "a rolling shutter needs the rows read per second")
    if parsed.sensor.exposure_s > 1.0 / parsed.fps:
        raise FileFormatError(
            path, "sensor.exposure_s", f"{parsed.sensor.exposure_s:g} s is longer than a frame at {parsed.fps:g} fps"
        )
    if parsed.sensor.shutter == "rolling" and camera.row_rate_hz is not None:
        lines = camera.height_px if camera.readout == "rows" else camera.width_px
        if lines / camera.row_rate_hz > 1.0 / parsed.fps * (1 + 1e-6):  # a readout of one frame time fits
            raise FileFormatError(
                path, "camera.row_rate_hz",
                f"reading {lines} lines at {camera.row_rate_hz:g}/s takes longer than a frame at {parsed.fps:g} fps",
            )  # fmt: skip
    plan: Plan | None = None
    try:
        if ids.method == "stripes":
            assert camera.row_rate_hz is not None  # a stripe scene has a rolling shutter, checked above
            if beacons.codes:  # given: one frequency each, as a real installation's drivers are set
                identifiers = stripe_identifiers(beacons)
                frequencies = [f for f, _ in sorted(identifiers.items(), key=lambda item: beacons.row_of[item[1]])]
                extent = _spot_extent_rows(
                    camera, beacons, parsed.led, parsed.sensor, np.array(parsed.trajectory[0].position_m)
                )
                tolerance = ids.frequency_error_fraction + ids.frequency_error_hz / min(frequencies)
                check_separable(frequencies, extent, camera.row_rate_hz, tolerance)
            else:
                lowest = (
                    ids.min_stripes
                    * camera.row_rate_hz
                    / (2.0 * parsed.sensor.psf_sigma_px * math.sqrt(2.0 * math.log(10.0)))
                )
                tolerance = ids.frequency_error_fraction + ids.frequency_error_hz / lowest
                frequencies = stripe_frequencies(
                    len(beacons), camera.row_rate_hz, parsed.sensor.psf_sigma_px, ids.min_stripes, tolerance
                )
            beacons = BeaconMap(
                beacons.ids,
                beacons.positions,
                {b: {"luma": [f]} for b, f in zip(beacons.ids, frequencies, strict=True)},
            )
        elif beacons.codes:
            plan = plan_from_codes(
                beacons, parsed.fps, window_s=ids.window_s, waveform=ids.waveform, guard_bins=ids.guard_bins
            )
        else:
            plan = plan_frequencies(
                parsed.fps, len(beacons), colours=ids.colours, window_s=ids.window_s, waveform=ids.waveform,
                guard_bins=ids.guard_bins,
            )  # fmt: skip
            beacons = plan.assign(beacons)
    except InputError as error:
        raise FileFormatError(path, "identification", str(error)) from None
    if parsed.imu is not None and parsed.motion.interpolation != "spline":
        raise FileFormatError(path, "imu", "an IMU needs a smooth trajectory: add motion: {interpolation: spline}")
    for k, reflection in enumerate(parsed.reflections):
        if reflection.beacon not in beacons.ids:
            raise FileFormatError(path, f"reflections[{k}].beacon", f"no beacon {reflection.beacon!r} in the map")
        if not np.linalg.norm(reflection.plane_normal) > 0:
            raise FileFormatError(path, f"reflections[{k}].plane_normal", "expected a direction, not zero")
    for k, distractor in enumerate(parsed.distractors):
        normal, along = np.array(distractor.normal), np.array(distractor.along)
        if not np.linalg.norm(normal) > 0:
            raise FileFormatError(path, f"distractors[{k}].normal", "expected a direction, not zero")
        if not np.linalg.norm(np.cross(normal, along)) > 1e-9 * np.linalg.norm(normal) * np.linalg.norm(along):
            raise FileFormatError(path, f"distractors[{k}].along", "expected a direction across the normal")
        if min(distractor.size_m) <= 0:
            raise FileFormatError(path, f"distractors[{k}].size_m", "expected a positive width and height")
    try:
        trajectory = Trajectory(tuple(parsed.trajectory), parsed.motion.interpolation)
    except FieldError as error:
        raise FileFormatError(path, error.field, error.message) from None
    if ids.hop_s is not None and ids.method == "temporal" and ids.hop_s > ids.window_s:
        raise FileFormatError(path, "identification.hop_s", "longer than the window: frames would go unused")
    try:
        true_camera = _true_camera(camera, parsed.calibration_error)
    except InputError as error:
        raise FileFormatError(path, "calibration_error", str(error)) from None
    return Scene(
        name=parsed.name,
        description=parsed.description,
        fps=parsed.fps,
        seed=parsed.seed,
        beacons=beacons,
        camera=camera,
        true_camera=true_camera,
        identification=ids,
        led=parsed.led,
        sensor=parsed.sensor,
        calibration_error=parsed.calibration_error,
        trajectory=trajectory,
        plan=plan,
        source=str(path),
        distractors=tuple(parsed.distractors),
        reflections=tuple(parsed.reflections),
        imu=parsed.imu,
    )


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene file (``.yaml``, ``.yml`` or ``.json``); the name of an embedded scene
    (``"default"``, ``"imperfect"``, ``"rolling-photo"``, ``"phone-photo"``, ``"walk"``) stands for it.

    A file may start from another scene: ``extends: default`` (or a path to a scene file) takes every
    section from that scene, and the file's own sections replace the base's, section by section, or
    field by field within a mapping section (``sensor: {bit_depth: 12}`` changes that field only).

    Raises
    ------
    FileFormatError
        Naming the file, the field path and what was expected.
    """
    if str(path) in EMBEDDED_SCENES:
        return _embedded(str(path))
    file_path = Path(path)
    return _build(_scene_document(file_path, ()), file_path, file_path.parent)


def _scene_document(path: Path, seen: tuple[Path, ...]) -> Any:
    """A scene file's document, with what it ``extends`` merged in (paths of a base file made absolute)."""
    suffix = path.suffix.lower()
    if suffix not in (".yaml", ".yml", ".json"):
        raise FileFormatError(path, "", "unknown scene file type; expected .yaml, .yml or .json")
    document = parse_document(path, read_text(path), "json" if suffix == ".json" else "yaml")
    if not isinstance(document, dict) or "extends" not in document:
        return document
    base_name = document.pop("extends")
    if not isinstance(base_name, str):
        raise FileFormatError(path, "extends", "expected the name of an embedded scene or a scene file's path")
    if base_name in EMBEDDED_SCENES:
        return _merged(_embedded_document(base_name), document)
    base_path = (path.parent / base_name).resolve()
    if base_path in seen or base_path == path.resolve():  # ``seen``: the files extending this one, a cycle
        raise FileFormatError(path, "extends", f"{base_name} extends, in the end, this file itself")
    if not base_path.is_file():
        raise FileFormatError(
            path, "extends", f"no scene file {base_name}; expected one of {', '.join(EMBEDDED_SCENES)} or a path"
        )
    base = _scene_document(base_path, (*seen, path.resolve()))
    if isinstance(base, dict):
        for key in ("beacons", "camera"):  # a base's own files stay relative to the base
            if isinstance(base.get(key), str):
                base[key] = str(base_path.parent / base[key])
    return _merged(base, document)


def _merged(base: Any, changes: dict[str, Any]) -> Any:
    """``base`` with ``changes``: mapping sections merged field by field, the others replaced."""
    if not isinstance(base, dict):
        return base
    document = dict(base)
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(document.get(key), dict):
            document[key] = {**document[key], **value}
        else:
            document[key] = value
    return document


def embedded_scene_text(name: str = DEFAULT_SCENE) -> str:
    """An embedded scene's YAML (``optiloc scene default`` writes it), by its name."""
    if name not in EMBEDDED_SCENES:
        raise InputError(f"no embedded scene {name!r}; expected one of {', '.join(EMBEDDED_SCENES)}")
    return resources.files("optiloc").joinpath(f"data/{EMBEDDED_SCENES[name]}").read_text(encoding="utf-8")


def _embedded_document(name: str) -> Any:
    """An embedded scene's document, with the embedded scene it ``extends`` merged in."""
    import yaml

    document = yaml.safe_load(embedded_scene_text(name))
    base = document.pop("extends", None)
    return document if base is None else _merged(_embedded_document(base), document)


def _embedded(name: str, **changes: Any) -> Scene:
    return _build(_merged(_embedded_document(name), changes), Path(f"<{name} scene>"), Path.cwd())


def default_scene(**changes: Any) -> Scene:
    """The embedded default scene: paper 000's experiment, filmed (the file documents every field).

    ``changes`` replace top-level sections or fields of it, e.g. ``calibration_error={"k_scale": 1.02}``
    or ``sensor={"shutter": "rolling"}`` (merged into the section, validated like a file).
    """
    return _embedded(DEFAULT_SCENE, **changes)
