"""The runner: a video (or one photo) in, fixes with their quality out.

``locate_video`` strings the pipeline together: :mod:`optiloc.video` frames -> :class:`optiloc.extract.Tracker`
windows -> the temporal decoder (:func:`optiloc.ids.decode_series`) -> each identified track's centroid
at the window's centre through the camera model (:meth:`optiloc.camera.CameraModel.unproject`) ->
:class:`optiloc.bearings.Bearings` -> the chosen solver -> one :class:`Located` per window. It is a
generator: fixes come out as windows complete, so a caller can write them while the video is still
being read, and keeps them if reading fails later.

``locate_image``: one photo from a rolling-shutter camera: spots (found on a blurred copy, so the dark
stripes do not split them), their stripe frequencies (:func:`optiloc.ids.decode_stripes`), bearings and
the orientation-free pose.

A :class:`Located`'s row of the fixes CSV is :func:`optiloc.records.fix_row`; :class:`optiloc.records.FixesWriter`
writes them as they come.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from optiloc.beacons import BeaconMap
from optiloc.bearings import Bearings
from optiloc.camera import CameraModel
from optiloc.errors import InputError
from optiloc.extract import ExtractSettings, Tracker, WindowSeries, background_level, find_spots
from optiloc.ids import DecodeStatus, Plan, decode_series, decode_stripes
from optiloc.solve import METHODS, Fix, FixStatus, method
from optiloc.solve.fix import no_fix
from optiloc.video import open_video

__all__ = ["DEFAULT_SIGMA_FLOOR_DEG", "Located", "locate_image", "locate_video"]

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


def _solve(
    ids: list[str], pixels: FloatArray, pixel_sigma: FloatArray, time_s: float, beacons: BeaconMap,
    camera: CameraModel, method_name: str, sigma_floor_rad: float, orientation: Orientation,
    prior_m: FloatArray | None, options: dict[str, Any],
) -> Fix:  # fmt: skip
    entry = METHODS[method_name]
    unknown = tuple(i for i in ids if i not in beacons.ids)
    known = [k for k, i in enumerate(ids) if i in beacons.ids]
    if len(known) < entry.min_beacons:
        return no_fix(FixStatus.TOO_FEW_BEACONS, method_name, tuple(ids[k] for k in known), time_s, (), unknown)
    directions = camera.unproject(pixels)
    # independent errors (calibration floor, centroid scatter) add in quadrature
    sigma = np.hypot(sigma_floor_rad, pixel_sigma * _rad_per_px(camera, pixels))
    bearings = Bearings(ids, directions, sigma, time_s)
    arguments = dict(options)
    if entry.needs_orientation:
        arguments["orientation"] = orientation(time_s) if callable(orientation) else orientation
    # the grid search takes no prior; a prior the caller gave in the options wins over the last fix
    elif entry.name != "adoa-grid" and prior_m is not None and "prior_m" not in arguments:
        arguments["prior_m"] = prior_m
    return entry.single(bearings, beacons, **arguments)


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
) -> Iterator[Located]:
    """Fixes of a video, one per window, as the windows complete.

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

    Raises
    ------
    InputError
        The camera does not match the video's resolution, the plan's frame rate is not the video's, the
        codes use colours the video does not have.
    VideoError
        The video cannot be opened or a frame cannot be decoded (the fixes before it have been yielded).
    """
    entry = method(method_name)
    if not (math.isfinite(sigma_floor_deg) and sigma_floor_deg > 0):
        raise InputError(f"sigma_floor_deg must be a positive angle, got {sigma_floor_deg!r}")
    if hop_s is not None and not (math.isfinite(hop_s) and 0 < hop_s <= plan.window_s):
        raise InputError(f"hop_s must be in (0, {plan.window_s:g}] s (the window), got {hop_s!r}")
    table = plan.table(beacons)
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
        prior: FloatArray | None = None
        seen_any = False
        for planes in reader.frames(colour=plan.colours != ("luma",)):
            window = tracker.update(planes)
            if on_frame is not None:
                on_frame(tracker.count, info.frames)
            if window is None:
                continue
            seen_any |= len(window.tracks) > 0
            located = _locate_window(
                window, plan, table, beacons, camera, entry.name, math.radians(sigma_floor_deg), orientation,
                prior, solver_options or {}, mixing,
            )  # fmt: skip
            # only a sound fix steers the next choice among candidate poses
            if located.fix.status.consistent:
                prior = located.fix.position_m
            yield located


def _locate_window(
    window: WindowSeries, plan: Plan, table: dict[Any, str], beacons: BeaconMap, camera: CameraModel,
    method_name: str, sigma_floor_rad: float, orientation: Orientation, prior: FloatArray | None,
    options: dict[str, Any], mixing: FloatArray | None,
) -> Located:  # fmt: skip
    time = window.centre_time_s
    start, end = float(window.times_s[0]), float(window.times_s[-1])
    if not window.evenly_spaced:
        fix = no_fix(FixStatus.TOO_FEW_BEACONS, method_name, (), time)
        return Located(fix, start, end, len(window.tracks), (), len(window.tracks), "gap in the frame times")
    if len(window.tracks) == 0:
        return Located(no_fix(FixStatus.TOO_FEW_BEACONS, method_name, (), time), start, end, 0, (), 0, "no spots")
    decodes = decode_series(window.series, plan, table, mixing=mixing)
    best: dict[str, int] = {}
    for k, decode in enumerate(decodes):
        if decode.status is DecodeStatus.OK and decode.beacon_id is not None:
            name = decode.beacon_id
            if name not in best or window.series[k].std() > window.series[best[name]].std():
                best[name] = k  # two spots of one beacon (a reflection): the stronger modulation
    on_sensor = [k for k in best.values() if camera.in_image(window.centroids_px[k])]
    ids = [str(decodes[k].beacon_id) for k in on_sensor]
    fix = _solve(
        ids, window.centroids_px[on_sensor], window.centroid_sigma_px[on_sensor], time, beacons, camera, method_name,
        sigma_floor_rad, orientation, prior, options,
    )  # fmt: skip
    note = f"{window.damaged} damaged frame(s): the decoder reported errors" if window.damaged else ""
    return Located(
        fix, start, end, len(window.tracks), tuple(sorted(best)), len(decodes) - len(on_sensor), note,
        tuple(d.status.value for d in decodes),
    )  # fmt: skip


def locate_image(
    path: str | Path,
    beacons: BeaconMap,
    camera: CameraModel,
    *,
    method_name: str = "pose",
    sigma_floor_deg: float = DEFAULT_SIGMA_FLOOR_DEG,
    settings: ExtractSettings | None = None,
    blur_px: float = 4.0,
    solver_options: dict[str, Any] | None = None,
) -> Located:
    """The pose from one rolling-shutter photo.

    Each beacon's code must be a single frequency (``{"luma": [f]}``); the camera needs its
    ``row_rate_hz`` and ``readout``. Spots are found on a copy blurred by ``blur_px`` (so dark stripes
    do not split a spot); each spot's box in the photo itself is decoded by its stripes, and its
    intensity-weighted centroid (unbiased once a few stripes cross the spot) becomes a bearing.

    Raises
    ------
    InputError
        No row rate, codes that are not single frequencies, a photo of another size than the camera
        (a whole scale of it is fine: :meth:`CameraModel.scaled_to`, said in the result's ``note``).
    """
    if camera.row_rate_hz is None:
        raise InputError("camera: row_rate_hz (rows read per second) is needed to read stripes")
    identifiers: dict[float, str] = {}
    for beacon_id in beacons.ids:
        code = beacons.codes.get(beacon_id, {})
        values = [f for channel in code.values() for f in channel]
        if len(values) != 1:
            raise InputError(f"beacon {beacon_id}: stripe identification needs one frequency per beacon, got {code}")
        identifiers[float(values[0])] = beacon_id
    with open_video(path) as reader:
        planes = next(iter(reader.frames()))
    image = np.asarray(planes.luma, dtype=np.float32)
    scaled = ""
    if image.shape != (camera.height_px, camera.width_px):
        try:
            camera = camera.scaled_to(image.shape[1], image.shape[0])
        except InputError as error:
            raise InputError(f"{path}: {error}") from None
        scaled = f"camera scaled to the photo's {image.shape[1]}x{image.shape[0]} pixels"
    row_rate_hz = camera.row_rate_hz
    assert row_rate_hz is not None  # checked above; scaling keeps it
    level = background_level(image)
    blurred = cv2.GaussianBlur(image, (0, 0), blur_px) if blur_px > 0 else image
    blurred_level = background_level(blurred)
    spots = find_spots(blurred, settings or ExtractSettings(), level=(blurred_level[0], level[1] / max(blur_px, 1.0)))
    ids, pixels, statuses = [], [], []
    for spot in spots:
        u0, u1, v0, v1 = (int(v) for v in spot[4:8])
        grow = math.ceil(2 * blur_px) + 2
        u0, v0 = max(u0 - grow, 0), max(v0 - grow, 0)
        u1, v1 = min(u1 + grow, camera.width_px - 1), min(v1 + grow, camera.height_px - 1)
        patch = image[v0 : v1 + 1, u0 : u1 + 1] - level[0]
        decode = decode_stripes(patch, row_rate_hz, identifiers, readout=camera.readout)
        statuses.append(decode.status.value)
        # a second spot of a beacon already named (a reflection) gives no second bearing: the first is kept
        if decode.status is not DecodeStatus.OK or decode.beacon_id in ids:
            continue
        weights = np.clip(patch, 0.0, None)  # noise below the background would weigh negatively
        rows, cols = np.mgrid[v0 : v1 + 1, u0 : u1 + 1]
        total = float(weights.sum())
        ids.append(str(decode.beacon_id))
        # pixel coordinates are (u, v) = (column, row)
        pixels.append([float((weights * cols).sum() / total), float((weights * rows).sum() / total)])
    centroids = np.array(pixels, dtype=np.float64).reshape(-1, 2)
    # no tracked scatter for a photo's centroids: each bearing is credited with the floor alone
    fix = _solve(
        ids, centroids, np.zeros(len(ids)), 0.0, beacons, camera, method(method_name).name,
        math.radians(sigma_floor_deg), None, None, solver_options or {},
    )  # fmt: skip
    note = "; ".join(part for part in (scaled, "" if len(spots) else "no spots") if part)
    return Located(fix, 0.0, 0.0, len(spots), tuple(sorted(ids)), len(spots) - len(ids), note, tuple(statuses))
