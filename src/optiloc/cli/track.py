"""``optiloc track``: a pose at every frame of a video from the tracking filter (with an IMU if given)."""

from __future__ import annotations

import math
import time
from collections import Counter
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.table import Table

from optiloc._files import STDIN
from optiloc.cli._common import JsonOption, emit, progress_bar, sigma_option, stderr, stdout
from optiloc.cli.video import _inputs, _mixing, _plan
from optiloc.errors import InputError, OptilocError

__all__ = ["track"]


def track(
    video: Annotated[
        str, typer.Argument(help="A video, an image folder, - (stdin), a stream URL, a camera device or index.")
    ],
    scene: Annotated[str | None, typer.Option("--scene", help="The scene it was filmed in ('walk' too).")] = None,
    beacons: Annotated[Path | None, typer.Option("--beacons", help="Beacon map with codes (.yaml, .json).")] = None,
    camera: Annotated[Path | None, typer.Option("--camera", help="Camera file (.yaml, .json).")] = None,
    imu: Annotated[
        Path | None,
        typer.Option("--imu", help="IMU samples CSV (t_s,gx_rad_s,gy_rad_s,gz_rad_s,ax_m_s2,ay_m_s2,az_m_s2)."),
    ] = None,
    imu_offset_s: Annotated[
        float, typer.Option("--imu-offset-s", help="The IMU clock minus the video's [s]: t_video = t_imu - offset.")
    ] = 0.0,
    smooth_track: Annotated[
        bool,
        typer.Option("--smooth", help="Offline: every frame's pose given all frames (written at the end)."),
    ] = False,
    output: Annotated[
        Path | None, typer.Option("-o", "--output", help="Write the track (a row per frame); - streams to stdout.")
    ] = None,
    form: Annotated[
        str, typer.Option("--format", help="csv, json (a line per frame) or ros (ROS 2 pose lines).")
    ] = "csv",
    frame_id: Annotated[str, typer.Option("--frame-id", help="The ros form's header.frame_id.")] = "map",
    sigma_deg: Annotated[
        float,
        typer.Option("--sigma-deg", help="Smallest angular error of a bearing [deg]: the calibration's, systematic."),
    ] = 0.05,
    accel_density: Annotated[
        float, typer.Option("--accel-density", help="Without an IMU: white-noise acceleration [(m/s^2)^2/Hz].")
    ] = 2.0,
    gate: Annotated[
        float, typer.Option("--gate", help="A bearing less likely than this at the predicted pose is rejected.")
    ] = 1e-3,
    estimator: Annotated[
        str, typer.Option("--estimator", help="ekf (error-state Kalman filter) or graph (GTSAM's iSAM2).")
    ] = "ekf",
    fps: Annotated[
        float | None, typer.Option("--fps", help="Frame rate of an image folder without video.json.")
    ] = None,
    shutter: Annotated[
        str | None,
        typer.Option(
            "--shutter",
            help="global, or rolling: each spot seen at its row's time (the camera's "
            "row_rate_hz). Default: the scene's, else global.",
        ),
    ] = None,
    as_json: JsonOption = False,
) -> None:
    """Track a moving camera: each frame's bearings update a pose-and-velocity filter.

    Without --imu the motion model is constant velocity; with it, the IMU's samples between frames move
    the state (the EKF integrates them; --estimator graph preintegrates them in GTSAM). A rolling
    shutter's spots are each seen at their row's time and carried to the frame's. States are written to
    --output as they come (causal); with --smooth, after the whole video, each given all frames."""
    from optiloc.imu import ImuSamples, load_imu
    from optiloc.locate import track_video
    from optiloc.track import PoseTracker, TrackSettings, smooth
    from optiloc.track.records import TRACK_FORMATS, TrackWriter
    from optiloc.video import video_source

    source = video_source(video)
    if form not in TRACK_FORMATS:
        raise InputError(f"--format: expected one of {', '.join(TRACK_FORMATS)}, got {form!r}")
    if not math.isfinite(imu_offset_s) or abs(imu_offset_s) > 1e6:
        raise InputError(f"--imu-offset-s: expected a finite offset [s], got {imu_offset_s!r}")
    if output == STDIN and as_json:
        raise InputError("-o - streams the track on stdout; leave out --json")
    if not 0 < gate < 1:
        raise InputError(f"--gate: expected a probability in (0, 1), got {gate!r}")
    if not (math.isfinite(accel_density) and 0 < accel_density < 1e6):
        raise InputError(f"--accel-density: expected a positive number [(m/s^2)^2/Hz], got {accel_density!r}")
    floor = sigma_option(sigma_deg)
    # the floor is what the camera's calibration holds to: the same error at every frame
    settings = TrackSettings(accel_density=accel_density, gate_probability=gate, systematic_sigma_rad=floor)
    loaded, beacon_map, camera_model = _inputs(scene, beacons, camera)
    shutter = shutter or (loaded.sensor.shutter if loaded is not None else "global")
    if shutter not in ("global", "rolling"):
        raise InputError(f"--shutter: expected global or rolling, got {shutter!r}")
    if loaded is not None and loaded.identification.method == "stripes":
        raise InputError(f"scene {loaded.name} identifies beacons by stripes in one photo: use optiloc locate-image")
    samples = None
    if imu is not None:
        read = load_imu(imu)
        samples = ImuSamples(read.times_s - imu_offset_s, read.gyro_rad_s, read.accel_m_s2)
    spec = loaded.imu if loaded is not None else None
    tracker = PoseTracker(beacon_map, settings, imu=samples, imu_spec=spec, estimator=estimator,  # type: ignore[arg-type]
                          keep_history=smooth_track)  # fmt: skip
    plan = _plan(loaded, beacon_map, source, fps, None)
    mixing = _mixing(None, loaded, len(plan.colours)) if plan.colours != ("luma",) else None
    writer = TrackWriter(output, form, frame_id) if output is not None and not smooth_track else None
    states: list[Any] = []
    started = time.perf_counter()
    try:
        with progress_bar("tracking", not as_json and output != STDIN) as advance:
            for state in track_video(source, beacon_map, camera_model, plan, tracker, sigma_floor_deg=sigma_deg,
                                     fps=fps, mixing=mixing, on_frame=advance,
                                     rolling_shutter=shutter == "rolling"):  # fmt: skip
                states.append(state)
                if writer is not None:
                    writer.write(state)
    except OptilocError:
        if states and writer is None and output is not None:  # smoothing: keep the causal states at least
            _write(output, form, frame_id, states)
            stderr.print(f"optiloc: the {len(states)} causal states before the error were written to {output}")
        raise
    finally:
        if writer is not None:
            writer.close()
    elapsed = time.perf_counter() - started
    if not states:
        raise InputError(f"{video}: shorter than one {plan.window_s:g} s window ({plan.frames} frames): no pose")
    if smooth_track:
        states = smooth(tracker, states)
        if output is not None:
            _write(output, form, frame_id, states)
    _report(states, tracker, video, output, elapsed, samples is not None, smooth_track, as_json)


def _write(path: Path, form: str, frame_id: str, states: list[Any]) -> None:
    from optiloc.track.records import TrackWriter

    with TrackWriter(path, form, frame_id) as writer:
        for state in states:
            writer.write(state)


def _report(states: list[Any], tracker: Any, video: str, output: Path | None, elapsed: float, with_imu: bool,
            smoothed: bool, as_json: bool) -> None:  # fmt: skip
    import numpy as np

    statuses = dict(Counter(s.status.value for s in states))
    posed = [s for s in states if s.has_pose]
    sigma = [math.sqrt(max(float(np.trace(s.covariance[:3, :3])), 0.0)) for s in posed]
    document = {
        "video": video, "frames": len(states), "statuses": statuses, "rejected_bearings": tracker.rejected,
        "imu": with_imu, "smoothed": smoothed, "median_sigma_m": float(np.median(sigma)) if sigma else math.nan,
        "frames_per_s": len(states) / elapsed if elapsed > 0 else math.nan,
        "latency_ms": {"median": 1e3 * float(np.median(tracker.latencies_s)),
                       "p95": 1e3 * float(np.percentile(tracker.latencies_s, 95))},
        "output": str(output) if output is not None else None,
    }  # fmt: skip
    if output == STDIN:
        stderr.print(f"{len(states)} states streamed ({', '.join(f'{k} {v}' for k, v in sorted(statuses.items()))})")
        return

    def render_text() -> None:
        # the heading on a line of its own: as a title it would wrap to the two columns' width
        stdout.print(f"{video}: {len(states)} frames tracked ({'IMU' if with_imu else 'constant velocity'}"
                     f"{', smoothed' if smoothed else ''})")  # fmt: skip
        table = Table()
        for column in ("status", "frames"):
            table.add_column(column, justify="right")
        for name, count in sorted(statuses.items()):
            table.add_row(name, str(count))
        stdout.print(table)
        if posed:
            last = posed[-1]
            stdout.print(f"last pose at {last.time_s:.3f} s: {' '.join(f'{v:.4f}' for v in last.position_m)} m")
        latency = document["latency_ms"]
        stdout.print(f"median 3D sigma {1000 * document['median_sigma_m']:.1f} mm; {tracker.rejected} bearing(s) "
                     f"rejected by the gate; {document['frames_per_s']:.0f} frames/s; the filter's latency "
                     f"{latency['median']:.2f} ms median, {latency['p95']:.2f} ms p95 per frame")  # fmt: skip
        if output is not None:
            stdout.print(f"wrote {output}")

    emit(as_json, document, render_text)
