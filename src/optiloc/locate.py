"""The runner: a video (or one photo) in, fixes with their quality out.

``locate_video`` strings the pipeline together: :mod:`optiloc.video` frames -> :class:`optiloc.extract.Tracker`
windows -> the temporal decoder (:func:`optiloc.ids.decode_series`) -> each identified track's centroid
at the window's centre through the camera model (:meth:`optiloc.camera.CameraModel.unproject`) ->
:class:`optiloc.bearings.Bearings` -> the chosen solver -> one :class:`Located` per window. It is a
generator: fixes come out as windows complete, so a caller can write them while the video is still
being read, and keeps them if reading fails later.

``locate_image``: one photo from a rolling-shutter camera: blobs above the photo's background, bridged
along the readout axis so dark stripes do not split them, named by their stripes (:mod:`optiloc.photo`),
bearings and the orientation-free pose.

A :class:`Located`'s row of the fixes CSV is :func:`optiloc.records.fix_row`; :class:`optiloc.records.FixesWriter`
writes them as they come.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from optiloc.beacons import BeaconMap
from optiloc.bearings import Bearings
from optiloc.camera import CameraModel
from optiloc.camera.exif import exif_orientation
from optiloc.errors import InputError
from optiloc.extract import ExtractSettings, Tracker, WindowSeries
from optiloc.ids import DecodeStatus, Plan, decode_series
from optiloc.photo import (
    FREQUENCY_TOLERANCE,
    ROW_RATE_TOLERANCE,
    PhotoSpot,
    bridge_rows,
    check_separable,
    find_photo_spots,
    name_spots,
    perspective_offsets,
    photo_background,
    photo_spots,
    stripe_identifiers,
)
from optiloc.solve import METHODS, Fix, FixStatus, method
from optiloc.solve.fix import no_fix
from optiloc.video import open_video

if TYPE_CHECKING:  # for annotations only: GTSAM loads with the tracker, not with every locate
    from optiloc.track import PoseTracker, TrackState

__all__ = ["DEFAULT_SIGMA_FLOOR_DEG", "Located", "PhotoReport", "locate_image", "locate_video", "track_video"]

DEFAULT_SIGMA_FLOOR_DEG = 0.05
"""Smallest angular error a bearing is credited with [deg]: what a camera's calibration can hold to
(the centroid noise itself is often far smaller)."""
FloatArray = NDArray[np.float64]
Orientation = Rotation | Callable[[float], Rotation] | None


@dataclass(frozen=True)
class Located:
    """One window's answer.

    Attributes
    ----------
    fix : Fix
        The position (time: the window's centre) and its quality; ``too_few_beacons`` when fewer spots
        were identified than the method needs.
    window_start_s, window_end_s : float
        The window's first and last frame times [s].
    spots : int
        Tracks that covered the whole window.
    identified : tuple of str
        Beacons the decoder named (``ok``).
    unidentified : int
        Spots with no usable id (``unknown``, ``ambiguous``, ``weak``), or a second spot of a beacon.
    note : str
        Why a window has no fix beyond its status (a gap in the frame times, no spots at all).
    """

    fix: Fix
    window_start_s: float
    window_end_s: float
    spots: int
    identified: tuple[str, ...]
    unidentified: int
    note: str = ""
    decodes: tuple[str, ...] = field(default=(), repr=False)
    """Each spot's decode status (the order of the window's tracks)."""
    photo: PhotoReport | None = field(default=None, repr=False)
    """A photo's blobs, each with what became of it, and its row-rate scale (``locate_image``)."""
    dropped_frames: int = 0
    """Frames missing from the video's frame grid up to this window (dropped, or late past their slot)."""


@dataclass(frozen=True)
class PhotoReport:
    """What :func:`locate_image` saw in a photo."""

    spots: tuple[PhotoSpot, ...]
    row_rate_scale: float
    """The true row rate over the camera file's, estimated over all the photo's stripes."""
    background: float
    """Median background level [pixel values]."""
    noise: float
    """Background noise standard deviation [pixel values]."""
    bridge_rows: int
    """Dark stripes up to this long were bridged [rows]."""


def _rad_per_px(camera: CameraModel, pixels: FloatArray) -> FloatArray:
    """Angle one pixel spans at each pixel [rad] (the larger of the two axes)."""
    spans = []
    for step in ((0.5, 0.0), (0.0, 0.5)):
        plus = np.clip(pixels + step, 0.0, [camera.width_px - 1, camera.height_px - 1])
        minus = np.clip(pixels - step, 0.0, [camera.width_px - 1, camera.height_px - 1])
        # the angle between the rays half a pixel either side, per pixel of separation (clipped at edges)
        cosine = np.sum(camera.unproject(plus) * camera.unproject(minus), axis=-1)
        width = np.linalg.norm(plus - minus, axis=-1)
        spans.append(np.arccos(np.clip(cosine, -1.0, 1.0)) / np.maximum(width, 1e-9))
    return np.asarray(np.maximum(spans[0], spans[1]))


def _bearings(ids: list[str], pixels: FloatArray, pixel_sigma: FloatArray, time_s: float, camera: CameraModel,
              sigma_floor_rad: float) -> Bearings:  # fmt: skip
    """Spots' centroids [px] as bearings: each sigma the calibration floor and the centroid's scatter,
    independent errors added in quadrature."""
    if len(ids) == 0:
        return Bearings([], np.zeros((0, 3)), np.zeros(0), time_s)
    sigma = np.hypot(sigma_floor_rad, pixel_sigma * _rad_per_px(camera, pixels))
    return Bearings(ids, camera.unproject(pixels), sigma, time_s)


def _with_perspective_px(camera: CameraModel, centres_px: FloatArray, radii_px: FloatArray,
                         sigma_px: FloatArray) -> FloatArray:  # fmt: skip
    """Centroid sigmas [px] with the perspective term of round spots of radius ``radii_px`` [px] at
    ``centres_px`` while it is not taken out: up to ``R^2 / (2 f)`` at 45 deg off the disc's axis
    (``f (r / d)^2 sin cos``, :func:`optiloc.photo.perspective_offsets`), about half that RMS over the
    views of a ceiling. ``radii_px`` empty: not known, no term. A spot's radius includes its blur, so a
    point LED's spot (a few pixels: a few thousandths of a pixel) or a defocused one is widened too:
    on the safe side."""
    if not len(radii_px):
        return sigma_px
    focal = 1.0 / _rad_per_px(camera, np.clip(centres_px, 0.0, [camera.width_px - 1, camera.height_px - 1]))
    return np.asarray(np.hypot(sigma_px, np.asarray(radii_px) ** 2 / (4.0 * focal)))


def _spot_radii(window: WindowSeries, tracks: list[int] | NDArray[np.intp]) -> FloatArray:
    """The spot radii [px] of some of a window's tracks; empty when the window does not know them."""
    return window.spot_radius_px[tracks] if len(window.spot_radius_px) else np.zeros(0)


def _perspective_taken_out(
    fix: Fix, ids: tuple[str, ...], pixels: FloatArray, beacons: BeaconMap, camera: CameraModel, led_diameter_m: float,
    solve: Callable[[FloatArray], Fix],
) -> Fix:  # fmt: skip
    """The fix solved again (``solve(pixels)``) from the centroids ``pixels`` of round LEDs
    ``led_diameter_m`` across with their perspective term taken out at its pose
    (:func:`optiloc.photo.perspective_offsets`); the fix as it is without a diameter or a pose."""
    if led_diameter_m <= 0 or not fix.status.consistent or fix.orientation is None or not ids:
        return fix
    offsets = perspective_offsets(camera, beacons.positions_of(ids), fix.position_m, fix.orientation, led_diameter_m)
    return solve(pixels - offsets)


def _solve(
    ids: list[str], pixels: FloatArray, pixel_sigma: FloatArray, time_s: float, beacons: BeaconMap,
    camera: CameraModel, method_name: str, sigma_floor_rad: float, orientation: Orientation,
    prior_m: FloatArray | None, options: dict[str, Any],
) -> Fix:  # fmt: skip
    bearings = _bearings(ids, pixels, pixel_sigma, time_s, camera, sigma_floor_rad)
    return _solve_bearings(bearings, beacons, method_name, orientation, prior_m, options)


def _solve_bearings(bearings: Bearings, beacons: BeaconMap, method_name: str, orientation: Orientation,
                    prior_m: FloatArray | None, options: dict[str, Any]) -> Fix:  # fmt: skip
    entry = METHODS[method_name]
    ids, time_s = bearings.ids, bearings.time_s
    unknown = tuple(i for i in ids if i not in beacons.ids)
    known = [k for k, i in enumerate(ids) if i in beacons.ids]
    if len(known) < entry.min_beacons:
        return no_fix(FixStatus.TOO_FEW_BEACONS, method_name, tuple(ids[k] for k in known), time_s, (), unknown)
    arguments = dict(options)
    if entry.needs_orientation:
        arguments["orientation"] = orientation(time_s) if callable(orientation) else orientation
    # the grid search takes no prior; a prior the caller gave in the options wins over the last fix
    elif entry.name != "adoa-grid" and prior_m is not None and "prior_m" not in arguments:
        arguments["prior_m"] = prior_m
    return entry.single(bearings, beacons, **arguments)


@dataclass(frozen=True)
class _Hop:
    """A window of the video as it completes, and the frames of it a frame-rate consumer emits now."""

    window: WindowSeries
    frames: range
    """Its first hop of frames; for the ``flush`` the frames after that."""
    flush: bool
    """The last window again at the end of the video: its frames past the first hop."""
    dropped: int


def _hops(path: str | Path, camera: CameraModel, plan: Plan, hop_s: float | None, settings: ExtractSettings | None,
          fps: float | None, on_frame: Callable[[int, int | None], None] | None) -> Iterator[_Hop]:  # fmt: skip
    """The video's windows as they complete (:func:`locate_video`'s checks and errors)."""
    if hop_s is not None and not (math.isfinite(hop_s) and 0 < hop_s <= plan.window_s):
        raise InputError(f"hop_s must be in (0, {plan.window_s:g}] s (the window), got {hop_s!r}")
    with open_video(path, fps) as reader:
        info = reader.info
        if (info.width, info.height) != (camera.width_px, camera.height_px):
            raise InputError(
                f"{path}: the video is {info.width}x{info.height} pixels but the camera is "
                f"{camera.width_px}x{camera.height_px}; use the camera file of the camera that filmed it"
            )
        if abs(info.fps - plan.fps) > 1e-3 * plan.fps:
            raise InputError(
                f"{path}: the video runs at {info.fps:g} fps but the plan was made for {plan.fps:g} fps; the "
                "identifiers' aliases depend on it"
            )
        hop = max(1, round((hop_s if hop_s is not None else plan.window_s / 2) * info.fps))
        tracker = Tracker(
            info.width, info.height, info.fps, plan.colours, plan.frames, hop, settings or ExtractSettings()
        )
        last: WindowSeries | None = None
        for planes in reader.frames(colour=plan.colours != ("luma",)):
            window = tracker.update(planes)
            if on_frame is not None:
                on_frame(tracker.count, info.frames)
            if window is not None:
                last = window
                yield _Hop(window, range(min(hop, len(window.times_s))), False, reader.dropped)
        if last is not None and len(last.times_s) > hop:
            yield _Hop(last, range(hop, len(last.times_s)), True, reader.dropped)


def locate_video(
    path: str | Path,
    beacons: BeaconMap,
    camera: CameraModel,
    plan: Plan,
    *,
    method_name: str = "aoa",
    hop_s: float | None = None,
    orientation: Orientation = None,
    sigma_floor_deg: float = DEFAULT_SIGMA_FLOOR_DEG,
    settings: ExtractSettings | None = None,
    fps: float | None = None,
    solver_options: dict[str, Any] | None = None,
    mixing: FloatArray | None = None,
    on_frame: Callable[[int, int | None], None] | None = None,
    rate: str = "window",
    led_diameter_m: float = 0.0,
) -> Iterator[Located]:
    """Fixes of a video, one per window (or per frame), as the windows complete.

    Parameters
    ----------
    path : path
        A video file, an image folder or one image.
    beacons : BeaconMap
        With the beacons' codes (the plan's table is built from them).
    camera : CameraModel
        The receiver's camera; its resolution must be the video's.
    plan : Plan
        The decoder's frequencies and window (its frame rate is the video's).
    method_name : str
        A solver of :data:`optiloc.solve.METHODS`.
    hop_s : float, optional
        Time between fixes [s]; default half the window.
    orientation : Rotation, or a function of time [s] returning one, optional
        The receiver's orientation for the AOA methods (level if omitted).
    sigma_floor_deg : float
        Smallest angular error credited to a bearing [deg]; the centroid's own scatter is added.
    on_frame : callable, optional
        ``on_frame(frames_done, frames_total_or_None)`` after every frame (a progress bar).
    rate : {"window", "frame"}
        ``window``: a fix per window (its tracks' centroids at its centre); ``frame``: a fix at every
        frame (:func:`_locate_frames`): each window's first hop of frames when it completes, the last
        window all of its frames.
    led_diameter_m : float
        The LEDs' diameter [m], 0 if unknown. A round LED's centroid lies off the image of its centre
        by a perspective term (:func:`optiloc.photo.perspective_offsets`): until it is taken out it
        widens each bearing's sigma (:func:`_with_perspective_px`); given the diameter, each fix (a
        window's or a frame's) takes it out after a first pose and is solved again.

    Raises
    ------
    InputError
        The camera does not match the video's resolution, the plan's frame rate is not the video's, the
        codes use colours the video does not have.
    VideoError
        The video cannot be opened or a frame cannot be decoded (the fixes before it have been yielded).
    """
    entry = method(method_name)
    if rate not in ("window", "frame"):
        raise InputError(f"rate: expected 'window' or 'frame', got {rate!r}")
    _check_diameter(led_diameter_m)
    floor = _sigma_floor(sigma_floor_deg)
    table = plan.table(beacons)
    prior: FloatArray | None = None
    options = solver_options or {}
    for hop in _hops(path, camera, plan, hop_s, settings, fps, on_frame):
        if rate == "window" and hop.flush:
            continue
        if rate == "window":
            located = _locate_window(hop.window, plan, table, beacons, camera, entry.name, floor, orientation, prior,
                                     options, mixing, led_diameter_m)  # fmt: skip
            frames = [located]
        else:
            frames = list(_locate_frames(hop.window, hop.frames, plan, table, beacons, camera, entry.name, floor,
                                         orientation, prior, options, mixing, led_diameter_m))  # fmt: skip
        for located in frames:
            # only a sound fix steers the next choice among candidate poses
            if located.fix.status.consistent:
                prior = located.fix.position_m
            yield replace(located, dropped_frames=hop.dropped)


def track_video(
    path: str | Path,
    beacons: BeaconMap,
    camera: CameraModel,
    plan: Plan,
    tracker: PoseTracker,
    *,
    hop_s: float | None = None,
    sigma_floor_deg: float = DEFAULT_SIGMA_FLOOR_DEG,
    settings: ExtractSettings | None = None,
    fps: float | None = None,
    mixing: FloatArray | None = None,
    on_frame: Callable[[int, int | None], None] | None = None,
    rolling_shutter: bool = False,
) -> Iterator[TrackState]:
    """The tracker's state at every frame of a video: each frame's bearings (ids from its window's
    decode, as ``locate_video(rate="frame")``) fed to ``tracker`` (:class:`optiloc.track.PoseTracker`),
    as the windows complete. With ``rolling_shutter`` each bearing is taken at its spot's row time
    after the frame's (the frame's time is its first row's; the camera's ``row_rate_hz`` and
    ``readout``), and the tracker carries it to the frame's time. Parameters and errors as
    :func:`locate_video`."""
    floor = _sigma_floor(sigma_floor_deg)
    table = plan.table(beacons)
    if rolling_shutter and camera.row_rate_hz is None:
        raise InputError("camera: a rolling shutter's row times need its row_rate_hz")
    for hop in _hops(path, camera, plan, hop_s, settings, fps, on_frame):
        for bearings, pixels in _frame_bearings(hop.window, hop.frames, plan, table, camera, floor, mixing):
            yield tracker.update(bearings, camera.readout_times_s(pixels) if rolling_shutter else None)


def _check_diameter(led_diameter_m: float) -> None:
    if not (math.isfinite(led_diameter_m) and 0 <= led_diameter_m <= 2):
        raise InputError(f"led_diameter_m: expected 0 (unknown) to 2 m, got {led_diameter_m!r}")


def _sigma_floor(sigma_floor_deg: float) -> float:
    if not (math.isfinite(sigma_floor_deg) and sigma_floor_deg > 0):
        raise InputError(f"sigma_floor_deg must be a positive angle, got {sigma_floor_deg!r}")
    return math.radians(sigma_floor_deg)


def _identify(
    window: WindowSeries, plan: Plan, table: dict[Any, str], mixing: FloatArray | None
) -> tuple[dict[str, int], list[Any]]:
    """The window's decodes, and for each beacon named the track that carries it (of two spots of one
    beacon, a reflection, the stronger modulation)."""
    decodes = decode_series(window.series, plan, table, mixing=mixing)
    best: dict[str, int] = {}
    for k, decode in enumerate(decodes):
        if decode.status is DecodeStatus.OK and decode.beacon_id is not None:
            name = decode.beacon_id
            if name not in best or window.series[k].std() > window.series[best[name]].std():
                best[name] = k
    return best, list(decodes)


def _frame_bearings(
    window: WindowSeries, columns: range, plan: Plan, table: dict[Any, str], camera: CameraModel,
    sigma_floor_rad: float, mixing: FloatArray | None,
) -> Iterator[tuple[Bearings, FloatArray]]:  # fmt: skip
    """The bearings at each frame ``columns`` of the window, with their centroids ``(n, 2)`` [px]: the
    ids its decode gave the tracks (decided over the whole window, applied back to each of its frames),
    each lit track's centroid in that frame, and its sigma: the scatter about the track's path
    (:attr:`WindowSeries.frame_sigma_px`) through the angle a pixel spans at the track's centre (it
    changes little over a window), with the floor. All the window's centroids are unprojected at once."""
    best = _identify(window, plan, table, mixing)[0] if window.evenly_spaced and len(window.tracks) else {}
    names, tracks = list(best), list(best.values())
    if not tracks:
        for column in columns:
            yield Bearings([], np.zeros((0, 3)), np.zeros(0), float(window.times_s[column])), np.zeros((0, 2))
        return
    pixels = window.frame_centroids_px[tracks][:, columns.start : columns.stop]
    lit = (window.frame_weights[tracks][:, columns.start : columns.stop] > 0) & camera.in_image(pixels)
    directions = np.full((*lit.shape, 3), np.nan)
    sigma = np.zeros(len(tracks))
    if lit.any():
        directions[lit] = camera.unproject(pixels[lit])
        centre = np.clip(window.centroids_px[tracks], 0.0, [camera.width_px - 1, camera.height_px - 1])
        scatter = _with_perspective_px(camera, centre, _spot_radii(window, tracks), window.frame_sigma_px[tracks])
        sigma = np.hypot(sigma_floor_rad, scatter * _rad_per_px(camera, centre))
    for j, column in enumerate(columns):
        shown = lit[:, j]
        bearings = Bearings([names[k] for k in np.flatnonzero(shown)], directions[shown, j].reshape(-1, 3),
                            sigma[shown], float(window.times_s[column]))  # fmt: skip
        yield bearings, pixels[shown, j].reshape(-1, 2)


def _locate_frames(
    window: WindowSeries, columns: range, plan: Plan, table: dict[Any, str], beacons: BeaconMap,
    camera: CameraModel, method_name: str, sigma_floor_rad: float, orientation: Orientation,
    prior: FloatArray | None, options: dict[str, Any], mixing: FloatArray | None, led_diameter_m: float,
) -> Iterator[Located]:  # fmt: skip
    """A fix at each frame ``columns`` of the window, from its bearings (:func:`_frame_bearings`), the
    perspective term of round LEDs taken out as in a window's (:func:`_perspective_taken_out`)."""
    start, end = float(window.times_s[0]), float(window.times_s[-1])
    note = "" if window.evenly_spaced else "gap in the frame times: no ids for this window's frames"
    for bearings, pixels in _frame_bearings(window, columns, plan, table, camera, sigma_floor_rad, mixing):

        def again(corrected: FloatArray, frame: Bearings = bearings, last: FloatArray | None = prior) -> Fix:
            moved = Bearings(frame.ids, camera.unproject(corrected), frame.sigma_rad, frame.time_s)
            return _solve_bearings(moved, beacons, method_name, orientation, last, options)

        fix = _solve_bearings(bearings, beacons, method_name, orientation, prior, options)
        fix = _perspective_taken_out(fix, bearings.ids, pixels, beacons, camera, led_diameter_m, again)
        if fix.status.consistent:
            prior = fix.position_m
        ids = bearings.ids
        yield Located(fix, start, end, len(window.tracks), tuple(sorted(ids)), len(window.tracks) - len(ids), note)


def _locate_window(
    window: WindowSeries, plan: Plan, table: dict[Any, str], beacons: BeaconMap, camera: CameraModel,
    method_name: str, sigma_floor_rad: float, orientation: Orientation, prior: FloatArray | None,
    options: dict[str, Any], mixing: FloatArray | None, led_diameter_m: float,
) -> Located:  # fmt: skip
    time = window.centre_time_s
    start, end = float(window.times_s[0]), float(window.times_s[-1])
    if not window.evenly_spaced:
        fix = no_fix(FixStatus.TOO_FEW_BEACONS, method_name, (), time)
        missing = round((end - start) * plan.fps) + 1 - len(window.times_s)
        note = f"gap in the frame times: {missing} frame(s) of the window dropped or late"
        return Located(fix, start, end, len(window.tracks), (), len(window.tracks), note)
    if len(window.tracks) == 0:
        return Located(no_fix(FixStatus.TOO_FEW_BEACONS, method_name, (), time), start, end, 0, (), 0, "no spots")
    best, decodes = _identify(window, plan, table, mixing)
    on_sensor = [k for k in best.values() if camera.in_image(window.centroids_px[k])]
    ids = [str(decodes[k].beacon_id) for k in on_sensor]
    centroids, sigma = window.centroids_px[on_sensor], window.centroid_sigma_px[on_sensor]
    widened = _with_perspective_px(camera, centroids, _spot_radii(window, on_sensor), sigma)

    def solve(pixels: FloatArray, sigma_px: FloatArray = sigma) -> Fix:
        return _solve(ids, pixels, sigma_px, time, beacons, camera, method_name, sigma_floor_rad, orientation, prior,
                      options)  # fmt: skip

    fix = _perspective_taken_out(solve(centroids, widened), tuple(ids), centroids, beacons, camera, led_diameter_m,
                                 solve)  # fmt: skip
    note = f"{window.damaged} damaged frame(s): the decoder reported errors" if window.damaged else ""
    return Located(
        fix, start, end, len(window.tracks), tuple(sorted(best)), len(decodes) - len(on_sensor), note,
        tuple(d.status.value for d in decodes),
    )  # fmt: skip


_MAX_CHOICES = 16
"""Most ways of picking one blob per beacon that are tried when blobs share a beacon (reflections)."""


def _solve_choices(
    spots: list[PhotoSpot], named: list[int], beacons: BeaconMap, camera: CameraModel, method_name: str,
    sigma_floor_rad: float, options: dict[str, Any],
) -> tuple[Fix, set[int]]:  # fmt: skip
    """The fix from one blob per named beacon; where blobs share a beacon (a reflection) every choice is
    solved (up to :data:`_MAX_CHOICES`, the largest first) and the one the pose fits best is kept
    (:func:`_choice_score`). Returns it and the blobs it used."""
    groups: dict[str, list[int]] = {}
    for k in named:
        groups.setdefault(str(spots[k].beacon_id), []).append(k)
    for members in groups.values():
        members.sort(key=lambda k: -spots[k].area_px)
    choices = list(itertools.islice(itertools.product(*groups.values()), _MAX_CHOICES))
    best: tuple[Fix, set[int]] | None = None
    for choice in choices:
        pick = list(choice)
        fix = _solve(
            [str(spots[k].beacon_id) for k in pick], np.array([spots[k].centroid_px for k in pick]).reshape(-1, 2),
            np.array([spots[k].sigma_px for k in pick]), 0.0, beacons, camera, method_name, sigma_floor_rad,
            None, None, options,
        )  # fmt: skip
        score = _choice_score(fix)
        if best is None or score < _choice_score(best[0]):
            best = (fix, set(pick))
    assert best is not None  # product() of no groups still gives one (empty) choice
    return best


def _choice_score(fix: Fix) -> tuple[bool, bool, int, float]:
    """Lower is better: a consistent status, a verified one, fewer bearings rejected, a smaller residual."""
    residual = fix.residual_rms_rad if math.isfinite(fix.residual_rms_rad) else math.inf
    return (not fix.status.consistent, not fix.ok, len(fix.rejected_ids), residual)


def locate_image(
    path: str | Path,
    beacons: BeaconMap,
    camera: CameraModel,
    *,
    method_name: str = "pose",
    sigma_floor_deg: float = DEFAULT_SIGMA_FLOOR_DEG,
    rate_tolerance: float = ROW_RATE_TOLERANCE,
    frequency_tolerance: float | None = None,
    led_diameter_m: float = 0.0,
    solver_options: dict[str, Any] | None = None,
) -> Located:
    """The pose from one rolling-shutter photo (:mod:`optiloc.photo`).

    Each beacon's code must be a single frequency (``{"luma": [f]}``); the camera needs its
    ``row_rate_hz`` and ``readout``. Blobs are found above the photo's smooth background, bridged
    along the readout axis; each is named by its stripes after one common row-rate scale (within
    ``rate_tolerance`` of the camera file's; each LED within ``frequency_tolerance`` of its
    frequency, default as far as the identifiers' spacing allows, at most 3 %:
    :func:`optiloc.photo.name_spots`); the named ones become bearings whose sigma adds the centroid's
    to the floor. Two blobs
    named alike (a reflection) both go to the solver, whose blunder test rejects one. The result's
    ``photo`` lists every blob and what became of it, and the scale. Given the LEDs' diameter (round,
    facing down), each centroid's perspective term is taken out after a first pose and the pose solved
    again (:func:`optiloc.photo.perspective_offsets`).

    Raises
    ------
    InputError
        No row rate, codes that are not single frequencies, identifiers closer than the tolerances
        can separate, a photo of another size than the camera (a whole scale of it is fine:
        :meth:`CameraModel.scaled_to`, said in the result's ``note``).
    """
    if camera.row_rate_hz is None:
        raise InputError("camera: row_rate_hz (rows read per second) is needed to read stripes")
    for name, value in (("rate_tolerance", rate_tolerance), ("frequency_tolerance", frequency_tolerance or 0.0)):
        if not (math.isfinite(value) and 0 <= value < 0.5):
            raise InputError(f"{name}: expected a share in [0, 0.5), got {value!r}")
    _check_diameter(led_diameter_m)
    identifiers = stripe_identifiers(beacons)
    if frequency_tolerance is not None:  # the LEDs' tolerance alone must leave the identifiers apart
        check_separable(identifiers, math.inf, camera.row_rate_hz, frequency_tolerance)
    with open_video(path) as reader:
        planes = next(iter(reader.frames()))
    image = np.asarray(planes.luma, dtype=np.float32)
    scaled = ""
    tag, meaning = exif_orientation(path)
    # the pixels are read as stored, the sensor's own rows: the camera and its readout need no turning
    turned = (
        f"EXIF orientation {tag} ({meaning}) not applied: the pixels are the sensor's, as stored" if tag != 1 else ""
    )
    if image.shape == (camera.width_px, camera.height_px) and camera.width_px != camera.height_px:
        raise InputError(
            f"{path}: {image.shape[1]}x{image.shape[0]} pixels, the camera's {camera.width_px}x{camera.height_px} "
            "turned a quarter: the photo was rotated after it was taken; give it as the camera stored it "
            "(its rows are the rolling shutter's) or a camera file for the turned pixels"
        )
    if image.shape != (camera.height_px, camera.width_px):
        try:
            camera = camera.scaled_to(image.shape[1], image.shape[0])
        except InputError as error:
            raise InputError(f"{path}: {error}") from None
        scaled = f"camera scaled to the photo's {image.shape[1]}x{image.shape[0]} pixels"
    row_rate_hz = camera.row_rate_hz
    assert row_rate_hz is not None  # checked above; scaling keeps it
    background, noise = photo_background(image)
    nominal = sorted(identifiers)
    bridge = bridge_rows(
        row_rate_hz,
        nominal[0],
        rate_tolerance,
        FREQUENCY_TOLERANCE if frequency_tolerance is None else frequency_tolerance,
    )
    labels, stats = find_photo_spots(image, background, noise, bridge, camera.readout)
    top = 255.0 if float(image.max(initial=0.0)) <= 255.0 else 65535.0
    band = (0.5 * nominal[0], 1.5 * nominal[-1])
    found = photo_spots(image, background, noise, labels, stats, row_rate_hz, band, bridge,
                        readout=camera.readout, top=top)  # fmt: skip
    spots, scale = name_spots(found, identifiers, row_rate_hz, rate_tolerance=rate_tolerance,
                              frequency_tolerance=frequency_tolerance)  # fmt: skip
    named = [k for k, spot in enumerate(spots) if spot.status == "identified" and camera.in_image(spot.centroid_px)]
    solver, floor, options = method(method_name).name, math.radians(sigma_floor_deg), solver_options or {}
    # until the perspective term is taken out it is an error of the centroid
    measured = {k: spots[k] for k in named}
    centroids = np.array([spots[k].centroid_px for k in named]).reshape(-1, 2)
    if named:
        radii = np.sqrt(np.array([spots[k].area_px for k in named]) / math.pi)
        widened = _with_perspective_px(camera, centroids, radii, np.array([spots[k].sigma_px for k in named]))
        for k, sigma in zip(named, widened, strict=True):
            spots[k] = replace(spots[k], sigma_px=float(sigma))
    fix, chosen = _solve_choices(spots, named, beacons, camera, solver, floor, options)

    def again(corrected: FloatArray) -> Fix:  # the measured spots' centroids, their perspective terms out
        nonlocal chosen
        for k, pixel in zip(named, corrected, strict=True):
            spots[k] = replace(measured[k], centroid_px=pixel)
        solved, chosen = _solve_choices(spots, named, beacons, camera, solver, floor, options)
        return solved

    ids_named = tuple(str(spots[k].beacon_id) for k in named)
    fix = _perspective_taken_out(fix, ids_named, centroids, beacons, camera, led_diameter_m, again)
    used, rejected = set(fix.used_ids), set(fix.rejected_ids)
    for k in named:
        beacon_id = str(spots[k].beacon_id)
        if k not in chosen:
            status, why = "rejected", "a second blob of its beacon that the pose fits worse (a reflection)"
        else:
            status = "used" if beacon_id in used else "rejected" if beacon_id in rejected else "identified"
            why = "rejected by the solver's blunder test" if status == "rejected" else ""
        spots[k] = replace(spots[k], status=status, reason="; ".join(p for p in (spots[k].reason, why) if p))
    extra = tuple(str(spots[k].beacon_id) for k in named if k not in chosen)
    fix = replace(fix, rejected_ids=(*fix.rejected_ids, *extra))
    ids = sorted({str(spots[k].beacon_id) for k in named})
    note = "; ".join(part for part in (scaled, turned, "" if len(spots) else "no spots") if part)
    report = PhotoReport(tuple(spots), scale, float(np.median(background)), noise, bridge)
    return Located(
        fix, 0.0, 0.0, len(spots), tuple(ids), len(spots) - len(named), note,
        tuple(spot.status for spot in spots), report,
    )  # fmt: skip
