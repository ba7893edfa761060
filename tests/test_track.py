"""The tracking filter: its factors, the causal filter with and without an IMU, gating, coasting, smoothing."""

import math
from dataclasses import replace

import gtsam
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from optiloc.bearings import Bearings
from optiloc.errors import InputError
from optiloc.geometry import tangent_basis
from optiloc.imu import simulate_imu
from optiloc.track import PoseTracker, TrackSettings, TrackStatus, smooth
from optiloc.track.factors import bearing_errors
from optiloc.track.simulate import frame_bearings

SIGMA = math.radians(1.0)


@pytest.fixture(scope="module")
def walk():
    from optiloc.scene import _embedded

    return _embedded("walk")


@pytest.fixture(scope="module")
def walk_start(walk):
    """The walk's first 2 s (480 frames): 9-14 beacons in view, the receiver at rest, then walking."""
    return frame_bearings(walk, SIGMA, seed=1, frames=480)[:2]


def _errors(states, poses, start=0):
    """Position error [m], orientation error [rad] and position NEES of the states from frame ``start`` on."""
    truth = poses.positions_m[start:]
    position = np.array([np.linalg.norm(s.position_m - p) for s, p in zip(states, truth, strict=True)])
    turned = np.array([(s.rotation.inv() * poses.rotations[start + k]).magnitude() for k, s in enumerate(states)])
    nees = np.array([(s.position_m - p) @ np.linalg.solve(s.covariance[:3, :3], s.position_m - p)
                     for s, p in zip(states, truth, strict=True)])  # fmt: skip
    return position, turned, nees


def test_the_bearing_factor_jacobian_is_the_derivative_of_its_error():
    rng = np.random.default_rng(3)
    pose = gtsam.Pose3(gtsam.Rot3.RzRyRx(0.1, -0.2, 0.7), np.array([1.0, 2.0, 1.1]))
    beacons = np.column_stack([rng.uniform(0, 3, (5, 2)), np.full(5, 2.8)])
    e1, e2 = tangent_basis(rng.normal(size=(5, 3)) + np.array([0.0, 0.0, 3.0]))
    axes = np.stack([e1, e2], axis=1)
    errors, jacobian = bearing_errors(pose, beacons, axes, jacobian=True)
    assert jacobian is not None
    numeric = np.empty_like(jacobian)
    for k in range(6):
        step = np.zeros(6)
        step[k] = 1e-6
        numeric[:, k] = (bearing_errors(pose.retract(step), beacons, axes)[0]
                         - bearing_errors(pose.retract(-step), beacons, axes)[0]) / 2e-6  # fmt: skip
    np.testing.assert_allclose(jacobian, numeric, atol=1e-7)
    assert errors.shape == (10,)


def test_the_filter_beats_single_epoch_fixes_and_its_covariance_is_honest(walk, walk_start):
    from optiloc.solve import pose

    poses, bearings = walk_start
    tracker = PoseTracker(walk.beacons)
    states = [tracker.update(b) for b in bearings]
    assert states[0].status is TrackStatus.REINITIALISED
    assert tracker.counts[TrackStatus.TRACKING] == len(states) - 1
    position, turned, nees = _errors(states, poses)
    every_8th = zip(bearings[::8], poses.positions_m[::8], strict=True)
    single = [np.linalg.norm(pose(b, walk.beacons).position_m - p) for b, p in every_8th]
    assert position.mean() * 2 < np.mean(single)
    assert np.degrees(turned.mean()) < 1.0
    # NEES of a 3D position: mean 3 for an honest covariance; a 2x over- or under-statement fails
    assert 1.5 < nees.mean() < 6.0


def test_the_two_estimators_agree(walk, walk_start):
    bearings = walk_start[1]
    imu = simulate_imu(walk)
    ekf = PoseTracker(walk.beacons, imu=imu, imu_spec=walk.imu)
    graph = PoseTracker(walk.beacons, imu=imu, imu_spec=walk.imu, estimator="graph")
    first = [ekf.update(b) for b in bearings[:240]]
    second = [graph.update(b) for b in bearings[:240]]
    apart = [np.linalg.norm(a.position_m - b.position_m) for a, b in zip(first, second, strict=True)]
    assert np.median(apart) < 1e-3  # a millimetre: the same models, two solvers
    spread = [
        math.sqrt(np.trace(a.covariance[:3, :3]) / np.trace(b.covariance[:3, :3]))
        for a, b in zip(first, second, strict=True)
    ]
    assert 0.8 < np.median(spread) < 1.25
    with pytest.raises(InputError, match="estimator"):
        PoseTracker(walk.beacons, estimator="ukf")  # type: ignore[arg-type]


def test_an_imu_makes_the_track_finer_and_the_smoother_finer_still(walk, walk_start):
    poses, bearings = walk_start
    causal = PoseTracker(walk.beacons)
    without = [causal.update(b) for b in bearings]
    tracker = PoseTracker(walk.beacons, imu=simulate_imu(walk), imu_spec=walk.imu, keep_history=True)
    states = [tracker.update(b) for b in bearings]
    position, turned, nees = _errors(states, poses)
    assert position.mean() < 0.6 * _errors(without, poses)[0].mean()
    assert np.degrees(turned.mean()) < 0.5
    assert 1.5 < nees.mean() < 6.0
    smoothed = smooth(tracker, states)
    assert _errors(smoothed, poses)[0].mean() < 0.7 * position.mean()
    assert [s.status for s in smoothed] == [s.status for s in states]


def test_a_reflection_is_gated_out_and_counted(walk, walk_start):
    poses, bearings = walk_start
    tracker = PoseTracker(walk.beacons)
    wrong = Rotation.from_rotvec([0.0, 0.15, 0.0])  # a ghost 8.6 deg from its beacon, from frame 100 on
    states = []
    for k, b in enumerate(bearings):
        if k >= 100:
            directions = b.directions.copy()
            directions[0] = wrong.apply(directions[0])
            b = Bearings(b.ids, directions, b.sigma_rad, b.time_s)
        states.append(tracker.update(b))
    ghosts = [s.rejected_ids for s in states[100:]]
    assert sum(bearings[100 + k].ids[0] in rejected for k, rejected in enumerate(ghosts)) >= 0.99 * len(ghosts)
    assert tracker.rejected >= len(ghosts)
    assert _errors(states[100:], poses, 100)[0].mean() < 0.05


def test_an_outage_is_coasted_with_a_growing_covariance_and_the_track_recovers(walk, walk_start):
    poses, bearings = walk_start
    tracker = PoseTracker(walk.beacons)
    dark = range(200, 260)  # a quarter second with nothing in view
    states = [tracker.update(Bearings([], np.zeros((0, 3)), SIGMA, b.time_s) if k in dark else b)
              for k, b in enumerate(bearings)]  # fmt: skip
    assert all(states[k].status is TrackStatus.COASTING for k in dark)
    spread = [np.trace(states[k].covariance[:3, :3]) for k in dark]
    assert all(np.diff(spread) > 0)
    position = _errors(states, poses)[0]
    assert position[dark[-1]] < 3 * math.sqrt(spread[-1])
    assert position[300:].mean() < 0.03


def test_a_diverged_filter_restarts_from_a_single_epoch_pose(walk, walk_start):
    bearings = walk_start[1]
    tracker = PoseTracker(walk.beacons)
    states = [tracker.update(b) for b in bearings[:100]]
    # the receiver turns 29 deg between two frames: the next frames' bearings contradict the prediction
    moved = [Bearings(b.ids, Rotation.from_rotvec([0, 0, 0.5]).apply(b.directions.copy()), b.sigma_rad, b.time_s)
             for b in bearings[100:140]]  # fmt: skip
    after = [tracker.update(b) for b in moved]
    assert TrackStatus.REINITIALISED in {s.status for s in after[: tracker.settings.diverged_frames + 1]}
    assert tracker.counts[TrackStatus.REINITIALISED] == 2
    assert after[-1].status is TrackStatus.TRACKING
    assert states[-1].has_pose


def test_frames_before_the_first_fix_wait_and_bad_input_is_refused(walk):
    tracker = PoseTracker(walk.beacons)
    state = tracker.update(Bearings(["W01", "W02"], [[0, 0.1, 1], [0.1, 0, 1]], SIGMA, 0.0))
    assert state.status is TrackStatus.WAITING and not state.has_pose and np.isnan(state.position_m).all()
    with pytest.raises(InputError, match="does not follow"):
        tracker.update(Bearings(["W01"], [[0, 0, 1]], SIGMA, 0.0))
    with pytest.raises(InputError, match="gate_probability"):
        TrackSettings(gate_probability=0.0)
    with pytest.raises(InputError, match="accel_density"):
        TrackSettings(accel_density=math.inf)
    with pytest.raises(InputError, match="keep_history"):
        smooth(tracker, [state])


def test_a_systematic_floor_widens_the_covariance_without_losing_the_track(walk, walk_start):
    bearings = walk_start[1]
    reference = PoseTracker(walk.beacons)
    plain = [reference.update(b) for b in bearings[:40]][-1]
    # a floor large enough that its single-epoch sigma alone passes lost_sigma_m: still tracked
    settings = TrackSettings(systematic_sigma_rad=math.radians(4.0))
    tracker = PoseTracker(walk.beacons, settings, keep_history=True)
    states = [tracker.update(b) for b in bearings[:40]]
    assert tracker.counts[TrackStatus.REINITIALISED] == 1 and tracker.counts[TrackStatus.TRACKING] == 39
    assert np.trace(states[-1].covariance[:3, :3]) > 10 * np.trace(plain.covariance[:3, :3])
    smoothed = smooth(tracker, states)  # the smoother keeps the part no frame removes
    assert np.trace(smoothed[-1].covariance[:3, :3]) > 0.5 * np.trace(states[-1].covariance[:3, :3])


def test_bad_imu_samples_and_settings_are_refused(walk):
    from optiloc.imu import ImuSamples

    empty = ImuSamples(np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)))
    nan = ImuSamples(np.arange(3.0), np.full((3, 3), np.nan), np.zeros((3, 3)))
    backwards = ImuSamples(np.array([0.0, 2.0, 1.0]), np.zeros((3, 3)), np.zeros((3, 3)))
    for samples, words in ((empty, "two samples"), (nan, "NaN"), (backwards, "increase")):
        with pytest.raises(InputError, match=words):
            PoseTracker(walk.beacons, imu=samples)
    with pytest.raises(InputError, match="lag_s must be a number"):
        TrackSettings(lag_s="1")  # type: ignore[arg-type]


def test_with_an_imu_an_ambiguous_first_pose_is_resolved_by_gravity(walk, walk_start):
    poses, bearings = walk_start
    first = bearings[0]
    three = [0, 1, 3]  # this frame's beacons 0, 1 and 3: pose alone is ambiguous, its first choice 1.6 m off
    epoch = Bearings([first.ids[k] for k in three], first.directions[three], first.sigma_rad[three], first.time_s)
    assert PoseTracker(walk.beacons).update(epoch).status is TrackStatus.WAITING
    state = PoseTracker(walk.beacons, imu=simulate_imu(walk), imu_spec=walk.imu).update(epoch)
    assert state.status is TrackStatus.REINITIALISED
    assert np.linalg.norm(state.position_m - poses.positions_m[0]) < 0.5  # measured 0.25 m


def test_bearings_taken_after_the_frame_are_carried_to_its_time_exactly_for_constant_rates():
    from optiloc.track.motion import carried_to_frame

    rng = np.random.default_rng(5)
    rotation, position = Rotation.from_rotvec([0.1, -0.2, 0.9]), np.array([1.0, 2.0, 1.1])
    velocity, rate = np.array([1.2, -0.4, 0.1]), np.array([0.3, -0.5, 2.0])  # [m/s], body [rad/s]
    beacons = np.column_stack([rng.uniform(0, 4, (6, 2)), np.full(6, 2.8)])
    offsets = rng.uniform(0, 0.004, 6)
    later = [(rotation * Rotation.from_rotvec(rate * dt), position + velocity * dt) for dt in offsets]
    taken = np.array([turn.inv().apply(b - p) for (turn, p), b in zip(later, beacons, strict=True)])
    taken /= np.linalg.norm(taken, axis=1, keepdims=True)
    directions, aimed = carried_to_frame(taken, beacons, offsets, velocity, rate)
    expected = rotation.inv().apply(aimed - position)
    np.testing.assert_allclose(directions, expected / np.linalg.norm(expected, axis=1, keepdims=True), atol=1e-12)
    assert np.degrees(np.max(np.arccos(np.clip(np.sum(taken * directions, axis=1), -1, 1)))) > 0.1  # it moved them


def test_a_rolling_shutter_walk_tracks_as_finely_as_a_global_one_given_its_row_times(walk):
    rolling = replace(walk, sensor=walk.sensor.model_copy(update={"shutter": "rolling"}))
    poses, bearings, offsets = frame_bearings(rolling, SIGMA, seed=1, frames=1200)
    assert 0.003 < max(float(o.max()) for o in offsets if len(o)) <= 1080 / walk.camera.row_rate_hz
    imu = simulate_imu(rolling)
    many = np.array([len(b.ids) >= 4 for b in bearings])

    def mean_error(offsets_or_none):
        tracker = PoseTracker(rolling.beacons, imu=imu, imu_spec=rolling.imu)
        states = [tracker.update(b, o) for b, o in zip(bearings, offsets_or_none, strict=True)]
        return _errors(states, poses)[0][many].mean()

    held, carried = mean_error([None] * len(bearings)), mean_error(offsets)
    assert carried < 0.9 * held  # measured (seeds 1-3): 7.5-8.3 mm held, 6.1-6.8 mm carried, 0.80-0.84 of it
    with pytest.raises(InputError, match="time offsets"):
        PoseTracker(rolling.beacons).update(bearings[0], np.zeros(len(bearings[0].ids) + 1))
