"""Smooth trajectories and the IMU that rides on them."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from optiloc.errors import FileFormatError, InputError
from optiloc.imu import dead_reckon, load_imu, save_imu, simulate_imu
from optiloc.scene import Trajectory, Waypoint, default_scene

PATH = [
    {"position_m": [0.2, 0.3, 0.3], "rotation_deg": [0.0, 0.0, 0.0], "hold_s": 0.5},
    {"position_m": [0.8, 0.4, 0.35], "rotation_deg": [8.0, -5.0, 40.0], "move_s": 1.0},
    {"position_m": [0.6, 0.9, 0.3], "rotation_deg": [-6.0, 10.0, 120.0], "move_s": 1.2, "hold_s": 0.3},
    {"position_m": [0.3, 0.5, 0.4], "rotation_deg": [0.0, 4.0, 200.0], "move_s": 1.0},
]


def _walk(imu=None):
    return default_scene(trajectory=PATH, motion={"interpolation": "spline"}, imu=imu or {"rate_hz": 1000.0})


def test_a_spline_passes_through_its_waypoints_at_rest_at_each_stop():
    trajectory = Trajectory(tuple(Waypoint(**w) for w in PATH), "spline")
    arrivals = [0.5, 1.5, 2.7, 4.0]
    state = trajectory.kinematics(arrivals)
    np.testing.assert_allclose(
        state.poses.positions_m, np.array([w["position_m"] for w in PATH], dtype=float), atol=1e-12
    )
    expected = Rotation.concatenate([Waypoint(**w).rotation for w in PATH])
    assert np.all((state.poses.rotations * expected.inv()).magnitude() < 1e-9)
    # at rest at each stop: the holds, the start and the end
    stops = trajectory.kinematics([0.2, 0.5, 2.7, 2.8, 3.0, 4.0])
    for still in (stops.velocities_m_s, stops.accelerations_m_s2, stops.angular_rates_rad_s):  # no jerk at a stop
        np.testing.assert_allclose(still, 0.0, atol=1e-9)
    # the derivatives are the positions' and orientations' own (central differences)
    t, h = np.array([0.9, 1.7, 3.4]), 1e-5
    state = trajectory.kinematics(t)
    ahead, behind = trajectory.kinematics(t + h), trajectory.kinematics(t - h)
    velocity = (ahead.poses.positions_m - behind.poses.positions_m) / (2 * h)
    np.testing.assert_allclose(state.velocities_m_s, velocity, atol=1e-6)
    np.testing.assert_allclose(state.accelerations_m_s2, (ahead.velocities_m_s - behind.velocities_m_s) / (2 * h),
                               atol=1e-5)  # fmt: skip
    body = (behind.poses.rotations.inv() * ahead.poses.rotations).as_rotvec() / (2 * h)  # the body frame's turn
    np.testing.assert_allclose(state.angular_rates_rad_s, body, atol=1e-5)
    assert np.all(state.poses.moving) and not trajectory.kinematics([0.2]).poses.moving[0]


def test_a_linear_trajectory_has_no_imu():
    with pytest.raises(InputError, match="interpolation: spline"):
        Trajectory(tuple(Waypoint(**w) for w in PATH)).kinematics([1.0])
    with pytest.raises(FileFormatError, match="imu"):
        default_scene(trajectory=PATH, imu={"rate_hz": 200.0})


def test_noiseless_imu_samples_integrate_back_to_the_trajectory():
    scene = _walk()
    samples = simulate_imu(scene)
    assert len(samples) == 4001 and samples.times_s[-1] == pytest.approx(4.0)
    # at rest and level: the accelerometer feels gravity up, the gyro nothing
    np.testing.assert_allclose(samples.accel_m_s2[0], [0.0, 0.0, 9.80665], atol=1e-9)
    np.testing.assert_allclose(samples.gyro_rad_s[0], 0.0, atol=1e-12)
    first = scene.trajectory.kinematics([0.0])
    positions, rotations = dead_reckon(samples, first.poses.positions_m[0], first.velocities_m_s[0],
                                       first.poses.rotations[0])  # fmt: skip
    truth = scene.trajectory.kinematics(samples.times_s)
    # second order in the step: 6 um over 4 s at 1 kHz (a jump in a reading would leave millimetres)
    assert np.max(np.linalg.norm(positions - truth.poses.positions_m, axis=1)) < 2e-5
    assert np.max((rotations * truth.poses.rotations.inv()).magnitude()) < 1e-5


def test_the_imu_noise_biases_and_mounting_are_what_the_scene_says(tmp_path):
    bias = np.array([0.01, -0.02, 0.005])
    imu = {"rate_hz": 400.0, "gyro_noise_density": 1.7e-3, "accel_noise_density": 2.0e-2, "gyro_bias": bias.tolist(),
           "accel_bias": [0.1, 0.0, -0.05], "misalignment_deg": [0.0, 0.0, 90.0]}  # fmt: skip
    noisy, clean = simulate_imu(_walk(imu)), simulate_imu(_walk({"rate_hz": 400.0, "misalignment_deg": [0, 0, 90]}))
    error = noisy.gyro_rad_s - clean.gyro_rad_s - bias
    assert np.mean(error, axis=0) == pytest.approx([0, 0, 0], abs=4 * 1.7e-3 * 20 / math.sqrt(len(error)))
    assert np.std(error, axis=0) == pytest.approx([1.7e-3 * 20] * 3, rel=0.05)  # density x sqrt(400 Hz)
    # a quarter turn about z: the IMU's x is the camera's y
    level = _walk({"rate_hz": 400.0}).trajectory.kinematics(clean.times_s)
    np.testing.assert_allclose(clean.gyro_rad_s[:, 0], level.angular_rates_rad_s[:, 1], atol=1e-9)
    path = save_imu(noisy, tmp_path / "imu.csv")
    back = load_imu(path)
    np.testing.assert_array_equal(back.times_s, noisy.times_s)
    np.testing.assert_array_equal(back.gyro_rad_s, noisy.gyro_rad_s)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda rows: [rows[0], rows[2], rows[1], *rows[3:]], "times must increase"),
        (lambda rows: [*rows[:10], *rows[40:]], "a gap of"),
        (lambda rows: [rows[0], *(_scaled(r, 1, 4, 57.3 * 40) for r in rows[1:])], "degrees per second"),
        (lambda rows: [rows[0], *(_scaled(r, 4, 7, 1 / 9.80665) for r in rows[1:])], "not g"),
        (lambda rows: [*rows[:5], "1.0,nan,0,0,0,0,9.8", *rows[6:]], "finite"),
        (lambda rows: ["t,gx,gy,gz,ax,ay,az", *rows[1:]], "columns"),
    ],
    ids=["unsorted", "gap", "deg/s", "g", "NaN", "header"],
)
def test_an_imu_log_real_devices_get_wrong_is_refused(tmp_path, change, message):
    path = save_imu(simulate_imu(_walk({"rate_hz": 100.0})), tmp_path / "imu.csv")
    rows = path.read_text().splitlines()
    path.write_text("\n".join(change(rows)) + "\n")
    with pytest.raises(FileFormatError, match=message):
        load_imu(path)


def _scaled(row, start, stop, factor):
    cells = row.split(",")
    cells[start:stop] = [repr(float(c) * factor) for c in cells[start:stop]]
    return ",".join(cells)


def test_render_writes_the_imu_beside_the_frames(capsys, tmp_path):
    import yaml

    from tests.cli._helpers import run, run_json

    scene = tmp_path / "walk.yaml"
    scene.write_text(yaml.safe_dump({"extends": "default", "trajectory": PATH, "motion": {"interpolation": "spline"},
                                     "imu": {"rate_hz": 200.0}}))  # fmt: skip
    done = run_json(capsys, "render", str(scene), "-o", str(tmp_path / "still.png"), "--imu", str(tmp_path / "imu.csv"))
    assert done["imu"] == str(tmp_path / "imu.csv") and len(load_imu(tmp_path / "imu.csv")) == 801
    code, _, err = run(capsys, "render", "default", "-o", str(tmp_path / "x.png"), "--imu", str(tmp_path / "i.csv"))
    assert code == 2 and "no imu: block" in err


def test_the_walk_is_a_hand_carrying_a_camera_with_two_outages():
    from optiloc.render import Renderer
    from optiloc.scene import load_scene

    scene = load_scene("walk")
    assert scene.duration_s == pytest.approx(30.0) and scene.fps == 240 and len(scene.beacons) == 15
    times = np.arange(0.0, scene.duration_s, 0.05)
    state = scene.trajectory.kinematics(times)
    speed = np.linalg.norm(state.velocities_m_s, axis=1)[state.poses.moving]
    assert 1.0 <= float(np.median(speed)) <= 1.5
    tilt = np.degrees(np.arccos(state.poses.rotations.apply([0.0, 0.0, 1.0])[:, 2]))
    assert tilt.max() <= 20.0
    yaw = np.unwrap(state.poses.rotations.as_euler("xyz")[:, 2])
    assert np.degrees(yaw.max() - yaw.min()) > 180.0  # the yaw turns freely
    renderer = Renderer(scene, noise=False)
    in_view = np.array([renderer.truth(min(round(t * scene.fps), scene.frame_count - 1)).visible.sum() for t in times])
    starts = np.flatnonzero(np.diff((in_view < 2).astype(int)) == 1)
    assert len(starts) == 2  # two stretches with fewer than two beacons in view
    samples = simulate_imu(scene)
    assert len(samples) == 6001 and scene.imu is not None and scene.imu.rate_hz == 200
