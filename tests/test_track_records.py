"""The track file in its three forms, read back, and a track's scores."""

import json
import math

import numpy as np
import pytest

from optiloc.errors import FileFormatError, InputError
from optiloc.scene import _embedded
from optiloc.track import PoseTracker, TrackStatus
from optiloc.track.evaluate import score_track, track_of_states
from optiloc.track.records import TrackWriter, load_track, ros_message
from optiloc.track.simulate import frame_bearings
from optiloc.track.state import waiting


@pytest.fixture(scope="module")
def run():
    walk = _embedded("walk")
    poses, bearings, _ = frame_bearings(walk, math.radians(1.0), seed=4, frames=240)
    tracker = PoseTracker(walk.beacons)
    return poses, bearings, [waiting(-0.01), *(tracker.update(b) for b in bearings)]


def test_a_track_csv_reads_back_as_written(tmp_path, run):
    _, _, states = run
    path = tmp_path / "track.csv"
    with TrackWriter(path) as writer:
        for state in states:
            writer.write(state)
    track = load_track(path)
    assert len(track) == len(states) and track.status[0] == "waiting" and not track.has_pose[0]
    assert track.has_pose[1:].all()
    np.testing.assert_allclose(track.positions_m[1:], [s.position_m for s in states[1:]], rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(track.covariance[5], states[5].covariance[:6, :6], rtol=1e-7, atol=1e-15)
    turned = track.rotations() * states[7].rotation.inv()
    assert turned.magnitude()[6] < 1e-8
    assert track.used_ids[3] == states[3].used_ids
    # the filter's time per frame: measured, positive, and missing only for the waiting frame written by hand
    assert np.isnan(track.latencies_s[0]) and np.all(track.latencies_s[1:] > 0)
    np.testing.assert_allclose(track.latencies_s[1:], [s.latency_s for s in states[1:]], rtol=1e-6)
    # a file of an earlier version, without the latency column, still reads
    lines = path.read_text().splitlines()
    cut = lines[0].split(",").index("latency_ms")
    older = tmp_path / "older.csv"
    older.write_text("\n".join(",".join(line.split(",")[:cut]) for line in lines) + "\n")
    assert np.isnan(load_track(older).latencies_s).all() and len(load_track(older)) == len(states)


def test_json_and_ros_lines(tmp_path, run):
    _, _, states = run
    for form in ("json", "ros"):
        path = tmp_path / f"track.{form}"
        with TrackWriter(path, form) as writer:
            for state in states:
                writer.write(state)
        lines = [json.loads(line) for line in path.read_text().splitlines()]
        assert len(lines) == len(states) - (form == "ros")  # ROS has no message for a frame with no pose
    message = ros_message(states[100], "map")
    assert message["header"]["stamp"]["sec"] == 0
    assert message["header"]["stamp"]["nanosec"] == round(states[100].time_s * 1e9)
    assert message["pose"]["covariance"][0] == pytest.approx(states[100].covariance[0, 0])
    with pytest.raises(InputError, match="no pose"):
        ros_message(states[0])
    with pytest.raises(InputError, match="--format"):
        TrackWriter(tmp_path / "x", "xml")


def test_bad_track_files_are_refused(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("t_s,status\n0,tracking\n")
    with pytest.raises(FileFormatError, match="missing column"):
        load_track(path)


def test_scores_of_a_consistent_track(run):
    poses, bearings, states = run
    track = track_of_states(states[1:])
    scores = score_track(track, poses.positions_m, poses.rotations, np.array([len(b.ids) for b in bearings]))
    assert scores.frames == 240 and scores.statuses == {"reinitialised": 1, "tracking": 239}
    assert scores.position.mean_m < 0.05 and scores.outage.count == 0
    assert 0.8 < scores.inside_band_position <= 1.0
    assert 1.0 < scores.nees_position < 6.0
    assert 0 < scores.latency_ms["median"] <= scores.latency_ms["max"]
    turns = scores.orientation_errors_deg
    assert len(turns) == 240 and scores.orientation_deg["max"] == turns.max()
    # a track whose covariance is 100 times too small fails the band
    shrunk = track_of_states(states[1:])
    object.__setattr__(shrunk, "covariance", shrunk.covariance / 100)
    assert score_track(shrunk, poses.positions_m, poses.rotations, np.full(240, 9)).inside_band_position < 0.5
    assert states[1].status is TrackStatus.REINITIALISED


def test_broken_track_rows_are_refused(tmp_path, run):
    _, _, states = run
    path = tmp_path / "track.csv"
    with TrackWriter(path) as writer:
        for state in states[:5]:
            writer.write(state)
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    for column, value, words in (("qw", "0", "unit quaternion"), ("c00", "0", "positive-definite"),
                                 ("t_s", "nan", "finite")):  # fmt: skip
        cells = lines[3].split(",")
        cells[header.index(column)] = value
        if column in ("qw",):
            for name in ("qx", "qy", "qz"):
                cells[header.index(name)] = "0"
        if column == "c00":
            for name in [f"c{i}{j}" for i in range(6) for j in range(6)]:
                cells[header.index(name)] = "0"
        broken = tmp_path / f"broken_{column}.csv"
        broken.write_text("\n".join([*lines[:3], ",".join(cells), *lines[4:]]) + "\n")
        with pytest.raises(FileFormatError, match=words):
            load_track(broken)


def test_a_ros_stamp_never_holds_a_whole_second_of_nanoseconds(run):
    from dataclasses import replace

    state = replace(run[2][5], time_s=1.9999999999)
    assert ros_message(state)["header"]["stamp"] == {"sec": 2, "nanosec": 0}
