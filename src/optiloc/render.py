"""The renderer: a scene's frames, one at a time, with their ground truth.

Each frame: the receiver's pose at the frame's time (:class:`optiloc.scene.Trajectory`); each beacon
through the *true* camera (the scene's camera with its calibration error); its brightness from the
Lambertian line-of-sight gain (:func:`optiloc.channel.lambertian_gain`, paper 002 eq. (2), normalised
to the beacon 1 m away on both axes) and its modulation averaged over the exposure, per colour channel
(with the sensor's crosstalk), and per row for a rolling shutter (each row exposed ``row / row_rate``
later, so a fast identifier paints stripes); a Gaussian focal spot integrated over each pixel; shot
noise, read noise, gain, black level, full-well and bit-depth clipping. What real photos show too: an
LED of a given diameter (its round outline projected through the camera, then blurred by the PSF: a
large, flat, clipped blob); square waves of any duty cycle (PWM); each LED's frequency off its nominal
value; a row rate off the camera file's (``calibration_error.row_rate_scale``); vignetting; bright
unmodulated rectangles (windows, screens, lamps: :class:`optiloc.scene.Distractor`) and beacons' mirror
images in glossy planes (:class:`optiloc.scene.Reflection`). Background pixels draw from
the exact discrete distribution of a dark pixel (:mod:`optiloc._noise`). Frames are produced one at a
time, never the whole clip in memory, and any frame can be rendered on its own (its noise depends only
on the scene's seed and the frame's index). The ground truth of each frame (:class:`FrameTruth`) is
written and read by :class:`optiloc.records.TruthWriter` and :func:`optiloc.records.load_truth`.

The truth of a round LED is the projection of its centre (the centroid of its projected outline differs
from it by a perspective term of order ``f (r / d)^2``: 0.1-1 px for a 7 cm LED 2.5 m away).

A rolling shutter's moving receiver is skewed: each beacon is imaged from the pose at its own row's
time (:meth:`optiloc.scene.Trajectory.row_timed_poses`); the truth's pose is the frame's (its first
row's), its pixels where the beacons were imaged. Not modelled: motion blur within the exposure, the
skew across one spot (each spot is drawn at its centre's time), the skew of mirror images and of
distractors (drawn from the frame's pose), diffuse reflections, a Bayer mosaic and demosaicking.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy import special, stats
from scipy.spatial.transform import Rotation

from optiloc import _noise
from optiloc.channel import DOWN, lambertian_gain
from optiloc.errors import InputError
from optiloc.geometry import disc_rim, global_to_body, unit_vectors
from optiloc.ids import COLOURS
from optiloc.scene import Distractor, Scene

__all__ = ["Frame", "FrameTruth", "Renderer", "coverage", "exposure_mean", "render_clip"]

FloatArray = NDArray[np.float64]
_PSF_REACH = 4.0
"""A spot is drawn out to this many PSF sigmas."""
_OUTLINE_POINTS = 64
"""Points on a round LED's projected outline."""
_EDGE_POINTS = 32
"""Cells along each side of a distractor (a distorting lens bends its edges; a cell out of view is not drawn)."""
_SUPERSAMPLED_PX = 2048
"""An outline is filled on a grid up to this many sub-pixels across a box (at least 2 per pixel)."""


def _square_integral(x: FloatArray, duty: float) -> FloatArray:
    """Antiderivative of the unit square wave that is +1 over the first ``duty`` of each period, -1 after."""
    turns = np.floor(x / (2 * math.pi))
    phase = x - 2 * math.pi * turns
    high = 2 * math.pi * duty
    return np.asarray(turns * 2 * math.pi * (2 * duty - 1) + np.where(phase < high, phase, 2 * high - phase))


def exposure_mean(waveform: str, phase_start: FloatArray, phase_end: FloatArray, duty: float = 0.5) -> FloatArray:
    """Mean of the unit waveform over ``[phase_start, phase_end]`` [rad]: ``sin(x)``, or the square
    wave that is +1 over the first ``duty`` of each period and -1 after (``sign(sin(x))`` at 0.5).

    Notes
    -----
    The square wave's antiderivative is piecewise linear: ``2 pi (2 duty - 1)`` per whole period plus
    the phase's part; the sine's is ``-cos(x)``. A zero-length interval gives the instantaneous value.
    """
    x0, x1 = np.asarray(phase_start, dtype=np.float64), np.asarray(phase_end, dtype=np.float64)
    span = x1 - x0
    short = np.abs(span) < 1e-12
    safe = np.where(short, 1.0, span)  # the division is computed for the short spans too, then discarded
    if waveform == "square":
        value = (_square_integral(x1, duty) - _square_integral(x0, duty)) / safe
        instant = np.where(np.mod(x0, 2 * math.pi) < 2 * math.pi * duty, 1.0, -1.0)
        return np.asarray(np.where(short, instant, value))
    value = (np.cos(x0) - np.cos(x1)) / safe
    return np.asarray(np.where(short, np.sin(x0), value))


@dataclass(frozen=True)
class FrameTruth:
    """What a frame shows, exactly.

    Attributes
    ----------
    pixels_px : ndarray, shape (n, 2)
        True centroid of each beacon's focal spot (``u, v``) [px]; NaN where not drawn.
    visible : ndarray of bool, shape (n,)
        The whole spot is on the sensor (its centre at least 3 PSF sigmas and a pixel inside the edges),
        in the true camera's field of view, facing the receiver.
    signal_e : ndarray, shape (n,)
        Electrons in the spot at the mean modulation level (before clipping).
    drawn : ndarray of bool, shape (n,)
        Drawn at all (a spot cut by the image edge included).
    """

    index: int
    time_s: float
    position_m: FloatArray
    rotation: Rotation
    segment: int
    moving: bool
    pixels_px: FloatArray
    visible: NDArray[np.bool_]
    signal_e: FloatArray
    drawn: NDArray[np.bool_]


@dataclass(frozen=True)
class Frame:
    """A rendered frame: ``image`` ``(H, W)`` (mono) or ``(H, W, 3)`` (RGB), uint8 for 8 bits, else
    uint16 holding ``bit_depth`` bits."""

    index: int
    time_s: float
    image: NDArray[np.integer]
    truth: FrameTruth


def _background_table(
    mean_e: float, read_e: float, gain: float, black: float, full_well: float, top: int
) -> NDArray[np.float64]:
    """Inverse CDF (2^16 entries) of a dark pixel's value: Poisson electrons plus Gaussian read noise,
    times the gain, plus the black level, clipped, rounded."""
    spread = math.sqrt(mean_e) if mean_e > 0 else 0.0
    # +-12 sigma (and 12 electrons): the Poisson mass left out is far below the table's 2^-16 resolution
    electrons = np.arange(max(0, math.floor(mean_e - 12 * spread - 12)), math.ceil(mean_e + 12 * spread + 12) + 1)
    weight = stats.poisson.pmf(electrons, mean_e) if mean_e > 0 else (electrons == 0).astype(np.float64)
    centre = black + gain * np.minimum(electrons, full_well)
    sd = gain * read_e
    low = max(0, math.floor(centre.min() - 12 * sd - 2))
    high = min(top, math.ceil(centre.max() + 12 * sd + 2))
    levels = np.arange(low, high + 1)
    if sd > 0:
        edges = np.concatenate([levels - 0.5, [levels[-1] + 0.5]])
        cdf = stats.norm.cdf((edges[None, :] - centre[:, None]) / sd)
        cdf[:, 0], cdf[:, -1] = 0.0, 1.0  # clipping folds the tails onto the end levels
        mass = weight @ np.diff(cdf, axis=1)
    else:
        mass = np.bincount(
            np.clip(np.rint(centre), low, high).astype(np.int64) - low, weights=weight, minlength=len(levels)
        )
    cumulative = np.cumsum(mass) / mass.sum()
    quantiles = (np.arange(2**_noise.TABLE_BITS) + 0.5) / 2**_noise.TABLE_BITS  # bin centres: a uniform draw picks one
    # np.minimum: a last cumulative value a round-off below 1 would otherwise index past the end
    return np.asarray(levels[np.minimum(np.searchsorted(cumulative, quantiles), len(levels) - 1)], dtype=np.float64)


def coverage(outline_px: FloatArray | list[FloatArray], u0: int, v0: int, width: int, height: int) -> FloatArray:
    """Share ``(height, width)`` of each pixel of the box at ``(u0, v0)`` inside a closed outline
    ``(k, 2)`` [px] (or any of a list of them), by filling it on a finer grid (:data:`_SUPERSAMPLED_PX`)."""
    factor = int(np.clip(_SUPERSAMPLED_PX // max(width, height, 1), 2, 16))
    shift = 8  # fillPoly's fixed-point vertices: 1/256 of a sub-pixel
    # a pixel c spans [c - 1/2, c + 1/2]: its sub-pixel j has its centre at u0 - 1/2 + (j + 1/2) / factor
    outlines = outline_px if isinstance(outline_px, list) else [outline_px]
    # far off the box: clipped to a margin, so the fixed-point vertices fit in 32 bits
    margin = np.array([width, height]) * factor
    points = [np.clip(((o - [u0, v0] + 0.5) * factor - 0.5), -margin, 2 * margin) * 2**shift for o in outlines]
    mask = np.zeros((height * factor, width * factor), dtype=np.uint8)
    cv2.fillPoly(mask, [np.rint(p).astype(np.int32) for p in points], 1, lineType=cv2.LINE_8, shift=shift)
    return np.asarray(mask.reshape(height, factor, width, factor).mean(axis=(1, 3)), dtype=np.float64)


@dataclass(frozen=True)
class _Emitter:
    """A beacon, or its mirror image, on one frame."""

    beacon: int
    """Whose modulation it carries."""
    pixel_px: FloatArray
    signal_e: float
    outline_px: FloatArray | None
    """A round LED's projected outline ``(k, 2)``; ``None`` for a point."""


@dataclass(frozen=True)
class _Light:
    """Something bright on a frame: its box ``(u0, u1, v0, v1)`` and its electrons on a box of pixels."""

    box: tuple[int, int, int, int]
    electrons: Callable[[NDArray[np.int64], NDArray[np.int64]], FloatArray]


class Renderer:
    """Frames of one scene.

    Parameters
    ----------
    scene : Scene
    noise : bool
        ``False``: every pixel its expected value, rounded (an ideal sensor, for tests).
    """

    def __init__(self, scene: Scene, *, noise: bool = True) -> None:
        self.scene = scene
        self.noise = noise
        sensor = scene.sensor
        self.dtype = np.uint8 if sensor.bit_depth == 8 else np.uint16
        self.channels = scene.colour_channels
        self.shape = (scene.true_camera.height_px, scene.true_camera.width_px)
        self.ambient_e = sensor.ambient_e_per_s * sensor.exposure_s
        table = _background_table(
            self.ambient_e, sensor.read_noise_e, sensor.gain_dn_per_e, sensor.black_level_dn, sensor.full_well_e,
            sensor.max_dn,
        )  # fmt: skip
        self.table = table.astype(self.dtype)
        self.flat_level = self.dtype(
            min(
                round(sensor.black_level_dn + sensor.gain_dn_per_e * min(self.ambient_e, sensor.full_well_e)),
                sensor.max_dn,
            )
        )
        self.radius = math.ceil(_PSF_REACH * sensor.psf_sigma_px) + 1
        self._tones(scene)
        emitters = np.array(scene.led.colour, dtype=np.float64)
        mixing = np.ones((1, 3)) if self.channels == 1 else np.array(sensor.crosstalk or np.eye(3))
        self.weights = mixing * emitters[None, :] / emitters.sum()  # (channels, emitters)
        self.vignetting = any(sensor.vignetting)
        index = {beacon_id: k for k, beacon_id in enumerate(scene.beacons.ids)}
        self.mirrors = [(index[r.beacon], np.array(r.plane_point_m), _unit(r.plane_normal), r.reflectance)
                        for r in scene.reflections]  # fmt: skip

    def _tones(self, scene: Scene) -> None:
        """Per beacon and emitter (red, green, blue): its identifier frequencies [Hz] (NaN padded) and phases."""
        # a stream of its own: the tones do not depend on which frames are rendered, or in what order
        rng = np.random.default_rng([scene.seed, 1])
        codes = [scene.beacons.codes[beacon_id] for beacon_id in scene.beacons.ids]
        longest = max(max((len(values) for values in code.values()), default=1) for code in codes)
        frequencies = np.full((len(codes), 3, max(longest, 1)), np.nan)
        for b, code in enumerate(codes):
            for e, colour in enumerate(COLOURS):
                values = code.get("luma", code.get(colour, []))  # a luma code drives the three emitters alike
                frequencies[b, e, : len(values)] = values
        ids = scene.identification
        # each LED's own small error, the same on its emitters: a fixed part and a share of the frequency
        spread = ids.frequency_error_hz + ids.frequency_error_fraction * np.max(
            np.nan_to_num(frequencies), axis=1, keepdims=True
        )
        if ids.frequency_error_hz > 0 or ids.frequency_error_fraction > 0:  # no draw otherwise: phases as before
            draws = rng.uniform(-1.0, 1.0, size=(len(codes), 1, max(longest, 1)))
            frequencies = frequencies + np.nan_to_num(draws * spread)
        self.frequencies = frequencies
        phases = rng.uniform(0.0, 2 * math.pi, size=(len(codes), 1, max(longest, 1)))
        self.phases = np.broadcast_to(phases, frequencies.shape)

    def drive(self, beacon: int, start_s: FloatArray) -> FloatArray:
        """Exposure-averaged drive ``(..., 3)`` of a beacon's emitters for exposures starting at ``start_s``
        [s]: ``1 + depth * mean_k w(2 pi f_k t + phi_k)``, DC (1) for an emitter without identifiers."""
        scene = self.scene
        t0 = np.asarray(start_s, dtype=np.float64)[..., None, None]  # against (emitters, identifiers)
        f, phi = self.frequencies[beacon], self.phases[beacon]
        x0 = 2 * math.pi * f * t0 + phi
        x1 = x0 + 2 * math.pi * f * scene.sensor.exposure_s
        present = np.isfinite(f)
        ids = scene.identification
        # the NaN padding is masked out anyway: zeros keep it out of the waveform arithmetic
        waves = np.where(
            present, exposure_mean(ids.waveform, np.nan_to_num(x0), np.nan_to_num(x1), ids.duty_cycle), 0.0
        )
        count = np.maximum(present.sum(axis=-1), 1)  # no identifiers: waves are all 0, the drive is DC
        return np.asarray(1.0 + ids.depth * waves.sum(axis=-1) / count)

    def _outlines(
        self, centres_m: FloatArray, normals: FloatArray, position: FloatArray, rotation: Rotation
    ) -> FloatArray:
        """Projected outlines ``(n, k, 2)`` [px] of round LEDs at ``centres_m`` facing ``normals`` (NaN where
        a point is out of view)."""
        rim = disc_rim(centres_m, normals, self.scene.led.diameter_m / 2.0, _OUTLINE_POINTS)
        body = global_to_body(rotation, rim - np.asarray(position)[..., None, :])
        return self.scene.true_camera.model_pixels(unit_vectors(body))

    def _viewpoints(self, time_s: float) -> tuple[FloatArray, Rotation]:
        """Where each beacon is imaged from at a frame: positions ``(n, 3)`` and ``n`` rotations, the
        frame's pose for all, or with a rolling shutter the pose at each beacon's own row's time (a moving
        receiver's skew)."""
        scene, count = self.scene, len(self.scene.beacons)
        if scene.sensor.shutter == "rolling" and scene.true_camera.row_rate_hz is not None:
            _, rows = scene.trajectory.row_timed_poses(scene.true_camera, time_s, scene.beacons.positions)
            return rows.positions_m, rows.rotations
        poses = scene.trajectory.poses(np.full(count, time_s))
        return poses.positions_m, poses.rotations

    def truth(self, index: int) -> FrameTruth:
        """The ground truth of frame ``index``."""
        scene = self.scene
        time = index / scene.fps
        poses = scene.trajectory.poses(time)
        position, rotation = poses.positions_m[0], poses.rotations[0]
        drawn, pixels, signal, extent = self._view(
            scene.beacons.positions, np.broadcast_to(DOWN, (len(scene.beacons), 3)), *self._viewpoints(time)
        )
        margin = 3.0 * scene.sensor.psf_sigma_px + 1.0  # the whole spot on the sensor
        camera = scene.true_camera
        with np.errstate(invalid="ignore"):
            whole = (extent[:, 0] >= margin) & (extent[:, 1] <= camera.width_px - 1 - margin)
            whole &= (extent[:, 2] >= margin) & (extent[:, 3] <= camera.height_px - 1 - margin)
        return FrameTruth(
            index, time, position, rotation, int(poses.segment[0]), bool(poses.moving[0]), pixels, drawn & whole,
            signal, drawn,
        )  # fmt: skip

    def _view(
        self, centres_m: FloatArray, normals: FloatArray, position: FloatArray, rotation: Rotation
    ) -> tuple[NDArray[np.bool_], FloatArray, FloatArray, FloatArray]:
        """Emitters at ``centres_m`` facing ``normals``, seen from a pose (or one pose per emitter: ``(n, 3)``
        positions and ``n`` rotations): drawn, pixels (NaN where not),
        electrons at the drive's mid level, and the extent ``u0, u1, v0, v1`` of each spot's centre (a
        round LED: of its outline)."""
        scene = self.scene
        body = unit_vectors(global_to_body(rotation, centres_m - position))
        projection = scene.true_camera.project(body)
        # 2 pi / (m + 1) undoes the Lambertian normalisation: gain 1 for the beacon 1 m away on both axes
        gain = lambertian_gain(
            centres_m, position, order=scene.led.lambertian_order, transmitter_normals=normals,
            receiver_normals=rotation.apply([0.0, 0.0, 1.0]),
        ) * (2.0 * math.pi / (scene.led.lambertian_order + 1.0))  # fmt: skip
        drawn = projection.visible & (gain > 0.0)
        pixels = np.where(drawn[:, None], projection.pixels, np.nan)
        extent = np.column_stack([pixels[:, 0], pixels[:, 0], pixels[:, 1], pixels[:, 1]])
        if scene.led.diameter_m > 0 and drawn.any():
            rims = self._outlines(centres_m, normals, position, rotation)
            drawn &= np.all(np.isfinite(rims), axis=(1, 2))  # a rim out of what the lens images: not drawn
            with np.errstate(invalid="ignore"):
                extent = np.column_stack(
                    [rims[..., 0].min(1), rims[..., 0].max(1), rims[..., 1].min(1), rims[..., 1].max(1)]
                )
            extent[~drawn] = np.nan
            pixels[~drawn] = np.nan
        signal = np.where(drawn, scene.led.flux_e_per_s * scene.sensor.exposure_s * gain, 0.0)
        return drawn, pixels, signal, extent

    def _emitters(self, truth: FrameTruth) -> list[_Emitter]:
        """The beacons drawn on a frame, then their mirror images."""
        scene, diameter = self.scene, self.scene.led.diameter_m
        position, rotation = truth.position_m, truth.rotation
        positions, rotations = self._viewpoints(truth.time_s)  # each beacon's, as truth() drew it

        def outline(centre: FloatArray, normal: FloatArray, at: tuple[FloatArray, Rotation]) -> FloatArray | None:
            return self._outlines(centre[None], normal[None], *at)[0] if diameter > 0 else None

        down = np.asarray(DOWN, dtype=np.float64)
        out = [
            _Emitter(
                int(b),
                truth.pixels_px[b],
                float(truth.signal_e[b]),
                outline(scene.beacons.positions[b], down, (positions[b], rotations[b])),
            )
            for b in np.flatnonzero(truth.drawn)
        ]
        for beacon, point, normal, reflectance in self.mirrors:
            source = scene.beacons.positions[beacon]
            if np.dot(source - point, normal) <= 0 or np.dot(position - point, normal) <= 0:
                continue  # the beacon or the camera behind the mirror
            image = source - 2.0 * np.dot(source - point, normal) * normal
            facing = down - 2.0 * np.dot(down, normal) * normal
            drawn, pixels, signal, _ = self._view(image[None], facing[None], position, rotation)
            if drawn[0]:
                rim = outline(image, facing, (position, rotation))
                out.append(_Emitter(beacon, pixels[0], reflectance * float(signal[0]), rim))
        return out

    def _spot(self, emitter: _Emitter, time_s: float, rows: NDArray[np.int64], cols: NDArray[np.int64]) -> FloatArray:
        """Mean electrons ``(rows, cols, channels)`` of one emitter's spot on a box of pixels."""
        sensor, camera = self.scene.sensor, self.scene.true_camera
        if emitter.outline_px is None:
            sigma = sensor.psf_sigma_px * math.sqrt(2.0)  # the Gaussian's CDF is erf(x / (sigma sqrt 2))
            u, v = emitter.pixel_px
            # the spot integrated over each pixel, [c - 1/2, c + 1/2]: separable in x and y
            wx = 0.5 * (special.erf((cols + 0.5 - u) / sigma) - special.erf((cols - 0.5 - u) / sigma))
            wy = 0.5 * (special.erf((rows + 0.5 - v) / sigma) - special.erf((rows - 0.5 - v) / sigma))
            shape = wy[:, None] * wx[None, :]
        else:
            # the LED's outline filled, then blurred by the focal spot: its light spread evenly over its image
            area = coverage(emitter.outline_px, int(cols[0]), int(rows[0]), len(cols), len(rows))
            total = area.sum()
            if total <= 0:
                return np.zeros((len(rows), len(cols), self.channels))
            shape = cv2.GaussianBlur(area, (0, 0), sensor.psf_sigma_px, borderType=cv2.BORDER_CONSTANT) / total
        signal = emitter.signal_e * shape
        if sensor.shutter == "rolling":
            lines = rows if camera.readout == "rows" else cols
            factor = (
                self.drive(emitter.beacon, time_s + camera.row_times_s(lines)) @ self.weights.T
            )  # (lines, channels)
            if camera.readout == "rows":
                return np.asarray(signal[:, :, None] * factor[:, None, :])
            return np.asarray(signal[:, :, None] * factor[None, :, :])
        factor = self.weights @ self.drive(emitter.beacon, np.array(time_s))
        return np.asarray(signal[:, :, None] * factor)

    def _lights(self, truth: FrameTruth) -> list[_Light]:
        """The boxes of a frame's spots and distractors."""
        height, width = self.shape
        reach = self.radius
        lights = []

        def box(u_low: float, u_high: float, v_low: float, v_high: float) -> tuple[int, int, int, int] | None:
            u0, u1 = max(0, math.floor(u_low) - reach), min(width - 1, math.ceil(u_high) + reach)
            v0, v1 = max(0, math.floor(v_low) - reach), min(height - 1, math.ceil(v_high) + reach)
            return (u0, u1, v0, v1) if u0 <= u1 and v0 <= v1 else None

        for emitter in self._emitters(truth):
            points = emitter.pixel_px[None] if emitter.outline_px is None else emitter.outline_px
            where = box(points[:, 0].min(), points[:, 0].max(), points[:, 1].min(), points[:, 1].max())
            if where is not None:
                lights.append(_Light(where, functools.partial(self._spot, emitter, truth.time_s)))
        for distractor in self.scene.distractors:
            cells = self._rectangle(distractor, truth.position_m, truth.rotation)
            if not cells:
                continue
            points = np.concatenate(cells)
            where = box(points[:, 0].min(), points[:, 0].max(), points[:, 1].min(), points[:, 1].max())
            if where is not None:
                level = distractor.radiance_e_per_s * self.scene.sensor.exposure_s

                def panel(
                    r: NDArray[np.int64], c: NDArray[np.int64], o: list[FloatArray] = cells, e: float = level
                ) -> FloatArray:
                    share = coverage(o, int(c[0]), int(r[0]), len(c), len(r))
                    return np.repeat((e * share)[:, :, None], self.channels, axis=2)

                lights.append(_Light(where, panel))
        return lights

    def _rectangle(self, distractor: Distractor, position: FloatArray, rotation: Rotation) -> list[FloatArray]:
        """A distractor's projected outline, as the quadrilaterals ``(4, 2)`` [px] of a grid of cells on
        it that lie in the camera's field of view (so a window half out of view is cut where the lens
        stops imaging); none when it faces away."""
        normal = _unit(distractor.normal)
        centre = np.array(distractor.centre_m)
        if np.dot(position - centre, normal) <= 0:
            return []
        along = np.array(distractor.along, dtype=np.float64)
        along = _unit(along - np.dot(along, normal) * normal)
        up = np.cross(normal, along)
        x = np.linspace(-0.5, 0.5, _EDGE_POINTS + 1) * distractor.size_m[0]
        y = np.linspace(-0.5, 0.5, _EDGE_POINTS + 1) * distractor.size_m[1]
        grid = centre + x[None, :, None] * along + y[:, None, None] * up  # (rows, columns, 3)
        camera = self.scene.true_camera
        projection = camera.project(global_to_body(rotation, grid - position))
        pixels, seen = projection.pixels, projection.in_fov
        corners = np.stack([pixels[:-1, :-1], pixels[:-1, 1:], pixels[1:, 1:], pixels[1:, :-1]], axis=2)
        inside = seen[:-1, :-1] & seen[:-1, 1:] & seen[1:, 1:] & seen[1:, :-1]
        return list(corners[inside])

    def _vignetting(self, rows: NDArray[np.int64], cols: NDArray[np.int64]) -> FloatArray:
        """Relative illumination ``(rows, cols)`` of the sensor's vignetting."""
        a1, a2, a3 = self.scene.sensor.vignetting
        camera = self.scene.true_camera
        cu, cv = camera.principal_point
        half_diagonal = math.hypot(camera.width_px, camera.height_px) / 2.0
        r2 = ((cols[None, :] - cu) ** 2 + (rows[:, None] - cv) ** 2) / half_diagonal**2
        return np.asarray(np.clip(1.0 + r2 * (a1 + r2 * (a2 + r2 * a3)), 0.0, None))

    def _pixels(self, electrons: FloatArray, rng: np.random.Generator) -> NDArray[np.integer]:
        """Pixel values of mean electrons: shot and read noise (unless an ideal sensor), gain, black
        level, full-well and bit-depth clipping."""
        sensor = self.scene.sensor
        if self.noise:
            electrons = rng.poisson(electrons) + rng.normal(0.0, sensor.read_noise_e, electrons.shape)
        values = sensor.black_level_dn + sensor.gain_dn_per_e * np.clip(electrons, None, sensor.full_well_e)
        return np.clip(np.rint(values), 0, sensor.max_dn).astype(self.dtype)

    def frame(self, index: int) -> Frame:
        """Render frame ``index`` (time ``index / fps``)."""
        scene = self.scene
        truth = self.truth(index)
        height, width = self.shape
        image = np.empty((height, width, self.channels), dtype=self.dtype)
        rng = np.random.default_rng([scene.seed, 2, index])
        if self.vignetting:  # a background that varies over the sensor: drawn pixel by pixel
            shading = self._vignetting(np.arange(height), np.arange(width))
            for c in range(self.channels):
                image[:, :, c] = self._pixels(self.ambient_e * shading, rng)
        for c in range(self.channels if not self.vignetting else 0):
            if self.noise:
                # one key per seed, frame and channel: no two coincide for fewer than 1_000_003 frames
                key = np.uint64((scene.seed * 1_000_003 + index) * 4 + c)
                _noise.fill_background(image[:, :, c], self.table, key)
            else:
                image[:, :, c] = self.flat_level
        lights = self._lights(truth)
        for u0, u1, v0, v1 in (light.box for light in lights):  # each box with every light that reaches into it
            rows, cols = np.arange(v0, v1 + 1), np.arange(u0, u1 + 1)
            # the box replaces the background drawn above, so it carries the ambient light itself
            electrons = np.full((len(rows), len(cols), self.channels), self.ambient_e, dtype=np.float64)
            for other in lights:
                a0, a1, b0, b1 = other.box
                if a0 <= u1 and a1 >= u0 and b0 <= v1 and b1 >= v0:
                    electrons += other.electrons(rows, cols)
            if self.vignetting:
                electrons *= self._vignetting(rows, cols)[:, :, None]
            image[v0 : v1 + 1, u0 : u1 + 1, :] = self._pixels(electrons, rng)
        return Frame(index, truth.time_s, image[:, :, 0] if self.channels == 1 else image, truth)

    def frames(self, start: int = 0, stop: int | None = None) -> Iterator[Frame]:
        """Frames ``start`` to ``stop`` (default: the whole scene), one at a time."""
        end = self.scene.frame_count if stop is None else min(stop, self.scene.frame_count)
        for index in range(start, end):
            yield self.frame(index)


def render_clip(scene: Scene, path: Path, frames: int, *, noise: bool = True, period: int | None = None) -> Path:
    """Render ``frames`` frames of ``scene`` to an H.264 file at ``path`` (CRF 12) and return the path:
    the benchmarks' and ``optiloc compile``'s clips. ``period``: render that many and repeat them,
    exact for a static noise-free scene whose identifiers all fit the window."""
    from optiloc.video import VideoWriter  # PyAV: loaded when a clip is written, not on import

    renderer = Renderer(scene, noise=noise)
    camera = scene.true_camera
    unique = [renderer.frame(k).image for k in range(period)] if period else []
    with VideoWriter(path, scene.fps, camera.width_px, camera.height_px, codec="h264", crf=12) as writer:
        for k in range(frames):
            writer.write(unique[k % period] if period else renderer.frame(k).image)
    return path


def _unit(vector: tuple[float, float, float] | FloatArray) -> FloatArray:
    """``vector`` over its length (:class:`InputError` for a zero vector)."""
    array = np.asarray(vector, dtype=np.float64)
    length = float(np.linalg.norm(array))
    if not length > 0:
        raise InputError(f"expected a direction, got the zero vector {tuple(array.tolist())}")
    return array / length
