"""Frames -> spots -> tracks -> per-channel intensity series and centroids, window by window.

Spots (paper 001 section II.A: the location of a focal spot is "defined by the geometric mean (i.e.,
centre) of the intensity profile"): pixels above the background by a threshold (a multiple of the
background's noise, measured on a sparse sample of the frame), 8-connected blobs, intensity-weighted
sub-pixel centroids; blobs too small, too large or touching the border are rejected.

Tracks: a full-frame search runs on the first frame and every ``detect_every`` frames after; between,
each track is measured only in a box around its predicted position (last position plus velocity), the
box's border median its local background. A track is bright when its peak stands above the threshold;
through dark frames (its modulation off) it keeps its predicted position; after ``max_dark_s`` without
a bright frame it is dropped. Every frame each track records its background-subtracted sum per colour
channel (the luma, or red/green/blue for colour codes) and, when bright, its centroid.

Windows: every ``hop`` frames, the tracks that cover the last ``window`` frames hand over their
intensity series (for the temporal decoder) and their centroid at the window's centre time (a weighted
quadratic fit over the bright frames, so a moving receiver's spot is placed where it was mid-window).
A track found by the search up to ``detect_every`` frames (at most a tenth of the window) after the
window began still serves it: its missed first frames take its mean, where the decoder's Hann window
gives them almost no weight (at a tenth of the window, 0.1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from optiloc import _spots
from optiloc.errors import InputError
from optiloc.video import FramePlanes, rgb_from_yuv

__all__ = ["ExtractSettings", "Tracker", "WindowSeries", "background_level", "find_spots"]

FloatArray = NDArray[np.float64]
_SAMPLE_STEP = 16
"""The background is measured on every 16th pixel of every 16th row."""
_VELOCITY_GAIN = 0.1
"""How much of a prediction's miss [px/frame] goes into a track's velocity: a dim spot's centroid jitters
by a pixel from frame to frame, its motion (0.5 m/s at 1 m: about 1 px/frame) is steady."""
_MIN_RADIUS_PX = 3
"""Smallest box half-width, however close two spots are."""
LARGEST_SPOT_SHARE = 0.25
"""The widest spot, as a share of the frame's shorter side (1080p: 270 px across): a lens defocused or
a large LED close by makes spots of 10 to several hundred pixels; a bright patch wider than this is a
lamp or a window, not a beacon's focal spot."""
_SUM_SIGMA = 4.0
"""A bright frame's box sum stands this many of its noise standard deviations above its background."""
_BACKGROUND_RATE = 1.0 / 16.0
"""Weight of a frame in a track's running background (about 16 frames' memory)."""
_TRACK_ARRAYS = (
    "alive",
    "number",
    "birth",
    "last_bright",
    "position",
    "velocity",
    "radius",
    "sums",
    "centroid",
    "weight",
    "background",
    "seen",
    "nominal",
)


@dataclass(frozen=True)
class ExtractSettings:
    """How spots are found and followed (a blob within a larger one's disc is part of it:
    :func:`find_spots`).

    Attributes
    ----------
    threshold_sigma : float
        Detection threshold over the background, in background noise standard deviations.
    min_contrast_dn : float
        ... and at least this many pixel values.
    min_area_px, max_area_px : int
        Blobs outside this range are not spots (noise; a window, a lamp). ``max_area_px`` ``None`` (the
        default): the disc :data:`LARGEST_SPOT_SHARE` of the frame's shorter side across
        (:meth:`largest_spot_px`).
    border_px : int
        Blobs within this many pixels of the image border are rejected (a cut spot biases its centroid).
    detect_every : int
        Frames between full-frame searches for new spots.
    max_dark_s : float
        A track with no bright frame for this long is dropped [s].
    margin_px : int
        A track's box reaches this far beyond its spot's extent.
    """

    threshold_sigma: float = 8.0
    min_contrast_dn: float = 3.0
    min_area_px: int = 2
    max_area_px: int | None = None
    border_px: int = 3
    detect_every: int = 12
    max_dark_s: float = 0.1
    margin_px: int = 4

    def __post_init__(self) -> None:
        for name in ("threshold_sigma", "min_contrast_dn", "max_dark_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InputError(f"{name}: expected a positive number, got {value!r}")
        for name in ("min_area_px", "max_area_px", "detect_every", "margin_px"):
            value = getattr(self, name)
            if value is not None and (int(value) != value or value < 1):
                raise InputError(f"{name}: expected a positive integer, got {value!r}")
        if self.max_area_px is not None and self.max_area_px < self.min_area_px:
            raise InputError("max_area_px must be at least min_area_px")

    def largest_spot_px(self, width: int, height: int) -> tuple[int, int]:
        """The largest spot's area [px] and its box's half-width [px] on a ``width`` x ``height`` frame."""
        across = LARGEST_SPOT_SHARE * min(width, height)
        area = self.max_area_px or max(self.min_area_px, math.ceil(math.pi / 4.0 * across**2))
        return area, math.ceil(math.sqrt(area / math.pi)) + self.margin_px


def background_level(plane: NDArray[np.generic]) -> tuple[float, float]:
    """Background level and noise standard deviation of a frame, from a sparse sample: the median, and
    1.4826 times the median absolute deviation (at least a pixel-value quantum's 1/sqrt(12))."""
    sample = np.asarray(plane[::_SAMPLE_STEP, ::_SAMPLE_STEP], dtype=np.float64)
    # median and MAD: the few spot pixels in the sample do not move them, as they would a mean and sigma
    level = float(np.median(sample))
    spread = 1.4826 * float(np.median(np.abs(sample - level)))  # 1.4826 MAD = sigma for Gaussian noise
    # a noiseless 8-bit background has MAD 0; its rounding alone is 1/sqrt(12) of a value
    return level, max(spread, 1.0 / math.sqrt(12.0))


def find_spots(
    plane: NDArray[np.generic],
    settings: ExtractSettings = ExtractSettings(),
    *,
    scratch: tuple[NDArray[np.int32], NDArray[np.int64]] | None = None,
    generation: int = 1,
    level: tuple[float, float] | None = None,
) -> FloatArray:
    """Spots of one image: rows of :data:`optiloc._spots.STATS` plus the centroid, ``(n, 12)``:
    area, sum, sum u, sum v, u min, u max, v min, v max, peak, border flag, u [px], v [px].

    Only blobs of an acceptable size away from the border are returned. ``scratch`` (the visited marks
    and the fill stack) and ``generation`` let a caller reuse memory across frames.

    Notes
    -----
    The centroid is the intensity-weighted mean of the background-subtracted blob, paper 001's [1]_
    "geometric mean (i.e., centre) of the intensity profile" (section II.A).

    References
    ----------
    .. [1] M. H. Bergen, A. Arafa, X. Jin, R. Klukas, and J. F. Holzman, "Characteristics of angular
       precision and dilution of precision for optical wireless positioning," *J. Lightw. Technol.*,
       vol. 33, no. 20, pp. 4253-4260, Oct. 2015 (DOI not verified).
    """
    background, noise = background_level(plane) if level is None else level
    threshold = max(settings.threshold_sigma * noise, settings.min_contrast_dn)
    rows, columns = plane.shape
    largest = settings.largest_spot_px(columns, rows)[0]
    visited, stack = scratch or (np.zeros((rows, columns), dtype=np.int32), np.empty((4 * largest, 2), np.int64))
    blobs = _spots.detect(plane, background, threshold, visited, generation, 4096, stack)  # at most 4096 blobs
    if len(blobs) == 0:
        return np.empty((0, 12))
    # column 9 is the border flag: 1 touching the image edge, 2 too large for the fill stack
    keep = (blobs[:, 0] >= settings.min_area_px) & (blobs[:, 0] <= largest) & (blobs[:, 9] == 0)
    edge = settings.border_px
    keep &= (blobs[:, 4] >= edge) & (blobs[:, 5] <= columns - 1 - edge) & (blobs[:, 6] >= edge)
    keep &= (blobs[:, 7] <= rows - 1 - edge) & (blobs[:, 1] > 0)  # a positive sum: the centroid divides by it
    # a large soft spot's rim breaks into specks just above the threshold: a blob within a large blob's
    # disc (the radius of its area, grown by the box margin) is part of it, whether the large one is a
    # spot or not (a lamp); a small spot (within the disc of twice the margin) takes in nothing, so a faint
    # neighbour of a bright small spot stays a spot
    sums = np.where(blobs[:, 1] > 0, blobs[:, 1], 1.0)
    centres = blobs[:, 2:4] / sums[:, None]
    large = blobs[:, 0] > math.pi * (2 * settings.margin_px) ** 2
    if large.any():
        reach = np.sqrt(blobs[large, 0] / math.pi) + settings.margin_px
        distance = np.linalg.norm(centres[:, None] - centres[large][None], axis=-1)  # (blobs, large ones)
        keep &= ~np.any((distance <= reach[None]) & (blobs[:, 0][:, None] < blobs[large, 0][None]), axis=1)
    return np.column_stack([blobs[keep], centres[keep]])


@dataclass(frozen=True)
class WindowSeries:
    """What the tracks that cover one window hand over.

    Attributes
    ----------
    start_index, end_index : int
        First and last frame of the window.
    times_s : ndarray, shape (W,)
        Frame times.
    series : ndarray, shape (k, W, C)
        Background-subtracted sum of each track's box per frame and colour channel.
    centroids_px : ndarray, shape (k, 2)
        Each track's centroid at the window's centre time.
    centroid_sigma_px : ndarray, shape (k,)
        Standard error of that centroid (from the fit's residuals).
    bright : ndarray of int, shape (k,)
        Frames in which each track was bright.
    tracks : ndarray of int, shape (k,)
        Track numbers.
    frame_centroids_px : ndarray, shape (k, W, 2)
        Each track's centroid in each frame (where it was bright: ``frame_weights > 0``).
    frame_weights : ndarray, shape (k, W)
        Each track's weight (background-subtracted sum) in each frame; 0 where it was not bright.
    frame_sigma_px : ndarray, shape (k,)
        Standard deviation of one frame's centroid about the track's fitted path [px].
    spot_radius_px : ndarray, shape (k,)
        Each track's spot radius when it was found (half its extent) [px]; empty: not known.
    """

    start_index: int
    end_index: int
    times_s: FloatArray
    series: FloatArray
    centroids_px: FloatArray
    centroid_sigma_px: FloatArray
    bright: NDArray[np.int64]
    tracks: NDArray[np.int64]
    damaged: int = 0
    """Frames of the window the decoder reported errors in."""
    frame_centroids_px: FloatArray = field(default_factory=lambda: np.empty((0, 0, 2)), repr=False)
    frame_weights: FloatArray = field(default_factory=lambda: np.empty((0, 0)), repr=False)
    frame_sigma_px: FloatArray = field(default_factory=lambda: np.empty(0), repr=False)
    spot_radius_px: FloatArray = field(default_factory=lambda: np.empty(0), repr=False)

    @property
    def centre_time_s(self) -> float:
        return float(self.times_s.mean())

    @property
    def evenly_spaced(self) -> bool:
        """No dropped or repeated frames in the window."""
        steps = np.diff(self.times_s)
        return bool(len(steps) == 0 or np.all(np.abs(steps / np.median(steps) - 1.0) < 0.25))


class Tracker:
    """Follows spots through a stream of frames and hands over window after window.

    Parameters
    ----------
    width, height : int
        Frame size [px].
    fps : float
        Frame rate [Hz].
    colours : tuple of str
        The plan's channels: ``("luma",)`` or some of red, green, blue.
    window, hop : int
        Window and hop [frames].
    """

    def __init__(
        self, width: int, height: int, fps: float, colours: tuple[str, ...], window: int, hop: int,
        settings: ExtractSettings = ExtractSettings(),
    ) -> None:  # fmt: skip
        if window < 2 or hop < 1:
            raise InputError(f"window ({window} frames) must be at least 2 and hop ({hop}) at least 1")
        self.width, self.height, self.fps = width, height, fps
        self.colours, self.window, self.hop, self.settings = colours, window, hop, settings
        self.channels = len(colours)
        self.max_dark = max(1, round(settings.max_dark_s * fps))
        self.late_start = min(settings.detect_every, window // 10)
        """A track found this many frames into a window still serves it."""
        capacity = 64  # track slots; doubled by _free_slot when a scene has more spots
        self.alive = np.zeros(capacity, dtype=bool)
        self.number = np.zeros(capacity, dtype=np.int64)
        self.birth = np.zeros(capacity, dtype=np.int64)
        self.last_bright = np.zeros(capacity, dtype=np.int64)
        self.position = np.zeros((capacity, 2))
        self.velocity = np.zeros((capacity, 2))
        self.radius = np.zeros(capacity, dtype=np.int64)
        self.sums = np.zeros((capacity, window, self.channels))
        self.centroid = np.zeros((capacity, window, 2))
        self.weight = np.zeros((capacity, window))
        self.background = np.zeros((capacity, 4))  # running border levels: luma, then R, G, B or U, V
        self.seen = np.zeros(capacity, dtype=np.int64)
        self.nominal = np.zeros(capacity, dtype=np.int64)
        self.times = np.zeros(window)
        self.damaged = np.zeros(window, dtype=bool)
        self.count = 0
        self.created = 0
        self.detections = 0
        self.level: tuple[float, float] = (0.0, 1.0)
        largest, self._widest_box = settings.largest_spot_px(width, height)
        self._scratch = (np.zeros((height, width), dtype=np.int32), np.empty((4 * largest, 2), np.int64))

    # ------------------------------------------------------------------------------ per frame

    def _net(self, raw: FloatArray, slots: NDArray[np.intp], column: int, frame: int) -> FloatArray:
        """Background-subtracted sums of raw box measures: the background is each track's running mean of
        its box border (a fresh track: this frame's), so it is steady from frame to frame."""
        border = raw[:, 4]
        previous = self.background[slots, column]
        # an exponential running mean: steady from frame to frame, yet following a slow change of room light
        level = np.where(self.birth[slots] == frame, border, previous + _BACKGROUND_RATE * (border - previous))
        self.background[slots, column] = level
        return np.asarray(raw[:, 0] - level * raw[:, 5])  # the box sum less its pixels' share of background

    def _colour_sums(
        self, planes: FramePlanes, slots: NDArray[np.intp], centres: NDArray[np.int64], frame: int
    ) -> None:
        """Colour codes: background-subtracted sums of the plan's channels in the tracks' boxes."""
        if planes.rgb:
            values = [
                self._net(_spots.measure(planes.rgb[c], centres, self.radius[slots]), slots, 1 + c, frame)
                for c in range(self.channels)
            ]
            self.sums[slots, frame % self.window] = np.stack(values, axis=1)
            return
        if not planes.chroma:
            raise InputError(f"the video has no colour, but the codes use {', '.join(self.colours)}")
        sx, sy = planes.subsampling
        # the same box on the subsampled chroma planes; each chroma sample stands for sx * sy luma pixels
        small = np.column_stack([centres[:, 0] // sx, centres[:, 1] // sy])
        radii = np.maximum(self.radius[slots] // max(sx, sy), 1)
        u = self._net(_spots.measure(planes.chroma[0], small, radii), slots, 1, frame) * sx * sy
        v = self._net(_spots.measure(planes.chroma[1], small, radii), slots, 2, frame) * sx * sy
        luma = self.sums[slots, frame % self.window, 0]
        # the transform is linear, so background-subtracted sums convert like pixels (the offsets cancel)
        rgb = np.column_stack([luma, u, v]) @ rgb_from_yuv(planes.colorspace).T
        self.sums[slots, frame % self.window] = rgb[:, : self.channels]

    def _record(self, planes: FramePlanes, slots: NDArray[np.intp], frame: int, predict: bool) -> None:
        """Measure the tracks in ``slots`` on this frame (:func:`optiloc._spots.track`)."""
        threshold = max(self.settings.threshold_sigma * self.level[1], self.settings.min_contrast_dn)
        centres = _spots.track(
            planes.luma, slots, predict, frame, self.window, self.position, self.velocity, self.radius, self.nominal,
            self.birth, self.last_bright, self.seen, self.background, self.sums, self.centroid, self.weight,
            self.alive, self.max_dark, threshold, self.level[0], _SUM_SIGMA * self.level[1], _VELOCITY_GAIN,
            _BACKGROUND_RATE,
        )  # fmt: skip
        if self.colours != ("luma",):
            self._colour_sums(planes, slots, centres, frame)

    def update(self, planes: FramePlanes) -> WindowSeries | None:
        """Take one frame; return the window that ends with it, if one does."""
        frame = self.count
        luma = planes.luma
        if luma.shape != (self.height, self.width):
            raise InputError(
                f"frame {planes.index}: {luma.shape[1]}x{luma.shape[0]}, expected {self.width}x{self.height}"
            )
        self.times[frame % self.window] = planes.time_s  # ring buffers: row frame % window is this frame
        self.damaged[frame % self.window] = planes.damaged
        slots = np.flatnonzero(self.alive)
        if len(slots):
            self._record(planes, slots, frame, predict=True)  # tracks dark too long or off the frame end
        if frame % self.settings.detect_every == 0:
            self._detect(planes, frame)
        self.count += 1
        done = self.count
        if done >= self.window and (done - self.window) % self.hop == 0:
            return self._window(done - self.window, done - 1)
        return None

    def _detect(self, planes: FramePlanes, frame: int) -> None:
        self.detections += 1
        self.level = background_level(planes.luma)
        spots = find_spots(
            planes.luma, self.settings, scratch=self._scratch, generation=self.detections, level=self.level
        )
        slots = np.flatnonzero(self.alive)
        centres = spots[:, 10:12]
        extents = np.maximum(spots[:, 5] - spots[:, 4], spots[:, 7] - spots[:, 6]) / 2.0
        radii = np.clip(np.ceil(extents) + self.settings.margin_px, _MIN_RADIUS_PX + 1, self._widest_box)
        radii = radii.astype(np.int64)
        new = np.ones(len(spots), dtype=bool)
        if len(slots) and len(spots):
            positions = self.position[slots]  # (k, 2) against the spots (m, 2)
            # each blob's bounding box (u, v min and max), half a pixel beyond the outer pixel centres
            middle = (spots[:, [4, 6]] + spots[:, [5, 7]]) / 2.0
            half = (spots[:, [5, 7]] - spots[:, [4, 6]]) / 2.0 + 0.5
            inside = np.all(np.abs(positions[None] - middle[:, None]) <= half[:, None], axis=-1)  # (m, k)
            # Chebyshev distance, as the boxes are square: <= 0 when the spot lies within a track's box
            reach = np.max(np.abs(positions[None] - centres[:, None]), axis=-1) - self.radius[slots][None]
            merged = np.count_nonzero(inside, axis=1) > 1  # two followed spots in one blob: neither moves
            followed = ~merged & ((reach.min(axis=1) <= 0) | inside.any(axis=1))
            self.position[slots[np.argmin(reach[followed], axis=1)]] = centres[followed]  # re-centred
            new = ~merged & ~followed
        fresh: list[int] = []
        for centre, radius in zip(centres[new], radii[new], strict=True):
            if any(np.max(np.abs(self.position[s] - centre)) <= self.radius[s] for s in fresh):
                continue
            slot = self._free_slot()
            self.alive[slot], self.number[slot], self.birth[slot] = True, self.created, frame
            self.created += 1
            self.position[slot], self.velocity[slot], self.radius[slot] = centre, 0.0, int(radius)
            self.nominal[slot] = int(radius)
            self.last_bright[slot], self.seen[slot] = frame, 0
            fresh.append(slot)
        self._space()  # before the fresh tracks' first measure: their backgrounds from their own borders
        born = np.array([slot for slot in fresh if self.alive[slot]], dtype=np.intp)
        if len(born):
            self._record(planes, born, frame, predict=False)

    def _space(self) -> None:
        """Two tracks on one spot: the younger goes. Tracks near each other: each box stops short of
        the other's spot (half their distance), so neither sum nor border takes in the other's light."""
        slots = np.flatnonzero(self.alive)
        if len(slots) < 2:
            self.radius[slots] = self.nominal[slots]
            return
        order = slots[np.argsort(self.birth[slots], kind="stable")]
        gaps = np.max(np.abs(self.position[order, None, :] - self.position[None, order, :]), axis=-1)
        # within half a box of each other: one spot; triu over the birth order pairs older with younger
        twins = np.triu(gaps < self.nominal[order, None] / 2.0, 1)  # (older, younger) on one spot
        if twins.any():  # rare: the older of each pair keeps the spot, unless it has gone itself
            keep = np.ones(len(order), dtype=bool)
            for i in range(len(order)):
                if keep[i]:
                    keep[twins[i]] = False
            self.alive[order[~keep]] = False
            order, gaps = order[keep], gaps[np.ix_(keep, keep)]
        slots = order
        if len(slots) < 2:
            self.radius[slots] = self.nominal[slots]
            return
        np.fill_diagonal(gaps, np.inf)  # a track is not its own neighbour
        # half the gap to the nearest neighbour, less a pixel: two boxes never share a pixel
        room = np.floor((gaps.min(axis=1) - 1.0) / 2.0).astype(np.int64)
        self.radius[slots] = np.clip(room, _MIN_RADIUS_PX, self.nominal[slots])

    def _free_slot(self) -> int:
        free = np.flatnonzero(~self.alive)
        if len(free):
            return int(free[0])
        grow = len(self.alive)  # double every track array: amortised O(1) per new track
        for name in _TRACK_ARRAYS:
            array = getattr(self, name)
            setattr(self, name, np.concatenate([array, np.zeros_like(array)]))
        return grow

    # ------------------------------------------------------------------------------ per window

    def _window(self, start: int, end: int) -> WindowSeries:
        frames = np.arange(start, end + 1)
        rows = frames % self.window
        times = self.times[rows]
        slots = np.flatnonzero(self.alive & (self.birth <= start + self.late_start))
        valid = frames[None, :] >= self.birth[slots, None]  # a track found late misses the first frames
        weight = np.where(valid, self.weight[slots][:, rows], 0.0)
        bright = np.count_nonzero(weight > 0, axis=1)
        # fewer than 3 bright frames: no centroid worth handing over (the fit needs 3 for its parabola)
        slots, weight, bright, valid = slots[bright >= 3], weight[bright >= 3], bright[bright >= 3], valid[bright >= 3]
        series = self.sums[slots][:, rows]
        if not valid.all():  # the missed frames get the track's mean: where the Hann window is nearly 0
            mean = (series * valid[..., None]).sum(1, keepdims=True) / valid.sum(1)[:, None, None]
            series = np.where(valid[..., None], series, mean)
        centroid = self.centroid[slots][:, rows]
        fitted, sigma, scatter = _centre_fit(centroid, weight)
        damaged = int(np.count_nonzero(self.damaged[rows]))
        radius = np.maximum(self.nominal[slots] - self.settings.margin_px, 1).astype(np.float64)
        return WindowSeries(start, end, times, series, fitted, sigma, bright, self.number[slots], damaged,
                            centroid, weight, scatter, radius)  # fmt: skip


def _centre_fit(centroid: FloatArray, weight: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Each track's centroid at the window's centre ``(k, 2)``, its standard error ``(k,)`` and one
    frame's scatter about the fitted path ``(k,)`` [px]: a weighted quadratic in time through its
    bright frames (a moving receiver's spot follows a curve in the image; a straight line would place
    it off its path). Tracks with fewer than 4 bright frames: their weighted mean."""
    frames = centroid.shape[1]
    # time scaled to [-1, 1] about the centre: the intercept is the centre-time centroid, and the normal
    # matrix stays well conditioned
    t = (np.arange(frames) - (frames - 1) / 2.0) / max((frames - 1) / 2.0, 1.0)
    design = np.stack([np.ones(frames), t, t * t], axis=1)  # (W, 3)
    normal = np.einsum("kw,wi,wj->kij", weight, design, design)
    rhs = np.einsum("kw,wi,kwa->kia", weight, design, centroid)
    bright = np.count_nonzero(weight > 0, axis=1)
    # 4 bright frames: one more than the 3 coefficients, so the residuals give a sigma; cond: bright
    # frames bunched at one end leave the curvature undetermined
    usable = (bright >= 4) & (np.linalg.cond(normal) < 1e10)
    fitted = np.empty((len(centroid), 2))
    residual = np.zeros(centroid.shape)
    if usable.any():
        coefficients = np.linalg.solve(normal[usable], rhs[usable])  # (k, 3, 2)
        fitted[usable] = coefficients[:, 0, :]
        residual[usable] = centroid[usable] - np.einsum("wi,kia->kwa", design, coefficients)
    rest = ~usable
    if rest.any():
        total = weight[rest].sum(1)[:, None]
        fitted[rest] = np.einsum("kw,kwa->ka", weight[rest], centroid[rest]) / total
        residual[rest] = centroid[rest] - fitted[rest][:, None, :]
    scatter = np.sum(np.where(weight[..., None] > 0, residual**2, 0.0), axis=(1, 2))
    # residual variance over its 2 (bright - 3) degrees of freedom (u and v, 3 coefficients each), then
    # the standard error of the fitted centre, about that over the number of frames
    sigma = np.sqrt(scatter / np.maximum(2 * (bright - 3), 1) / np.maximum(bright, 1))
    return fitted, sigma, np.sqrt(scatter / np.maximum(2 * (bright - 3), 1))
