"""``optiloc camera``: check a camera file, calibrate it, predict its angular precision."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from rich.table import Table

from optiloc.beacons import load_beacons
from optiloc.camera import angular_sigma, calibrate, load_camera, load_observations, save_camera
from optiloc.cli._common import JsonOption, PlotOption, check_seed, emit, print_written, save_plot, stdout
from optiloc.errors import FieldError, FileFormatError, InputError

__all__ = ["camera_app"]

camera_app = typer.Typer(
    rich_markup_mode=None, help="Camera receivers: check, convert, calibrate, angular precision.",
    no_args_is_help=True,
)  # fmt: skip
CameraArgument = Annotated[
    Path, typer.Option("--camera", help="Camera file (.yaml, .json; also OpenCV FileStorage, ROS camera_info).")
]


@camera_app.command("check")
def camera_check(
    camera_file: Annotated[Path, typer.Argument(help="Camera file (.yaml, .json).")],
    as_json: JsonOption = False,
) -> None:
    """Validate a camera file and summarise it (model, sensor, field of view)."""
    camera = load_camera(camera_file)
    document = {
        **camera.as_dict(),
        "max_polar_deg": math.degrees(camera.max_polar_rad),
        "principal_point": list(camera.principal_point),
        "inverted": camera.inverted,
    }

    def render() -> None:
        fov = 2 * math.degrees(camera.max_polar_rad)
        shutter = f", rolling shutter {camera.row_rate_hz:g} rows/s" if camera.row_rate_hz else ""
        stdout.print(
            f"ok {camera_file}: {camera.model}, {camera.width_px} x {camera.height_px} px"
            + (f" of {1e6 * camera.pixel_pitch_m:g} um" if camera.pixel_pitch_m else "")
            + f", field of view {fov:.1f} deg{shutter}"
        )

    emit(as_json, document, render)


@camera_app.command("convert")
def camera_convert(
    camera_file: Annotated[Path, typer.Argument(help="Camera file: optiloc's, OpenCV FileStorage or ROS camera_info.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="The camera file to write (.yaml, .json).")],
    opencv: Annotated[
        bool, typer.Option("--opencv", help="Write OpenCV FileStorage (readable by cv2.FileStorage) instead.")
    ] = False,
    as_json: JsonOption = False,
) -> None:
    """Convert a camera file between optiloc's format, OpenCV FileStorage and ROS camera_info (read)."""
    from optiloc.camera.formats import save_opencv_camera

    camera = load_camera(camera_file)
    written = save_opencv_camera(camera, output) if opencv else save_camera(camera, output)
    document = {**camera.as_dict(), "written": str(written), "format": "opencv" if opencv else "optiloc"}
    emit(as_json, document, lambda: stdout.print(f"wrote {written}"))


@camera_app.command("from-photo")
def camera_from_photo(
    photo: Annotated[Path, typer.Argument(help="A photo (JPEG, ...) with EXIF tags.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="The camera file to write (.yaml, .json).")],
    as_json: JsonOption = False,
) -> None:
    """A first camera from a photo's EXIF (focal length, image size): a pinhole with its centre in the
    middle and no distortion, uncalibrated (optiloc camera calibrate measures one)."""
    from optiloc.camera.exif import camera_from_photo as from_photo

    camera, source = from_photo(photo)
    written = save_camera(camera, output)
    document = {**camera.as_dict(), **source, "written": str(written)}

    def render() -> None:
        stdout.print(
            f"uncalibrated camera from {photo.name}'s EXIF ({source['focal_from']}): {camera.width_px} x "
            f"{camera.height_px} px, focal length {source['focal_px']:.1f} px, centre in the middle, no distortion"
        )
        if source["orientation"] not in (1, None):
            stdout.print(f"the photo is shown rotated ({source['orientation_means']}); the camera is for its "
                         "pixels as stored, which optiloc reads")  # fmt: skip
        stdout.print(f"wrote {written}")

    emit(as_json, document, render)


@camera_app.command("from-scene")
def camera_from_scene(
    scene: Annotated[str, typer.Argument(help="A scene file, or an embedded scene (default, phone-photo, ...).")],
    output: Annotated[Path, typer.Option("-o", "--output", help="The camera file to write (.yaml, .json).")],
    as_json: JsonOption = False,
) -> None:
    """The camera a scene assumes, as a camera file (to edit, calibrate or pass as --camera)."""
    from optiloc.scene import load_scene

    camera = load_scene(scene).camera
    written = save_camera(camera, output)
    emit(as_json, {**camera.as_dict(), "written": str(written)}, lambda: stdout.print(f"wrote {written}"))


@camera_app.command("spots")
def camera_spots(
    camera_file: CameraArgument,
    beacons: Annotated[Path, typer.Option("--beacons", help="Beacon map (.yaml, .json, .csv).")],
    output: Annotated[Path, typer.Option("-o", "--output", help="The observations CSV to write.")],
    poses: Annotated[int, typer.Option("--poses", help="Known poses the camera is placed at.")] = 12,
    sigma_px: Annotated[float, typer.Option("--sigma-px", help="Centroid noise per axis [px].")] = 0.3,
    tilt_deg: Annotated[float, typer.Option("--tilt-deg", help="Largest roll, pitch and yaw [deg].")] = 10.0,
    seed: Annotated[int, typer.Option("--seed", help="Random seed.")] = 1,
    as_json: JsonOption = False,
) -> None:
    """Spots of the beacons seen from known poses, with centroid noise: the observations a calibration
    needs (measured, with a real camera, by filming the beacons from poses you know)."""
    from scipy.spatial.transform import Rotation

    from optiloc.camera import Observations, save_observations

    camera, beacon_map = load_camera(camera_file), load_beacons(beacons)
    if not 1 <= poses <= 10_000:
        raise InputError(f"--poses must be 1 to 10000, got {poses}")
    if not (math.isfinite(sigma_px) and 0 <= sigma_px <= 100) or not (math.isfinite(tilt_deg) and 0 <= tilt_deg <= 90):
        raise InputError("--sigma-px must be 0 to 100 px and --tilt-deg 0 to 90 deg")
    check_seed(seed)
    rng = np.random.default_rng(seed)
    low, high = beacon_map.positions.min(axis=0), beacon_map.positions.max(axis=0)
    rows = []
    for _ in range(poses):  # under the beacons, below the lowest of them
        position = rng.uniform([low[0], low[1], 0.0], [high[0], high[1], max(low[2] - 0.5, 0.0)])
        tilt = Rotation.from_euler("xyz", rng.uniform(-tilt_deg, tilt_deg, 3), degrees=True)
        seen = camera.project(tilt.inv().apply(beacon_map.positions - position))
        rows += [(position, tilt.as_quat(), beacon_map.ids[i], seen.pixels[i] + rng.normal(0.0, sigma_px, 2))
                 for i in np.flatnonzero(seen.visible)]  # fmt: skip
    if not rows:
        raise InputError(f"{camera_file}: no beacon of {beacons} is in view from any of the {poses} poses")
    position, quaternion, ids, pixels = zip(*rows, strict=True)
    observations = Observations(np.array(position), Rotation.from_quat(quaternion), ids, np.array(pixels))
    written = save_observations(observations, output)
    document = {"written": str(written), "poses": poses, "spots": len(rows)}
    emit(as_json, document, lambda: stdout.print(f"wrote {written}: {len(rows)} spots from {poses} poses"))


@camera_app.command("calibrate")
def camera_calibrate(
    camera_file: CameraArgument,
    beacons: Annotated[Path, typer.Option("--beacons", help="Beacon map (.yaml, .json, .csv).")],
    observations: Annotated[
        Path, typer.Option("--observations", help="CSV: pose,x_m,y_m,z_m,qx,qy,qz,qw,id,u_px,v_px.")
    ],
    fit: Annotated[
        str | None,
        typer.Option(
            "--fit",
            help="Parameters: k, principal_point, focal_length, distortion (comma-separated); default by the "
            "camera's model: k,principal_point (thin-lens, linear) or focal_length,principal_point (opencv, fisheye).",
        ),
    ] = None,
    output: Annotated[Path | None, typer.Option("-o", "--output", help="Write the calibrated camera.")] = None,
    as_json: JsonOption = False,
) -> None:
    """Fit camera parameters to spots of known beacons seen from known poses (least squares)."""
    camera = load_camera(camera_file)
    names = None if fit is None else tuple(name.strip() for name in fit.split(",") if name.strip())
    if names is not None and not names:
        raise InputError("--fit: name at least one parameter")
    beacon_map, seen = load_beacons(beacons), load_observations(observations)
    strangers = sorted(set(seen.ids) - set(beacon_map.ids))
    if strangers:
        raise FileFormatError(observations, "id", f"beacons not in {beacons.name}: {', '.join(strangers[:5])}")
    try:
        result = calibrate(camera, beacon_map, seen, names)
    except FieldError as error:  # what the spots themselves lack is said of their file
        if error.field != "observations":
            raise
        raise FileFormatError(observations, "", error.message) from None
    written = str(save_camera(result.camera, output)) if output is not None else None
    document = {
        "camera": result.camera.as_dict(),
        "fitted": list(result.fitted),
        "parameter_sigma": result.parameter_sigma.tolist(),
        "rms_px": result.rms_px,
        "spots": result.used,
        "output": written,
    }

    def render() -> None:
        stdout.print(
            f"calibrated {', '.join(result.fitted)} from {result.used} spots: RMS reprojection {result.rms_px:.3f} px"
        )
        for key in ("k", "k_rad_per_m", "principal_point_px", "camera_matrix", "distortion"):
            if key in document["camera"]:
                stdout.print(f"  {key}: {document['camera'][key]}")
        stdout.print(f"  parameter sigma: {np.array2string(result.parameter_sigma, precision=4)}")
        if written:
            stdout.print(f"wrote {written}")

    emit(as_json, document, render)


@camera_app.command("sigma")
def camera_sigma(
    camera_file: CameraArgument,
    sigma_px: Annotated[
        float | None, typer.Option("--sigma-px", help="Centroid noise per axis [px]; default 0.3.")
    ] = None,
    spot_electrons: Annotated[
        float | None,
        typer.Option("--spot-electrons", help="Instead of --sigma-px: electrons in a spot (with the options below)."),
    ] = None,
    psf_sigma_px: Annotated[float, typer.Option("--psf-sigma-px", help="Spot's Gaussian sigma [px].")] = 1.5,
    read_noise_e: Annotated[float, typer.Option("--read-noise-e", help="Read noise [electrons].")] = 3.0,
    background_e: Annotated[float, typer.Option("--background-e", help="Background per pixel [electrons].")] = 0.0,
    gain: Annotated[float | None, typer.Option("--gain-dn-per-e", help="Digital numbers per electron.")] = None,
    step_deg: Annotated[float, typer.Option("--step-deg", help="Polar-angle step of the table [deg].")] = 5.0,
    plot: PlotOption = None,
    as_json: JsonOption = False,
) -> None:
    """Angular error of a bearing against its polar angle, from centroid noise on the sensor (given, or
    from a spot's electrons, its size, the read noise, the background and the pixel values' rounding)."""
    from optiloc.camera import centroid_sigma_px

    camera = load_camera(camera_file)
    if spot_electrons is not None:
        if sigma_px is not None:
            raise InputError("give --sigma-px or --spot-electrons, not both")
        sigma_px = centroid_sigma_px(
            spot_electrons, psf_sigma_px, read_noise_e=read_noise_e, background_e=background_e, gain_dn_per_e=gain
        )
    sigma_px = 0.3 if sigma_px is None else sigma_px
    if not (math.isfinite(step_deg) and step_deg > 0):
        raise InputError("--step-deg must be a positive number of degrees")
    # arange stops short of its end: +1e-9 keeps the edge of the view when the step divides it
    polar = np.radians(np.arange(camera.min_polar_deg, math.degrees(camera.max_polar_rad) + 1e-9, step_deg))
    result = angular_sigma(camera, polar, sigma_px)

    def draw() -> Any:
        from optiloc.plot import new_figure, plot_angular_sigma

        figure, axes = new_figure(1, width_in=6.0)
        plot_angular_sigma(result, axes[0], title=f"{camera_file.name}: {camera.model}, {sigma_px:g} px")
        return figure

    document = {
        "sigma_px": sigma_px,
        "polar_deg": np.degrees(result.polar_rad).tolist(),
        "radial_deg": np.degrees(result.radial_rad).tolist(),
        "tangential_deg": np.degrees(result.tangential_rad).tolist(),
        "azimuth_deg": np.degrees(result.azimuth_rad).tolist(),
        "isotropic_deg": np.degrees(result.isotropic_rad).tolist(),
        "plot": save_plot(plot, draw),
    }

    def render() -> None:
        table = Table(title=f"{camera_file.name}: angular error for {sigma_px:g} px centroid noise [deg]")
        for column in ("polar", "radial", "tangential", "azimuth", "isotropic"):
            table.add_column(column, justify="right")
        for row in zip(
            *(document[key] for key in ("polar_deg", "radial_deg", "tangential_deg", "azimuth_deg", "isotropic_deg")),
            strict=True,
        ):
            table.add_row(*(f"{value:.4g}" for value in row))
        stdout.print(table)
        print_written(document)

    emit(as_json, document, render)
