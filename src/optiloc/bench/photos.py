"""The phone-photo study behind ``optiloc bench --only photo``: random photos of the ``phone-photo`` scene
and its variations, each rendered, saved as JPEG and located as a user would, against the truth.

Each trial draws a pose a hand holds under the five LEDs (0.1-0.9 m across the room, 0.8-1.3 m up,
yaw free, tilted up to 30 deg, uniformly over the cap), drawn again until at least three LEDs are in
view (a photo taken of them), and renders it with a fresh seed. It counts the
beacons in view (the whole spot on the sensor) and those named, any blob named after a beacon it is
not, the row-rate scale against the scene's, the 3D error of each consistent fix against its own
covariance (the squared Mahalanobis distance, 3 on average for a consistent estimate), and the time of
``locate_image`` against reading the JPEG alone (OpenCV ``imread``).
"""

from __future__ import annotations

import math
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from optiloc.bench.registry import BenchRow, Spread, benchmark

__all__ = ["PHOTO_VARIATIONS", "PhotoTrial", "photo_trials"]

PHOTO_VARIATIONS: dict[str, dict[str, Any]] = {
    "phone-photo": {},
    "duty 20 %, LEDs 3 % off, row rate +2 %": {
        "identification": {"duty_cycle": 0.2, "frequency_error_fraction": 0.03},
        "calibration_error": {"row_rate_scale": 1.02},
    },
    "duty 80 %, row rate -1.5 %, a bright room, a screen": {
        "identification": {"duty_cycle": 0.8},
        "calibration_error": {"row_rate_scale": 0.985},
        "sensor": {"ambient_e_per_s": 6.0e7},  # the background at about 140 of 255
        "distractors": [
            {"name": "window", "centre_m": [-0.3, 0.8, 2.0], "size_m": [0.6, 0.5], "normal": [1.0, 0.0, 0.0],
             "along": [0.0, 1.0, 0.0], "radiance_e_per_s": 3.0e8},
            {"name": "screen", "centre_m": [1.3, 0.4, 1.6], "size_m": [0.5, 0.3], "normal": [-1.0, 0.0, 0.0],
             "along": [0.0, 1.0, 0.0], "radiance_e_per_s": 1.0e8},
        ],
    },
}  # fmt: skip
"""Scene changes of each variation of ``phone-photo``."""
TRIALS = 50
"""Photos per variation."""
_MISLEADING_NEES = 25.0
"""A squared Mahalanobis distance above this is an error beyond 5 sigma."""


@dataclass(frozen=True)
class PhotoTrial:
    """One random photo and what ``locate_image`` made of it."""

    in_view: int
    named: int
    """Beacons in view that were named (used or rejected as a second blob)."""
    used: int
    """Blobs used as beacons."""
    misnamed: int
    """Blobs used under a beacon's id that are neither that beacon's image nor its reflection."""
    reflections: int
    """Reflections used as their beacon (the solver could not tell them: too few other beacons)."""
    status: str
    error_m: float
    """3D error of the fix [m] (NaN without a position)."""
    nees: float
    """Squared Mahalanobis distance of the error under the fix's covariance (NaN without a position)."""
    sigma_m: float
    """The fix's predicted 3D standard deviation, ``sqrt(trace C)`` [m] (NaN without a position)."""
    scale: float
    true_scale: float
    centroid_ratios: tuple[float, ...]
    """Each used blob's centroid error over its modelled sigma, ``|e| / (sigma sqrt 2)`` (1 on average
    for a sigma that fits, squared)."""
    locate_s: float
    read_s: float


def _pose(rng: np.random.Generator) -> dict[str, Any]:
    """A pose a hand holds under the LEDs (module notes)."""
    position = [rng.uniform(0.1, 0.9), rng.uniform(0.1, 0.9), rng.uniform(0.8, 1.3)]
    tilt = math.acos(1.0 - rng.uniform(0.0, 1.0 - math.cos(math.radians(30.0))))  # uniform over the cap
    towards = rng.uniform(0.0, 2 * math.pi)
    axis = np.array([math.cos(towards), math.sin(towards), 0.0])
    rotation = Rotation.from_rotvec(axis * tilt) * Rotation.from_euler("z", rng.uniform(0.0, 360.0), degrees=True)
    return {"position_m": position, "rotation_deg": rotation.as_euler("xyz", degrees=True).tolist(), "hold_s": 0.1}


def photo_trials(changes: dict[str, Any], count: int, seed: int = 0) -> list[PhotoTrial]:
    """``count`` random photos of ``phone-photo`` with ``changes`` (module notes)."""
    import cv2

    from optiloc.locate import locate_image
    from optiloc.render import Renderer
    from optiloc.scene import _embedded
    from optiloc.video import VideoWriter

    rng = np.random.default_rng(seed)
    trials = []
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "photo.jpg"
        for k in range(count):
            while True:  # a photo of the LEDs: at least three of them in view
                scene = _embedded("phone-photo", **{**changes, "seed": 1000 * seed + k, "trajectory": [_pose(rng)]})
                renderer = Renderer(scene)
                if np.count_nonzero(renderer.truth(0).visible) >= 3:
                    break
            frame = renderer.frame(0)
            camera = scene.true_camera
            with VideoWriter(path, scene.fps, camera.width_px, camera.height_px, colour="rgb",
                             quality=scene.sensor.jpeg_quality) as writer:  # fmt: skip
                writer.write(frame.image)
            start = time.perf_counter()
            cv2.imread(str(path))
            read = time.perf_counter() - start
            start = time.perf_counter()
            tolerance = max(scene.frequency_tolerance, 0.01)
            located = locate_image(path, scene.beacons, scene.camera, frequency_tolerance=tolerance,
                                   led_diameter_m=scene.led.diameter_m)  # fmt: skip
            took = time.perf_counter() - start
            report = located.photo
            assert report is not None
            truth = frame.truth
            in_view = {b for b, seen in zip(scene.beacons.ids, truth.visible, strict=True) if seen}
            named = {s.beacon_id for s in report.spots if s.beacon_id in in_view and s.status in ("used", "rejected")}
            misnamed = reflections = 0
            ratios = []
            emitters = renderer._emitters(truth)  # the beacons drawn, then their mirror images
            real = len(np.flatnonzero(truth.drawn))
            for spot in report.spots:
                if spot.status != "used" or spot.beacon_id is None:
                    continue
                row = scene.beacons.row_of[spot.beacon_id]
                u0, u1, v0, v1 = spot.box
                inside = [k for k, e in enumerate(emitters)
                          if e.beacon == row and u0 <= e.pixel_px[0] <= u1 and v0 <= e.pixel_px[1] <= v1]  # fmt: skip
                if not any(k < real for k in inside):  # not that beacon's own spot
                    reflections += bool(inside)
                    misnamed += not inside
                else:  # the centroid (its perspective term taken out) against the centre's true projection
                    miss = float(np.linalg.norm(spot.centroid_px - truth.pixels_px[row]))
                    ratios.append(miss / (spot.sigma_px * math.sqrt(2.0)))
            fix = located.fix
            error, nees, sigma = math.nan, math.nan, math.nan
            if fix.status.has_position:
                offset = fix.position_m - truth.position_m
                error = float(np.linalg.norm(offset))
                sigma = math.sqrt(max(float(np.trace(fix.covariance_m2)), 0.0))
                try:
                    nees = float(offset @ np.linalg.solve(fix.covariance_m2, offset))
                except np.linalg.LinAlgError:
                    nees = math.inf
            true_scale = scene.calibration_error.row_rate_scale
            used = sum(1 for spot in report.spots if spot.status == "used")
            scale = report.row_rate_scale
            trials.append(PhotoTrial(len(in_view), len(named), used, misnamed, reflections, fix.status.value, error,
                                     nees, sigma, scale, true_scale, tuple(ratios), took, read))  # fmt: skip
    return trials


@benchmark("photo")
def _bench_photo(repeats: int) -> list[BenchRow]:
    """:data:`TRIALS` random phone photos per variation (:data:`PHOTO_VARIATIONS`): identification,
    consistency of the fixes with their covariance, the row-rate scale, and the time per photo."""
    from optiloc.solve.fix import CONSISTENT_STATUSES

    rows = []
    for index, (name, changes) in enumerate(PHOTO_VARIATIONS.items()):
        trials = photo_trials(changes, TRIALS, seed=index + 1)
        in_view = sum(t.in_view for t in trials)
        named = 100.0 * sum(t.named for t in trials) / max(in_view, 1)
        used = sum(t.used for t in trials)
        misnamed, reflections = sum(t.misnamed for t in trials), sum(t.reflections for t in trials)
        own = 100.0 * (used - misnamed - reflections) / max(used, 1)
        rows.append(BenchRow.rate(f"{name}: beacons in view named, {TRIALS} photos", named, "%", 100.0, "every one"))
        rows.append(BenchRow.rate(f"{name}: used blobs that are their beacon's own ({reflections} reflections, "
                                  f"{misnamed} others of {used})", own, "%", 100.0, "every one"))  # fmt: skip
        verified = [t for t in trials if t.status == "ok" and math.isfinite(t.nees)]
        if verified:
            nees = np.array([t.nees for t in verified])
            error = 1000.0 * float(np.median([t.error_m for t in verified]))
            sigma = 1000.0 * float(np.median([t.sigma_m for t in verified]))
            rows.append(BenchRow.better_when_lower(
                f"{name}: median NEES / 3 over {len(verified)} ok fixes (mean {float(nees.mean()) / 3:.3g})",
                float(np.median(nees)) / 3.0, "", 1.0, "consistent",
            ))  # fmt: skip
            rows.append(BenchRow.better_when_lower(f"{name}: median 3D error of ok fixes", error, "mm", sigma,
                                                   "their median predicted sigma"))  # fmt: skip
        unverified = [t for t in trials if t.status in CONSISTENT_STATUSES and t.status != "ok"]
        consistent = [t for t in trials if t.status in CONSISTENT_STATUSES]
        within = 100.0 * sum(1 for t in consistent if t.nees <= _MISLEADING_NEES) / max(len(consistent), 1)
        rows.append(BenchRow.rate(
            f"{name}: consistent fixes within 5 sigma ({len(verified)} ok, {len(unverified)} unverified)",
            within, "%", 100.0, "every one",
        ))  # fmt: skip
        ratios = np.array([r for t in trials for r in t.centroid_ratios])
        if len(ratios):
            fit = float(np.sqrt(np.mean(ratios**2)))
            middle, high = float(np.median(ratios)), float(np.percentile(ratios, 95))
            rows.append(BenchRow.better_when_lower(
                f"{name}: RMS centroid error / modelled sigma, {len(ratios)} blobs (median {middle:.2f}, "
                f"p95 {high:.2f})", fit, "", 1.0, "a fitting sigma",
            ))  # fmt: skip
        scale_error = [abs(t.scale - t.true_scale) for t in trials if t.named >= 2]
        if scale_error:
            median_error = 100.0 * float(np.median(scale_error))
            rows.append(BenchRow.better_when_lower(f"{name}: row-rate scale error, median", median_error, "%", 2.0,
                                                   "the 2 % tolerance"))  # fmt: skip
        locate = Spread.of(np.array([t.locate_s for t in trials]), 1000.0)
        read = Spread.of(np.array([t.read_s for t in trials]), 1000.0)
        rows.append(BenchRow.latency(f"{name}: locate-image per 12 MP JPEG", locate, read, "OpenCV imread alone", "ms"))
    return rows
