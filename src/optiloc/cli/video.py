"""``optiloc scene``, ``render``, ``locate``, ``locate-image``, ``evaluate``: the end-to-end job."""

from __future__ import annotations

import json
import math
import sys
from collections import Counter
from dataclasses import replace
from pathlib import Path
from typing import Annotated, Any, Literal

import typer
from rich.table import Table
from scipy.spatial.transform import Rotation

from optiloc._files import STDIN, jsonable
from optiloc.cli._common import (
    JsonOption,
    PlotOption,
    emit,
    parse_floats,
    print_written,
    progress_bar,
    save_plot,
    stderr,
    stdout,
)
from optiloc.errors import InputError, OptilocError

__all__ = ["evaluate", "locate", "locate_image", "render", "scene_app"]

LedDiameterOption = Annotated[
    float | None,
    typer.Option(
        "--led-diameter-m",
        help="Round LEDs this wide: their perspective term is taken out; default the scene's, or 0 (unknown).",
    ),
]


def _led_diameter(given: float | None, loaded: Any) -> float:
    """The LEDs' diameter [m]: the option's, else the scene's, else 0 (unknown)."""
    return given if given is not None else loaded.led.diameter_m if loaded is not None else 0.0


scene_app = typer.Typer(rich_markup_mode=None, help="Scene files: the embedded default, and what a scene holds.")

SceneArgument = Annotated[
    str,
    typer.Argument(
        help="A scene file (.yaml, .json), or an embedded scene: default, imperfect, rolling-photo, phone-photo, walk."
    ),
]


def _mm(metres: float) -> str:
    return "n/a" if not math.isfinite(metres) else f"{1000.0 * metres:.3f}"


@scene_app.command("default")
def scene_default(
    output: Annotated[Path, typer.Option("-o", "--output", help="Where to write the scene (.yaml).")],
    name: Annotated[
        str, typer.Option("--name", help="Which embedded scene: default, imperfect, rolling-photo, phone-photo, walk.")
    ] = "default",
) -> None:
    """Write an embedded scene to a file, to read or edit (every field is commented)."""
    from optiloc._files import write_text
    from optiloc.scene import embedded_scene_text

    path = write_text(output, embedded_scene_text(name))
    stdout.print(f"wrote {path}")


@scene_app.command("show")
def scene_show(scene: SceneArgument = "default", as_json: JsonOption = False) -> None:
    """What a scene holds: beacons and codes, the plan, camera, sensor, trajectory, calibration error."""
    from optiloc.scene import load_scene

    loaded = load_scene(scene)
    error = loaded.calibration_error_rad()
    document = {
        "name": loaded.name,
        "source": loaded.source,
        "fps": loaded.fps,
        "frames": loaded.frame_count,
        "duration_s": loaded.duration_s,
        "beacons": {
            b: {"position_m": p.tolist(), "code": loaded.beacons.codes.get(b)}
            for b, p in zip(loaded.beacons.ids, loaded.beacons.positions, strict=True)
        },
        "plan": None if loaded.plan is None else loaded.plan.as_dict(),
        "identification": loaded.identification.model_dump(),
        "camera": loaded.camera.as_dict(),
        "sensor": loaded.sensor.model_dump(),
        "calibration_error": loaded.calibration_error.model_dump(),
        "bearing_error_rms_deg": math.degrees(error),
        "waypoints": len(loaded.trajectory.waypoints),
    }

    def render_text() -> None:
        stdout.print(f"scene {loaded.name} ({loaded.source}): {loaded.description}")
        stdout.print(
            f"{loaded.frame_count} frames at {loaded.fps:g} fps ({loaded.duration_s:g} s), "
            f"{len(loaded.trajectory.waypoints)} waypoints; {loaded.camera.model} camera "
            f"{loaded.camera.width_px}x{loaded.camera.height_px}, {loaded.sensor.shutter} shutter, "
            f"{loaded.sensor.colour} {loaded.sensor.bit_depth}-bit sensor"
        )
        table = Table(title=f"{len(loaded.beacons)} beacons ({loaded.identification.method} identification)")
        for column in ("id", "x [m]", "y [m]", "z [m]", "code"):
            table.add_column(column, justify="right")
        for beacon_id, position in zip(loaded.beacons.ids, loaded.beacons.positions, strict=True):
            code = loaded.beacons.codes.get(beacon_id, {})
            text = ", ".join(f"{c}: {'+'.join(f'{f:g}' for f in v) or 'DC'}" for c, v in code.items())
            table.add_row(beacon_id, *(f"{v:.3f}" for v in position), text)
        stdout.print(table)
        if loaded.plan is not None:
            plan = loaded.plan
            stdout.print(
                f"plan: {', '.join(f'{f:g}' for f in plan.frequencies)} Hz on {', '.join(plan.colours)}; "
                f"{plan.frames}-frame window ({plan.bin_hz:g} Hz bins), a fix every {loaded.hop_s:g} s"
            )
        stdout.print(f"bearing error of the calibration error (RMS over the clip): {math.degrees(error):.3f} deg")

    emit(as_json, document, render_text)


def render(
    scene: SceneArgument = "default",
    output: Annotated[
        Path,
        typer.Option("-o", "--output", help="clip.mkv/.mp4/.mov/.avi, a folder (PNG frames), or photo.png/.jpg."),
    ] = Path("clip.mkv"),
    truth: Annotated[Path | None, typer.Option("--truth", help="Write the ground truth CSV.")] = None,
    imu: Annotated[
        Path | None, typer.Option("--imu", help="Write the scene's IMU samples (CSV) over the whole trajectory.")
    ] = None,
    codec: Annotated[str | None, typer.Option("--codec", help="ffv1 (lossless, default for video), h264, png.")] = None,
    crf: Annotated[int, typer.Option("--crf", help="H.264 quality: 0 (lossless luma) to 51.")] = 12,
    quality: Annotated[
        int | None, typer.Option("--quality", help="JPEG quality 1-100; default the scene's sensor.jpeg_quality.")
    ] = None,
    start_s: Annotated[float, typer.Option("--start-s", help="First frame's time [s] (a still: its time).")] = 0.0,
    duration_s: Annotated[float | None, typer.Option("--duration-s", help="Render this long [s]; default all.")] = None,
    ideal_sensor: Annotated[bool, typer.Option("--ideal-sensor", help="No noise: each pixel its mean.")] = False,
    as_json: JsonOption = False,
) -> None:
    """Render a scene's frames to a video, a PNG folder or one still, with the ground truth beside."""
    from optiloc.records import TruthWriter
    from optiloc.render import Renderer
    from optiloc.scene import load_scene
    from optiloc.video import VideoWriter

    loaded = load_scene(scene)
    if not (math.isfinite(start_s) and start_s >= 0):
        raise InputError(f"--start-s must be a time >= 0 s, got {start_s}")
    first = round(start_s * loaded.fps)
    still = output.suffix.lower() in (".png", ".jpg", ".jpeg")
    count = 1 if still else loaded.frame_count - first
    if duration_s is not None:
        if not (math.isfinite(duration_s) and duration_s > 0):
            raise InputError(f"--duration-s must be a positive time, got {duration_s}")
        count = min(count, max(1, round(duration_s * loaded.fps)))
    if count < 1 or first >= loaded.frame_count:
        raise InputError(f"--start-s {start_s:g} s is past the scene's end ({loaded.duration_s:g} s)")
    written_imu = None
    if imu is not None:  # first: a scene without an IMU is refused before the frames take their time
        from optiloc.imu import save_imu, simulate_imu

        written_imu = save_imu(simulate_imu(loaded), imu)
    renderer = Renderer(loaded, noise=not ideal_sensor)
    camera = loaded.true_camera
    writer = VideoWriter(
        output, loaded.fps, camera.width_px, camera.height_px, colour=loaded.sensor.colour,
        bit_depth=loaded.sensor.bit_depth, codec=codec, crf=crf, first_frame=first,
        quality=loaded.sensor.jpeg_quality if quality is None else quality, exif=_exif(camera, loaded.name),
    )  # fmt: skip
    truth_writer = TruthWriter(truth, loaded.beacons.ids) if truth is not None else None
    try:
        with progress_bar("rendering", not as_json) as advance:
            for done, frame in enumerate(renderer.frames(first, first + count), start=1):
                writer.write(frame.image)
                if truth_writer is not None:
                    truth_writer.write(frame.truth)
                advance(done, count)
    finally:
        writer.close()
        if truth_writer is not None:
            truth_writer.close()
    document = {"scene": loaded.name, "output": str(output), "codec": writer.codec, "frames": count,
                "fps": loaded.fps, "truth": None if truth is None else str(truth),
                "imu": None if written_imu is None else str(written_imu)}  # fmt: skip
    emit(as_json, document, lambda: stdout.print(
        f"wrote {count} frame{'s' if count > 1 else ''} of {loaded.name} to {output} ({writer.codec})"
        + (f", truth to {truth}" if truth is not None else "")
        + (f", IMU samples to {written_imu}" if written_imu is not None else "")
    ))  # fmt: skip


def _exif(camera: Any, scene_name: str) -> dict[int, Any]:
    """EXIF tags of a rendered still: who made it and, for a camera in pixels, the 35 mm equivalent
    focal length (over the diagonal, as :func:`optiloc.camera.camera_from_photo` reads it back)."""
    tags: dict[int, Any] = {0x010F: "optiloc", 0x0110: f"render {scene_name}"}  # Make, Model
    if camera.camera_matrix is not None:
        focal_px = math.sqrt(camera.camera_matrix[0][0] * camera.camera_matrix[1][1])
        tags[0xA405] = round(focal_px * math.hypot(36.0, 24.0) / math.hypot(camera.width_px, camera.height_px))
    return tags


def _inputs(scene: str | None, beacons: Path | None, camera: Path | None) -> tuple[Any, Any, Any]:
    """(scene or None, beacon map, camera) from --scene, or --beacons and --camera."""
    from optiloc.beacons import load_beacons
    from optiloc.camera import load_camera
    from optiloc.scene import load_scene

    if scene is not None:
        if beacons is not None or camera is not None:
            raise InputError("give --scene, or --beacons and --camera, not both")
        loaded = load_scene(scene)
        return loaded, loaded.beacons, loaded.camera
    if beacons is None or camera is None:
        raise InputError("give --scene, or both --beacons (with codes) and --camera")
    return None, load_beacons(beacons), load_camera(camera)


def _plan(loaded: Any, beacon_map: Any, source: str | Path, fps: float | None, window_s: float | None) -> Any:
    """The decoder's plan: the scene's, else one from the beacons' codes at the video's frame rate."""
    from optiloc.ids import plan_from_codes
    from optiloc.video import open_video

    if loaded is not None and window_s is None and loaded.plan is not None:
        return loaded.plan
    if source == STDIN:  # read once: its rate is not probed ahead
        if fps is None:
            raise InputError("standard input is read once: give its frame rate (--fps) or a --scene with its plan")
        rate = fps
    else:
        with open_video(source, fps) as reader:
            rate = reader.info.fps
    window = window_s if window_s is not None else (loaded.identification.window_s if loaded else 0.5)
    waveform: Literal["sine", "square"] = loaded.identification.waveform if loaded else "sine"
    return plan_from_codes(beacon_map, rate, window_s=window, waveform=waveform)


def _mixing(text: str | None, scene: Any, colours: int) -> Any:
    """The colour mixing of --crosstalk, else the scene sensor's (its first ``colours`` rows and columns)."""
    import numpy as np

    if text is not None:
        return np.array(parse_floats(text, colours * colours, ",", "--crosstalk")).reshape(colours, colours)
    if scene is not None and scene.sensor.crosstalk is not None:
        return np.array(scene.sensor.crosstalk)[:colours, :colours]
    return None


def _orientation_option(text: str, scene: Any) -> Any:
    if text == "level":
        return None
    if text == "scene":
        if scene is None:
            raise InputError("--orientation scene needs --scene (its trajectory's orientation)")
        return lambda time: scene.trajectory.poses(time).rotations[0]
    x, y, z, w = parse_floats(text, 4, ",", "--orientation")
    if x * x + y * y + z * z + w * w == 0.0:
        raise InputError("--orientation: the quaternion x,y,z,w is zero")
    return Rotation.from_quat([x, y, z, w])


def locate(
    video: Annotated[
        str,
        typer.Argument(
            help="A video (mp4, mov, mkv, avi, ...), an image folder, an image, - (stdin), a stream URL "
            "(rtsp://, http://, udp://), a camera device (/dev/video0) or a camera index (0)."
        ),
    ],
    scene: Annotated[str | None, typer.Option("--scene", help="The scene it was filmed in ('default' too).")] = None,
    beacons: Annotated[Path | None, typer.Option("--beacons", help="Beacon map with codes (.yaml, .json).")] = None,
    camera: Annotated[Path | None, typer.Option("--camera", help="Camera file (.yaml, .json).")] = None,
    method_name: Annotated[
        str, typer.Option("--method", help="Solver: aoa, aoa-gauss-newton, adoa, adoa-grid, pose.")
    ] = "aoa",
    window_s: Annotated[
        float | None, typer.Option("--window-s", help="Decoder window [s]; default the scene's, else 0.5.")
    ] = None,
    hop_s: Annotated[
        float | None, typer.Option("--hop-s", help="Time between fixes [s]; default half the window.")
    ] = None,
    orientation: Annotated[
        str | None,
        typer.Option(
            "--orientation",
            help="AOA: 'level', 'scene' (its trajectory's) or a quaternion x,y,z,w; default scene with --scene.",
        ),
    ] = None,
    sigma_deg: Annotated[float, typer.Option("--sigma-deg", help="Smallest angular error of a bearing [deg].")] = 0.05,
    crosstalk: Annotated[
        str | None,
        typer.Option("--crosstalk", help="Colour codes: the sensor's mixing, row by row (n x n numbers, commas)."),
    ] = None,
    fps: Annotated[
        float | None, typer.Option("--fps", help="Frame rate of an image folder without video.json.")
    ] = None,
    output: Annotated[
        Path | None, typer.Option("-o", "--output", help="Write the fixes CSV; - streams them to stdout.")
    ] = None,
    stream_format: Annotated[
        str, typer.Option("--stream-format", help="What -o - streams: json (an object per line) or csv.")
    ] = "json",
    fix_rate: Annotated[
        str, typer.Option("--rate", help="window: a fix per window; frame: a fix at every frame (ids from its window).")
    ] = "window",
    alert_limit_m: Annotated[
        float | None,
        typer.Option("--alert-limit", help="Fixes whose protection level exceeds this [m] become 'unavailable'."),
    ] = None,
    led_diameter_m: LedDiameterOption = None,
    as_json: JsonOption = False,
) -> None:
    """Positions from a video: spots, tracks, identification, bearings, one fix per window.

    Fixes are written to --output as they come; if reading fails part-way, the fixes before are kept.
    """
    from optiloc.locate import locate_video
    from optiloc.records import FixesWriter, fix_row
    from optiloc.solve import method
    from optiloc.solve.fix import apply_alert_limit, check_alert_limit
    from optiloc.video import video_source

    source = video_source(video)
    check_alert_limit(alert_limit_m)  # before the work, not after it
    streaming = output == STDIN
    if streaming and as_json:
        raise InputError("-o - streams the fixes as JSON lines on stdout; leave out --json")
    if stream_format not in ("json", "csv"):
        raise InputError(f"--stream-format: expected json or csv, got {stream_format!r}")
    loaded, beacon_map, camera_model = _inputs(scene, beacons, camera)
    entry = method(method_name)
    if loaded is not None and loaded.identification.method == "stripes":
        raise InputError(f"scene {loaded.name} identifies beacons by stripes in one photo: use optiloc locate-image")
    plan = _plan(loaded, beacon_map, source, fps, window_s)
    hop = hop_s if hop_s is not None else (loaded.hop_s if loaded is not None and window_s is None else None)
    if crosstalk is not None and plan.colours == ("luma",):
        raise InputError("--crosstalk is for colour codes; these beacons' codes are on the luma")
    mixing = _mixing(crosstalk, loaded, len(plan.colours)) if plan.colours != ("luma",) else None
    text = orientation or ("scene" if loaded is not None else "level")
    if not entry.needs_orientation and orientation is not None:
        raise InputError(f"--method {entry.name} estimates the orientation; --orientation is for the AOA methods")
    rotation = _orientation_option(text, loaded) if entry.needs_orientation else None
    as_csv = streaming and stream_format == "csv"
    writer = FixesWriter(output) if output is not None and (not streaming or as_csv) else None
    rows: list[dict[str, Any]] = []
    dropped = 0
    try:
        with progress_bar(f"locating ({entry.name})", not as_json) as advance:
            for located in locate_video(
                source, beacon_map, camera_model, plan, method_name=entry.name, hop_s=hop, orientation=rotation,
                sigma_floor_deg=sigma_deg, fps=fps, mixing=mixing, on_frame=advance, rate=fix_rate,
                led_diameter_m=_led_diameter(led_diameter_m, loaded),
            ):  # fmt: skip
                if alert_limit_m is not None:
                    located = replace(located, fix=apply_alert_limit(located.fix, alert_limit_m))
                rows.append(fix_row(located))
                dropped = located.dropped_frames
                if writer is not None:
                    writer.write(located)
                if streaming and not as_csv:  # one JSON object per fix, flushed: a reader sees each as it comes
                    sys.stdout.write(json.dumps(jsonable(rows[-1])) + "\n")
                    sys.stdout.flush()
    except OptilocError:
        # with an output file (or stream) the fixes so far are already out, row by row; without one, show them
        if rows and not output:
            _report_fixes(rows, video, entry.name, as_json, dropped=dropped)
        raise
    finally:
        if writer is not None:
            writer.close()
    if not rows:
        raise InputError(f"{video}: shorter than one {plan.window_s:g} s window ({plan.frames} frames): no fix")
    damaged = sum(1 for row in rows if "damaged" in row["note"])
    if damaged and not as_json:
        stderr.print(f"optiloc: warning: {video}: {damaged} window(s) hold frames the decoder reported damaged",
                     soft_wrap=True)  # fmt: skip
    if dropped and not as_json:
        stderr.print(f"optiloc: warning: {video}: {dropped} frame(s) missing from the frame grid (dropped or late)",
                     soft_wrap=True)  # fmt: skip
    if all(row["spots"] == 0 for row in rows):
        if not streaming:
            _report_fixes(rows, video, entry.name, as_json, dropped=dropped)
        raise InputError(f"{video}: no beacon spots in any window (every fix too_few_beacons)")
    if streaming:  # stdout holds the fixes alone
        statuses = ", ".join(f"{s} {n}" for s, n in sorted(Counter(row["status"] for row in rows).items()))
        stderr.print(f"{len(rows)} fixes streamed ({statuses})")
        return
    _report_fixes(rows, video, entry.name, as_json, output, dropped)


def _report_fixes(
    rows: list[dict[str, Any]], video: str, name: str, as_json: bool, output: Path | None = None, dropped: int = 0
) -> None:
    statuses: dict[str, int] = {}
    for row in rows:
        statuses[row["status"]] = statuses.get(row["status"], 0) + 1
    document = {"video": video, "method": name, "fixes": rows, "statuses": statuses,
                "csv": None if output is None else str(output), "dropped_frames": dropped}  # fmt: skip

    def render_text() -> None:
        table = Table(title=f"{len(rows)} fixes of {Path(video).name or video} by {name}")
        for column in ("t [s]", "status", "x [m]", "y [m]", "z [m]", "sigma [mm]", "DOP", "spots", "ids", "rejected"):
            table.add_column(column, justify="right")
        shown = rows if len(rows) <= 30 else rows[:12] + rows[-12:]
        for k, row in enumerate(shown):
            if len(rows) > 30 and k == 12:
                table.add_row("...", *([""] * 9))
            spread = math.sqrt(sum(row[f"sigma_{a}_m"] ** 2 for a in "xyz"))
            table.add_row(
                f"{row['t_s']:.3f}", row["status"], *(f"{row[a]:.4f}" for a in ("x_m", "y_m", "z_m")), _mm(spread),
                f"{row['dop']:.3f}", str(row["spots"]), str(row["identified"]), row["rejected_ids"] or "-",
            )  # fmt: skip
        stdout.print(table)
        stdout.print("statuses: " + ", ".join(f"{k} {v}" for k, v in sorted(statuses.items())))
        print_written({"csv": document["csv"]})

    emit(as_json, document, render_text)


def locate_image(
    photo: Annotated[Path, typer.Argument(help="One photo from a rolling-shutter camera (png, jpg, tif).")],
    scene: Annotated[
        str | None, typer.Option("--scene", help="The scene it was taken in ('rolling-photo' too).")
    ] = None,
    beacons: Annotated[Path | None, typer.Option("--beacons", help="Beacon map, one frequency per beacon.")] = None,
    camera: Annotated[Path | None, typer.Option("--camera", help="Camera file with row_rate_hz.")] = None,
    method_name: Annotated[str, typer.Option("--method", help="Orientation-free solver: pose, adoa.")] = "pose",
    sigma_deg: Annotated[float, typer.Option("--sigma-deg", help="Smallest angular error of a bearing [deg].")] = 0.05,
    rate_tolerance: Annotated[
        float, typer.Option("--rate-tolerance", help="Largest share the true row rate is off the camera file's.")
    ] = 0.02,
    frequency_tolerance: Annotated[
        float | None,
        typer.Option(
            "--frequency-tolerance",
            help="Largest share an LED's frequency is off its nominal one; default the scene's drivers, or as "
            "far as the beacons' spacing allows (at most 0.03).",
        ),
    ] = None,
    led_diameter_m: LedDiameterOption = None,
    as_json: JsonOption = False,
) -> None:
    """The pose from one rolling-shutter photo: spots, stripe frequencies, bearings, 6-DoF pose.

    Every bright blob is listed with what became of it (used, rejected by the solver, or why it is no
    beacon: cut by the edge, no stripes, no beacon's frequency, too small), and the row-rate scale read
    from all the stripes together."""
    from optiloc.locate import locate_image as run
    from optiloc.records import fix_row
    from optiloc.solve import method

    loaded, beacon_map, camera_model = _inputs(scene, beacons, camera)
    if frequency_tolerance is None and loaded is not None:
        frequency_tolerance = loaded.frequency_tolerance
    entry = method(method_name)
    if entry.needs_orientation:
        raise InputError(
            f"a photo has no known orientation: use an orientation-free method (pose, adoa), not {entry.name}"
        )
    located = run(
        photo, beacon_map, camera_model, method_name=entry.name, sigma_floor_deg=sigma_deg,
        rate_tolerance=rate_tolerance, frequency_tolerance=frequency_tolerance,
        led_diameter_m=_led_diameter(led_diameter_m, loaded),
    )  # fmt: skip
    fix = located.fix
    report = located.photo
    assert report is not None  # locate_image always reports the photo
    euler = fix.orientation.as_euler("xyz", degrees=True).tolist() if fix.orientation is not None else None
    document = {
        "photo": str(photo), **fix_row(located), "rotation_deg": euler, "row_rate_scale": report.row_rate_scale,
        "background": report.background, "noise": report.noise, "bridge_rows": report.bridge_rows,
        "spots_found": [spot.as_dict() for spot in report.spots],
    }  # fmt: skip

    def render_text() -> None:
        table = Table(title=f"{photo.name}: {located.spots} bright blobs")
        for column in ("u, v [px]", "size [px]", "stripes", "frequency [Hz]", "beacon", "status", "why"):
            table.add_column(column, justify="left" if column in ("status", "why") else "right")
        for spot in report.spots:
            u0, u1, v0, v1 = spot.box
            frequency = spot.stripes.frequency_hz
            table.add_row(
                " ".join(f"{v:.1f}" for v in spot.centroid_px), f"{u1 - u0 + 1}x{v1 - v0 + 1}",
                f"{spot.stripes.stripes:.1f}", f"{frequency:.0f}" if spot.stripes.detected else "-",
                spot.beacon_id or "-", spot.status, spot.reason,
            )  # fmt: skip
        stdout.print(table)
        stdout.print(f"row rate {report.row_rate_scale:.4f} x the camera file's (from all the stripes together)")
        stdout.print(f"{photo.name}: {located.spots} spots, identified {', '.join(located.identified) or 'none'}")
        stdout.print(f"status {fix.status.value}; position {' '.join(f'{v:.4f}' for v in fix.position_m)} m")
        if euler is not None:
            stdout.print(f"orientation roll, pitch, yaw {', '.join(f'{v:.2f}' for v in euler)} deg")
        stdout.print(f"DOP {fix.dop:.3f}, RMS residual {math.degrees(fix.residual_rms_rad):.4f} deg")

    emit(as_json, document, render_text)
    if not fix.status.has_position:  # printed above: the blobs and why; then the one line and exit 2
        raise InputError(
            f"{photo}: no position ({fix.status.value}): {len(located.identified)} beacon(s) named of the "
            f"{entry.min_beacons} the {entry.name} solver needs"
        )


def evaluate(
    fixes: Annotated[
        Path, typer.Argument(help="Fixes CSV from 'optiloc locate -o', or a track CSV from 'optiloc track -o'.")
    ],
    truth: Annotated[Path, typer.Argument(help="Ground truth CSV from 'optiloc render --truth'.")],
    plot: PlotOption = None,
    as_json: JsonOption = False,
) -> None:
    """Error statistics of fixes against the truth, per static position and for motion, with a plot.

    A track (a pose at every frame) is scored for position and orientation, in outages (fewer than two
    beacons in view) and for consistency (NEES against its chi-square 95 % band)."""
    from optiloc.evaluate import evaluate_fixes
    from optiloc.records import load_fixes, load_truth
    from optiloc.track.records import is_track_file

    if is_track_file(fixes):
        _evaluate_track(fixes, truth, plot, as_json)
        return
    result = evaluate_fixes(load_fixes(fixes), load_truth(truth))

    def draw() -> Any:
        from optiloc.plot import evaluation_figure

        return evaluation_figure(result, title=f"{fixes.name} against {truth.name}")

    document = {**result.as_dict(), "plot": save_plot(plot, draw)}

    def render_text() -> None:
        table = Table(title=f"{fixes.name} against {truth.name}: 3D error [mm] of ok fixes")
        columns = (
            "windows",
            "fixes",
            "mean",
            "median",
            "p95",
            "max",
            "RMS",
            "predicted RMS",
            "bias x, y, z",
            "RMS x, y, z",
        )
        for column in columns:
            table.add_column(column, justify="right")
        for label, stats in (("static", result.static), ("moving", result.moving)):
            bias, spread = " ".join(map(_mm, stats.mean_axis_m)), " ".join(map(_mm, stats.rms_axis_m))
            table.add_row(
                label, str(stats.count), _mm(stats.mean_m), _mm(stats.median_m), _mm(stats.p95_m), _mm(stats.max_m),
                _mm(stats.rms_m), _mm(stats.predicted_m), bias, spread,
            )  # fmt: skip
        stdout.print(table)
        if result.positions:
            positions = Table(title="static positions")
            for column in ("segment", "true x, y, z [m]", "mean fix x, y, z [m]", "fixes", "mean error [mm]"):
                positions.add_column(column, justify="right")
            for row in result.positions:
                positions.add_row(
                    str(row.segment), " ".join(f"{v:.3f}" for v in row.true_m),
                    " ".join(f"{v:.4f}" for v in row.mean_fix_m), str(row.fixes), _mm(row.mean_error_m),
                )  # fmt: skip
            stdout.print(positions)
        rate = 100.0 * result.identified / result.in_view if result.in_view else math.nan
        stdout.print(
            f"identification: {result.identified} of {result.in_view} beacon-windows in view ({rate:.2f}%); "
            f"{result.windows_all_identified} of {result.scored_windows} windows with every beacon in view identified"
        )
        stdout.print("windows: " + ", ".join(f"{k} {v}" for k, v in sorted(result.windows.items()))
                     + "; statuses: " + ", ".join(f"{k} {v}" for k, v in sorted(result.statuses.items())))  # fmt: skip
        print_written(document)

    emit(as_json, document, render_text)


def _evaluate_track(track_path: Path, truth_path: Path, plot: Path | None, as_json: bool) -> None:
    from optiloc.records import load_truth
    from optiloc.track.evaluate import evaluate_track
    from optiloc.track.records import load_track

    result = evaluate_track(load_track(track_path), load_truth(truth_path))

    def draw() -> Any:
        from optiloc.plot import track_figure

        return track_figure(result, title=f"{track_path.name} against {truth_path.name}")

    document = {**result.as_dict(), "plot": save_plot(plot, draw)}

    def render_text() -> None:
        table = Table(title=f"{track_path.name} against {truth_path.name}: {result.frames} frames")
        for column in ("frames", "count", "mean", "median", "p95", "max", "RMS", "predicted RMS"):
            table.add_column(column, justify="right")
        for label, stats in (("all with a pose", result.position), ("outages (< 2 beacons)", result.outage)):
            table.add_row(label, str(stats.count), _mm(stats.mean_m), _mm(stats.median_m), _mm(stats.p95_m),
                          _mm(stats.max_m), _mm(stats.rms_m), _mm(stats.predicted_m))  # fmt: skip
        table.caption = "3D position error [mm]"
        stdout.print(table)
        o = result.orientation_deg
        stdout.print(f"orientation error [deg]: mean {o['mean']:.3f}, median {o['median']:.3f}, p95 {o['p95']:.3f}, "
                     f"max {o['max']:.3f}")  # fmt: skip
        stdout.print(f"NEES: position mean {result.nees_position:.2f} (3 expected), "
                     f"{100 * result.inside_band_position:.1f}% of frames inside the 95% band; pose mean "
                     f"{result.nees_pose:.2f} (6), {100 * result.inside_band_pose:.1f}% inside")  # fmt: skip
        if math.isfinite(result.outage_sigma_ratio):
            stdout.print(f"outages: error / stated sigma RMS {result.outage_sigma_ratio:.2f} (1 when honest)")
        stdout.print("statuses: " + ", ".join(f"{k} {v}" for k, v in sorted(result.statuses.items()))
                     + f"; {result.rejected} bearing(s) rejected")  # fmt: skip
        if result.latency_ms:
            latency = result.latency_ms
            stdout.print(f"the causal filter's latency per frame: median {latency['median']:.2f} ms, p95 "
                         f"{latency['p95']:.2f} ms, max {latency['max']:.2f} ms")  # fmt: skip
        print_written(document)

    emit(as_json, document, render_text)
