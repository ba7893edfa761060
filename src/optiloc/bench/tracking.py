"""The walk study behind ``optiloc bench --only track``: the tracking filter against single-epoch fixes.

The ``walk`` scene's 30 s (7200 frames at 240 fps) with 1 deg of bearing noise
(:func:`optiloc.track.simulate.frame_bearings`): single-epoch ``pose`` at every frame it can fix, the
causal filter without and with the IMU, both estimators (``ekf``, ``graph``: the measurement that chose
the default), and the smoother. Each is scored (:func:`optiloc.track.evaluate.score_track`): mean 3D
error (on the frames single-epoch fixes too, for a fair ratio, and over every frame), orientation
error, NEES inside its 95 % band, the outages' error against their stated sigma, time per frame.
Then the whole ``optiloc track`` pipeline on a rendered 1920x1080 H.264 stretch of the walk, against the
camera's 240 fps.
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from optiloc.bench.registry import BenchRow, benchmark

__all__: list[str] = []

SIGMA_DEG = 1.0
"""Bearing noise of the study [deg] (the issue's)."""
CLIP_S = 3.0
"""Length of the rendered stretch for the end-to-end speed [s]."""


def _run(scene: Any, bearings: list[Any], estimator: str, imu: Any, keep: bool) -> tuple[Any, list[Any], float]:
    from optiloc.track import PoseTracker

    tracker = PoseTracker(scene.beacons, imu=imu, imu_spec=scene.imu, estimator=estimator,  # type: ignore[arg-type]
                          keep_history=keep)  # fmt: skip
    start = time.perf_counter()
    states = [tracker.update(b) for b in bearings]
    return tracker, states, (time.perf_counter() - start) / len(bearings)


@benchmark("track")
def _bench_track(repeats: int) -> list[BenchRow]:
    """The walk study (module notes): one run of each (``repeats`` is not used: the 7200 frames are
    their own repeats)."""
    from optiloc.imu import simulate_imu
    from optiloc.scene import load_scene
    from optiloc.solve import pose
    from optiloc.track import smooth
    from optiloc.track.evaluate import score_track, track_of_states
    from optiloc.track.simulate import frame_bearings

    scene = load_scene("walk")
    poses, bearings, _ = frame_bearings(scene, math.radians(SIGMA_DEG), seed=1)
    in_view = np.array([len(b.ids) for b in bearings])
    single = np.full(len(bearings), math.nan)
    for k, epoch in enumerate(bearings):
        if len(epoch.ids) >= 3:
            fix = pose(epoch, scene.beacons)
            if fix.status.consistent:
                single[k] = float(np.linalg.norm(fix.position_m - poses.positions_m[k]))
    fixed = np.isfinite(single)
    baseline = float(single[fixed].mean())
    rows = [BenchRow.better_when_lower(f"walk, single-epoch pose: mean 3D error ({fixed.sum()} of {len(bearings)} "
                                       "frames fixed)", 1000 * baseline, "mm", 1000 * baseline, "itself")]  # fmt: skip
    imu = simulate_imu(scene)
    timing: dict[tuple[str, bool], float] = {}
    errors: dict[tuple[str, bool], float] = {}
    for estimator in ("ekf", "graph"):
        for with_imu in (False, True):
            keep = estimator == "ekf" and with_imu
            tracker, states, per_frame = _run(scene, bearings, estimator, imu if with_imu else None, keep)
            timing[estimator, with_imu] = per_frame
            scores = score_track(track_of_states(states), poses.positions_m, poses.rotations, in_view)
            errors[estimator, with_imu] = scores.position.mean_m
            if estimator == "ekf":
                distance = np.linalg.norm(np.array([s.position_m for s in states]) - poses.positions_m, axis=1)
                rows += _filter_rows(f"walk, ekf filter{' + IMU' if with_imu else ''}", scores,
                                     float(distance[fixed].mean()), baseline, with_imu)  # fmt: skip
            if keep:
                start = time.perf_counter()
                smoothed = smooth(tracker, states)
                seconds = time.perf_counter() - start
                scored = score_track(track_of_states(smoothed), poses.positions_m, poses.rotations, in_view)
                rows.append(BenchRow.better_when_lower(
                    f"walk, ekf filter + IMU, smoothed ({seconds:.0f} s for the run; orientation "
                    f"{scored.orientation_deg['mean']:.3f} deg, position NEES inside its band "
                    f"{100 * scored.inside_band_position:.0f} %)",
                    1000 * scored.position.mean_m, "mm", 1000 * scores.position.mean_m, "causal",
                ))  # fmt: skip
    for with_imu in (False, True):
        tail = " + IMU" if with_imu else ""
        rows.append(BenchRow.better_when_lower(
            f"walk, ekf filter{tail}: time per frame (graph's mean error {1000 * errors['graph', with_imu]:.2f} mm, "
            f"ekf's {1000 * errors['ekf', with_imu]:.2f})",
            1e6 * timing["ekf", with_imu], "us", 1e6 * timing["graph", with_imu], "GTSAM iSAM2 fixed-lag (graph)",
        ))  # fmt: skip
    rows.append(_end_to_end(scene))
    return rows


def _filter_rows(label: str, scores: Any, on_fixed_m: float, baseline_m: float, with_imu: bool) -> list[BenchRow]:
    """A causal run's rows: its error where single-epoch fixes and everywhere, its NEES, its outages."""
    orientation, restarts = scores.orientation_deg["mean"], scores.statuses.get("reinitialised", 0)
    rows = [
        BenchRow.better_when_lower(f"{label}: mean 3D error on the frames single-epoch fixes", 1000 * on_fixed_m,
                                   "mm", 1000 * baseline_m, "single-epoch pose"),
        BenchRow.better_when_lower(
            f"{label}: mean 3D error, every frame (outages too; orientation {orientation:.3f} deg mean, "
            f"{restarts} restarts)", 1000 * scores.position.mean_m, "mm", 14.0 if with_imu else 1000 * baseline_m,
            "target 14 mm (paper 000's AOA)" if with_imu else "single-epoch pose",
        ),
        BenchRow.rate(f"{label}: frames with position NEES inside its 95 % band (mean NEES "
                      f"{scores.nees_position:.2f} of 3, pose {scores.nees_pose:.2f} of 6)",
                      100 * scores.inside_band_position, "%", 95.0, "an honest covariance"),
    ]  # fmt: skip
    if math.isfinite(scores.outage_sigma_ratio):
        rows.append(BenchRow.better_when_lower(
            f"{label}: outages ({scores.outage.count} frames, mean error {1000 * scores.outage.mean_m:.0f} mm): "
            "RMS of error / stated sigma", scores.outage_sigma_ratio, "", 1.0, "honest",
        ))  # fmt: skip
    return rows


def _end_to_end(scene: Any) -> BenchRow:
    """``track_video`` (the command's loop) on :data:`CLIP_S` of the walk rendered to H.264."""
    from optiloc.locate import track_video
    from optiloc.render import render_clip
    from optiloc.track import PoseTracker

    frames = round(CLIP_S * scene.fps)
    with tempfile.TemporaryDirectory() as folder:
        clip = render_clip(scene, Path(folder) / "walk.mp4", frames)
        start = time.perf_counter()
        count = sum(1 for _ in track_video(clip, scene.beacons, scene.camera, scene.temporal_plan,
                                           PoseTracker(scene.beacons)))  # fmt: skip
        rate = count / (time.perf_counter() - start)
    return BenchRow.rate("track 1920x1080 H.264 at every frame (walk, ekf)", rate, "frames/s", scene.fps,
                         "real time (the camera's fps)")  # fmt: skip
