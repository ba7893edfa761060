import json
import math

import cv2
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from optiloc.beacons import grid_layout
from optiloc.camera import CameraModel, Observations, angular_sigma, calibrate, load_camera, save_camera
from optiloc.errors import FileFormatError, InputError
from optiloc.geometry import direction_from_azimuth_polar

CAMERAS = {
    "thin-lens": CameraModel("thin-lens", 1920, 1080, 1.55e-6, focal_length_m=2.9e-3, k=1.02),
    "linear": CameraModel("linear", 1280, 1024, 6e-6, k_rad_per_m=1 / 3.2e-3, fov_deg=120, min_polar_deg=3),
    "opencv": CameraModel(
        "opencv",
        1920,
        1080,
        1.55e-6,
        camera_matrix=[[1400, 0, 955], [0, 1390, 545], [0, 0, 1]],
        distortion=(-0.12, 0.03, 0.001, -0.0005, -0.002),
    ),
    "fisheye": CameraModel(
        "fisheye",
        1920,
        1080,
        1.55e-6,
        camera_matrix=[[600, 0, 960], [0, 600, 540], [0, 0, 1]],
        distortion=(0.05, -0.01, 0.002, -0.0003),
        fov_deg=190,
    ),
}


def _angle(a, b):
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


@pytest.mark.parametrize("name", list(CAMERAS))
@given(fraction=st.floats(0.0, 1.0), azimuth=st.floats(-math.pi, math.pi))
def test_project_and_unproject_are_inverse(name, fraction, azimuth):
    camera = CAMERAS[name]
    polar = camera.min_polar_rad + fraction * (camera.max_polar_rad - camera.min_polar_rad)
    direction = direction_from_azimuth_polar(azimuth, polar)
    projected = camera.project(direction)
    assert projected.in_fov
    if projected.in_image:
        assert _angle(camera.unproject(projected.pixels), direction) < 1e-9


def test_opencv_models_agree_with_opencv():
    rng = np.random.default_rng(0)
    d = rng.normal(size=(500, 3))
    d[:, 2] = np.abs(d[:, 2]) + 1.5
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    for name, project in (("opencv", cv2.projectPoints), ("fisheye", cv2.fisheye.projectPoints)):
        camera = CAMERAS[name]
        ours = camera.project(d)
        theirs, _ = project(
            d.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), np.array(camera.camera_matrix), np.array(camera.distortion)
        )
        ok = ours.in_fov
        np.testing.assert_allclose(ours.pixels[ok], theirs.reshape(-1, 2)[ok], atol=1e-9)


def linear_k(camera):
    assert camera.k_rad_per_m is not None
    return camera.k_rad_per_m


def test_the_papers_formulas():
    thin = CAMERAS["thin-lens"]
    theta = math.radians(20.0)
    pixel = thin.project(direction_from_azimuth_polar(0.0, theta)).pixels
    rho_m = (pixel[0] - thin.principal_point[0]) * thin.pixel_pitch_m
    assert thin.k is not None and thin.focal_length_m is not None and linear_k(CAMERAS["linear"]) > 0
    assert math.atan(thin.k * rho_m / thin.focal_length_m) == pytest.approx(theta)  # paper 000 eq. (2)
    linear = CAMERAS["linear"]
    pixel = linear.project(direction_from_azimuth_polar(0.0, theta)).pixels
    # paper 001 eqs. (2)-(3): theta = k rho, the image inverted (azimuth - 180 deg)
    assert pixel[0] < linear.principal_point[0]
    assert linear.pixel_pitch_m is not None
    rho = math.hypot(*(np.asarray(pixel) - linear.principal_point)) * linear.pixel_pitch_m
    assert linear_k(linear) * rho == pytest.approx(theta)


def test_outside_the_view_is_reported_not_projected():
    camera = CAMERAS["thin-lens"]
    outside = camera.project([[1.0, 0.0, 0.2], [0.0, 0.0, -1.0], [0.0, 0.0, 1.0]])
    np.testing.assert_array_equal(outside.in_fov, [False, False, True])
    assert np.all(np.isnan(outside.pixels[:2]))
    wide = CAMERAS["fisheye"].project(direction_from_azimuth_polar(math.pi / 2, math.radians(80.0)))
    assert wide.in_fov and not wide.in_image  # beyond the short side of the sensor
    blind = CAMERAS["linear"].project(direction_from_azimuth_polar(0.0, math.radians(1.0)))
    assert not blind.in_fov  # below the 3 deg minimum polar angle
    with pytest.raises(InputError, match="off the"):
        camera.unproject([[-5.0, 10.0]])
    with pytest.raises(InputError, match="NaN"):
        camera.unproject([[np.nan, 10.0]])


def test_camera_files(tmp_path):
    for name, camera in CAMERAS.items():
        for suffix in (".yaml", ".json"):
            loaded = load_camera(save_camera(camera, tmp_path / f"{name}{suffix}"))
            assert loaded == camera


@pytest.mark.parametrize(
    ("text", "where", "message"),
    [
        ("model: thin-lens\nwidth_px: 10\n", "height_px", "Field required"),
        ("model: pinhole\nwidth_px: 10\nheight_px: 10\npixel_pitch_m: 1e-6\n", "model", "Input should be"),
        ("model: thin-lens\nwidth_px: 10\nheight_px: 10\npixel_pitch_m: 1e-6\n", "focal_length_m", "required"),
        ("model: linear\nwidth_px: 10\nheight_px: 10\npixel_pitch_m: -1\nk_rad_per_m: 1\n", "pixel_pitch_m", "greater"),
        (
            "model: opencv\nwidth_px: 10\nheight_px: 10\npixel_pitch_m: 1e-6\nprincipal_point_px: [5, 5]\n"
            "camera_matrix: [[10, 0, 5], [0, 10, 5], [0, 0, 1]]\n",
            "principal_point_px",
            "from camera_matrix",
        ),
        (
            "model: linear\nwidth_px: 10\nheight_px: 10\npixel_pitch_m: 1e-6\nk_rad_per_m: 1\nfocus: 3\n",
            "focus",
            "Extra",
        ),
    ],
)
def test_bad_camera_files(tmp_path, text, where, message):
    path = tmp_path / "camera.yaml"
    path.write_text(text)
    with pytest.raises(FileFormatError) as caught:
        load_camera(path)
    assert caught.value.where == where
    assert message in caught.value.message


def _observations(camera, beacons, rng, poses=20, noise_px=0.3):
    positions, quaternions, ids, pixels = [], [], [], []
    for _ in range(poses):
        position = np.array([rng.uniform(0, 2), rng.uniform(0, 2), rng.uniform(0, 1)])
        rotation = Rotation.from_euler("xyz", rng.uniform(-10, 10, 3), degrees=True)
        projected = camera.project(rotation.inv().apply(beacons.positions - position))
        for index in np.flatnonzero(projected.visible):
            positions.append(position)
            quaternions.append(rotation.as_quat())
            ids.append(beacons.ids[index])
            pixels.append(projected.pixels[index] + rng.normal(0, noise_px, 2))
    return Observations(np.array(positions), Rotation.from_quat(np.array(quaternions)), tuple(ids), np.array(pixels))


@pytest.mark.parametrize(
    ("truth", "guess"),
    [
        (
            CameraModel(
                "thin-lens", 1920, 1080, 1.55e-6, focal_length_m=2.0e-3, k=1.07, principal_point_px=(965.0, 532.0)
            ),
            {"k": 1.0, "principal_point_px": None},
        ),
        (
            CameraModel("linear", 1280, 1024, 6e-6, k_rad_per_m=300.0, principal_point_px=(645.0, 508.0)),
            {"k_rad_per_m": 320.0, "principal_point_px": None},
        ),
    ],
)
def test_calibration_recovers_k_within_half_a_percent(truth, guess):
    rng = np.random.default_rng(1)
    beacons = grid_layout(5, 5, 0.5, 2.5, center=(1.0, 1.0))
    observations = _observations(truth, beacons, rng)
    result = calibrate(truth.with_changes(**guess), beacons, observations)
    scale = result.camera.k if truth.model == "thin-lens" else result.camera.k_rad_per_m
    expected = truth.k if truth.model == "thin-lens" else truth.k_rad_per_m
    assert scale == pytest.approx(expected, rel=0.005)
    assert result.camera.principal_point == pytest.approx(truth.principal_point, abs=0.5)
    assert 0.2 < result.rms_px < 0.4
    with pytest.raises(InputError, match="fits some of"):
        calibrate(truth, beacons, observations, ("distortion",))


def test_angular_sigma_follows_the_projection():
    sigma_px = 0.3
    linear = CameraModel("linear", 1280, 1024, 6e-6, k_rad_per_m=300.0)
    result = angular_sigma(linear, np.radians([5.0, 20.0, 45.0]), sigma_px)
    np.testing.assert_allclose(result.radial_rad, 300.0 * 6e-6 * sigma_px, rtol=1e-5)  # constant: paper 001
    assert np.all(np.diff(result.azimuth_rad) < 0)  # the azimuth error grows towards the centre
    thin = CAMERAS["thin-lens"]
    theta = np.radians([0.0, 10.0, 25.0])
    assert thin.k is not None and thin.focal_length_m is not None and thin.pixel_pitch_m is not None
    expected = sigma_px * thin.pixel_pitch_m * thin.k / thin.focal_length_m * np.cos(theta) ** 2
    np.testing.assert_allclose(angular_sigma(thin, theta, sigma_px).radial_rad, expected, rtol=1e-5)


@pytest.mark.parametrize(
    ("model", "distortion"),
    [("opencv", [-0.3, 0.0, 0.0, 0.0, 0.0]), ("opencv", [-0.5, 0.0, 0.0, 0.0, 0.0]), ("fisheye", [-0.2, 0, 0, 0])],
)
def test_strong_distortion_stops_at_its_fold(model, distortion):
    """Past the fold the image radius shrinks again: two directions would share a pixel."""
    focal = 1000.0 if model == "opencv" else 600.0
    camera = CameraModel(
        model, 1920, 1080, 1e-6, camera_matrix=[[focal, 0, 959.5], [0, focal, 539.5], [0, 0, 1]], distortion=distortion
    )
    fold = camera.model_limit_rad
    assert fold < (math.radians(89.9) if model == "opencv" else math.pi)
    polar = np.radians(np.arange(1.0, 179.0, 0.5))
    directions = direction_from_azimuth_polar(np.full(polar.shape, 0.3), polar)
    projected = camera.project(directions)
    assert not projected.in_fov[polar > fold + 1e-6].any()  # nothing past the fold is projected
    visible = projected.visible
    back = camera.unproject(projected.pixels[visible])
    assert np.max(np.linalg.norm(back - directions[visible], axis=1)) < 1e-8
    radius = np.hypot(*(projected.pixels[visible] - camera.principal_point).T)
    assert np.all(np.diff(radius) > 0)  # one pixel, one direction


def test_a_linear_lens_past_half_a_turn_is_cut_at_180_deg():
    camera = CameraModel("linear", 4000, 4000, 6e-6, k_rad_per_m=300.0)
    assert camera.max_polar_rad == pytest.approx(math.pi)
    with pytest.raises(InputError, match="cannot be inverted"):
        camera.unproject([[0.0, 0.0]])  # the corner: 5.1 rad from the axis


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"pixel_pitch_m": None}, "pixel_pitch_m"),
        ({"principal_point_px": (1.0, 2.0, 3.0)}, "two numbers"),
        ({"principal_point_px": (math.nan, 2.0)}, "finite"),
        ({"width_px": math.nan}, "width_px"),
        ({"focal_length_m": 2e-3}, "not a parameter of the linear model"),
    ],
)
def test_cameras_built_in_code_get_clear_errors(changes, message):
    fields = {"model": "linear", "width_px": 10, "height_px": 10, "pixel_pitch_m": 1e-6, "k_rad_per_m": 1.0}
    with pytest.raises(InputError, match=message):
        CameraModel(**{**fields, **changes})


def test_calibration_refuses_bad_observations():
    truth = CameraModel("linear", 1280, 1024, 6e-6, k_rad_per_m=300.0)
    beacons = grid_layout(5, 5, 0.5, 2.5, center=(1.0, 1.0))
    observations = _observations(truth, beacons, np.random.default_rng(2))
    with pytest.raises(InputError, match="more than once"):
        calibrate(truth, beacons, observations, ("k", "k"))
    off = Observations(
        observations.positions_m,
        observations.rotations,
        observations.ids,
        observations.pixels + np.array([5000.0, 0.0]),
    )
    with pytest.raises(InputError, match="off the 1280 x 1024 sensor"):
        calibrate(truth, beacons, off)
    narrow = truth.with_changes(fov_deg=40.0)  # the guess's view does not limit which spots count
    assert calibrate(narrow, beacons, observations).used == len(observations.ids)


def test_centroid_noise_from_the_sensor_matches_rendered_spots():
    """The predicted centroid scatter (shot, read and background noise, value rounding) against the
    scatter of spots the renderer draws, measured with the extractor's box."""
    from optiloc._spots import measure
    from optiloc.camera import centroid_sigma_px
    from optiloc.render import Renderer
    from tests.scenes import STATIC, small_scene

    scene = small_scene(trajectory=STATIC[:1], identification={"depth": 0.01})  # a steady spot
    renderer = Renderer(scene)
    truth = renderer.truth(0)
    b = int(np.argmax(np.where(truth.visible & (truth.signal_e < 15_000), truth.signal_e, 0.0)))
    u, v = truth.pixels_px[b]
    radius = 10
    centre = np.array([[round(u), round(v)]])
    offsets = []
    for index in range(300):
        image = renderer.frame(index).image
        raw = measure(image, centre, np.array([radius]))[0]
        level = float(np.median(image[:40, :40]))
        offsets.append((raw[1] - level * raw[6]) / (raw[0] - level * raw[5]) - u)
    sensor = scene.sensor
    predicted = centroid_sigma_px(
        truth.signal_e[b], sensor.psf_sigma_px, read_noise_e=sensor.read_noise_e,
        background_e=sensor.ambient_e_per_s * sensor.exposure_s, gain_dn_per_e=sensor.gain_dn_per_e,
        box_radius_px=radius,
    )  # fmt: skip
    assert np.std(offsets) == pytest.approx(predicted, rel=0.25)
    brighter = centroid_sigma_px(4 * truth.signal_e[b], sensor.psf_sigma_px)
    assert brighter == pytest.approx(centroid_sigma_px(truth.signal_e[b], sensor.psf_sigma_px) / 2, rel=1e-9)


def test_calibration_by_default_fits_what_the_default_scenes_fisheye_has(tmp_path, capsys):
    """Without --fit, the scene's own (fisheye) camera gets its focal lengths and principal point
    fitted; ``k`` belongs to the thin-lens and linear models only."""
    from optiloc.beacons import save_beacons
    from optiloc.camera import save_observations
    from optiloc.camera.calibrate import DEFAULT_FIT
    from optiloc.cli import main
    from optiloc.scene import default_scene

    truth = default_scene().camera
    assert truth.model == "fisheye"
    assert set(DEFAULT_FIT) == {"thin-lens", "linear", "opencv", "fisheye"}
    beacons = grid_layout(5, 5, 0.5, 2.5, center=(1.0, 1.0))
    observations = _observations(truth, beacons, np.random.default_rng(3))
    guess = truth.with_changes(camera_matrix=[[660.0, 0.0, 950.0], [0.0, 655.0, 545.0], [0.0, 0.0, 1.0]])
    result = calibrate(guess, beacons, observations)
    assert result.fitted == ("focal_length", "principal_point")
    np.testing.assert_allclose(result.camera.matrix, truth.matrix, atol=0.5)
    assert result.camera.distortion_coefficients == truth.distortion_coefficients  # not fitted unless asked
    assert 0.2 < result.rms_px < 0.4

    paths = [
        str(save_camera(guess, tmp_path / "guess.yaml")),
        str(save_beacons(beacons, tmp_path / "room.yaml")),
        str(save_observations(observations, tmp_path / "spots.csv")),
    ]
    args = ["camera", "calibrate", "--camera", paths[0], "--beacons", paths[1], "--observations", paths[2]]
    with pytest.raises(SystemExit) as stopped:
        main([*args, "-o", str(tmp_path / "calibrated.yaml"), "--json"])
    assert stopped.value.code == 0
    document = json.loads(capsys.readouterr().out)
    assert document["fitted"] == ["focal_length", "principal_point"]
    np.testing.assert_allclose(load_camera(tmp_path / "calibrated.yaml").matrix, truth.matrix, atol=0.5)
    with pytest.raises(SystemExit) as stopped:  # naming k for a fisheye still says what it has
        main([*args, "--fit", "k"])
    assert stopped.value.code == 2
    assert "fits some of focal_length, principal_point, distortion" in capsys.readouterr().err
