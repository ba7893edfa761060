import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from optiloc.beacons import grid_layout, save_beacons
from tests.cli._helpers import run, run_json


def test_camera_commands(capsys, tmp_path):
    from optiloc.camera import CameraModel, save_camera

    camera = save_camera(
        CameraModel(
            "fisheye", 1920, 1080, 1.55e-6, camera_matrix=[[600, 0, 959.5], [0, 600, 539.5], [0, 0, 1]], fov_deg=170
        ),
        tmp_path / "camera.yaml",
    )
    checked = run_json(capsys, "camera", "check", str(camera))
    assert checked["max_polar_deg"] == pytest.approx(85.0)
    sigma = run_json(
        capsys, "camera", "sigma", "--camera", str(camera), "--step-deg", "20", "--plot", str(tmp_path / "s.png")
    )
    assert sigma["polar_deg"] == pytest.approx([0.0, 20.0, 40.0, 60.0, 80.0])
    assert all(value > 0 for value in sigma["radial_deg"])
    beacons = save_beacons(grid_layout(3, 3, 1.0, 2.5, center=(1.0, 1.0)), tmp_path / "room.csv")
    room = run_json(capsys, "dop", "map", "--beacons", str(beacons), "--camera", str(camera), "--step", "0.1")
    assert room["convention"] == "isotropic" and 0 < room["mean_sigma_p_m"] < 0.01
    code, _, err = run(capsys, "dop", "map", "--beacons", str(beacons), "--camera", str(camera), "--fov-deg", "90")
    assert code == 2 and "--camera sets the field of view" in err


def test_camera_calibrate_command(capsys, tmp_path):
    from optiloc.camera import CameraModel, Observations, save_camera, save_observations

    truth = CameraModel("linear", 1280, 1024, 6e-6, k_rad_per_m=300.0, principal_point_px=(645.0, 508.0))
    beacons = grid_layout(5, 5, 0.5, 2.5, center=(1.0, 1.0))
    rng = np.random.default_rng(2)
    rows = []
    for _ in range(15):
        position = rng.uniform([0, 0, 0], [2, 2, 1])
        rotation = Rotation.from_euler("xyz", rng.uniform(-8, 8, 3), degrees=True)
        projected = truth.project(rotation.inv().apply(beacons.positions - position))
        rows += [
            (position, rotation.as_quat(), beacons.ids[i], projected.pixels[i] + rng.normal(0, 0.3, 2))
            for i in np.flatnonzero(projected.visible)
        ]
    observations = Observations(
        np.array([r[0] for r in rows]),
        Rotation.from_quat(np.array([r[1] for r in rows])),
        tuple(r[2] for r in rows),
        np.array([r[3] for r in rows]),
    )
    paths = (
        save_camera(truth.with_changes(k_rad_per_m=330.0, principal_point_px=None), tmp_path / "guess.yaml"),
        save_beacons(beacons, tmp_path / "b.csv"),
        save_observations(observations, tmp_path / "obs.csv"),
    )
    guess, beacon_file, observation_file = (str(path) for path in paths)
    document = run_json(
        capsys, "camera", "calibrate", "--camera", guess, "--beacons", beacon_file, "--observations", observation_file,
        "-o", str(tmp_path / "fitted.yaml"),
    )  # fmt: skip
    assert document["camera"]["k_rad_per_m"] == pytest.approx(300.0, rel=0.005)
    assert (tmp_path / "fitted.yaml").exists()


def test_a_scenes_camera_and_simulated_spots_calibrate_back(capsys, tmp_path):
    """``camera from-scene`` and ``camera spots`` make the files ``camera calibrate`` needs."""
    from optiloc.camera import load_camera, load_observations

    room = tmp_path / "room.yaml"
    run_json(capsys, "beacons", "tessellate", "--layout", "hexagon", "--a", "1.2", "--height", "2.2", "--area",
             "0,0,6,4", "-o", str(room))  # fmt: skip
    camera = tmp_path / "cam.yaml"
    run_json(capsys, "camera", "from-scene", "default", "-o", str(camera))
    assert load_camera(camera).model == "fisheye"
    spots = tmp_path / "spots.csv"
    made = run_json(capsys, "camera", "spots", "--camera", str(camera), "--beacons", str(room), "--poses", "12",
                    "--sigma-px", "0.0", "-o", str(spots))  # fmt: skip
    observations = load_observations(spots)
    assert made["spots"] == len(observations) > 50
    # noiseless spots are the camera's projections of the beacons from those poses, exactly
    truth = load_camera(camera)
    from optiloc.beacons import load_beacons

    beacons = load_beacons(room)
    offsets = beacons.positions[[beacons.row_of[i] for i in observations.ids]] - observations.positions_m
    pixels = truth.project(observations.rotations.inv().apply(offsets)).pixels
    np.testing.assert_allclose(observations.pixels, pixels, atol=1e-9)
    code, _, err = run(capsys, "camera", "spots", "--camera", str(camera), "--beacons", str(room), "--poses", "0",
                       "-o", str(spots))  # fmt: skip
    assert code == 2 and "--poses" in err
