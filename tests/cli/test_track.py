"""``optiloc track``: a pose at every frame of a rendered walk, with and without its IMU, scored by evaluate."""

import json

import pytest

from tests.cli._helpers import run, run_json


@pytest.fixture(scope="module")
def walk_clip(tmp_path_factory):
    """The walk's first 1.5 s (360 frames at 240 fps), its truth and its IMU."""
    folder = tmp_path_factory.mktemp("walk")
    clip, truth, imu = folder / "walk.mp4", folder / "truth.csv", folder / "imu.csv"
    from optiloc.cli import main

    with pytest.raises(SystemExit) as stop:  # the command always exits: 0 when done
        main(["render", "walk", "-o", str(clip), "--codec", "h264", "--duration-s", "1.5", "--truth", str(truth),
              "--imu", str(imu), "--json"])  # fmt: skip
    assert stop.value.code == 0
    return clip, truth, imu


def test_a_track_at_every_frame_and_its_scores(capsys, tmp_path, walk_clip):
    clip, truth, imu = walk_clip
    track = tmp_path / "track.csv"
    # the walk's camera is ideal: its systematic error (centroiding) is about 0.01 deg, not a calibration's 0.05
    summary = run_json(capsys, "track", str(clip), "--scene", "walk", "--sigma-deg", "0.01", "-o", str(track))
    assert summary["frames"] == 360 and summary["statuses"]["tracking"] >= 355  # a first pose may wait a frame
    assert 0 < summary["latency_ms"]["median"] <= summary["latency_ms"]["p95"]
    scores = run_json(capsys, "evaluate", str(track), str(truth), "--plot", str(tmp_path / "track.png"))
    assert scores["frames"] == 360 and scores["position"]["mean_m"] < 0.01
    assert scores["orientation_deg"]["mean"] < 0.5
    assert 0.5 < scores["nees"]["position_mean"] < 6
    assert (tmp_path / "track.png").stat().st_size > 10_000
    assert 0 < scores["latency_ms"]["median"] <= scores["latency_ms"]["p95"] <= scores["latency_ms"]["max"]
    fused = tmp_path / "fused.csv"
    run_json(capsys, "track", str(clip), "--scene", "walk", "--sigma-deg", "0.01", "--imu", str(imu), "-o", str(fused))
    with_imu = run_json(capsys, "evaluate", str(fused), str(truth))
    assert with_imu["position"]["mean_m"] < scores["position"]["mean_m"]
    assert with_imu["nees"]["position_inside_95_band"] > 0.7  # measured 0.80 (an honest covariance: 0.95)
    # the calibration floor of the default, 0.05 deg, is systematic: the stated covariance covers it, so is larger
    run_json(capsys, "track", str(clip), "--scene", "walk", "--imu", str(imu), "-o", str(fused))
    assert run_json(capsys, "evaluate", str(fused), str(truth))["nees"]["position_mean"] < 1.0
    code, out, _ = run(capsys, "evaluate", str(fused), str(truth))
    assert code == 0 and "NEES" in out and "orientation error" in out


def test_smoothed_and_ros_forms(capsys, tmp_path, walk_clip):
    clip, _, imu = walk_clip
    ros = tmp_path / "poses.jsonl"
    summary = run_json(capsys, "track", str(clip), "--scene", "walk", "--imu", str(imu), "--smooth", "--format", "ros",
                       "--frame-id", "room", "-o", str(ros))  # fmt: skip
    assert summary["smoothed"] is True
    messages = [json.loads(line) for line in ros.read_text().splitlines()]
    assert len(messages) == 360
    first = messages[0]
    assert first["header"]["frame_id"] == "room" and set(first["header"]["stamp"]) == {"sec", "nanosec"}
    assert len(first["pose"]["covariance"]) == 36 and set(first["pose"]["pose"]["orientation"]) == {"x", "y", "z", "w"}
    lines = tmp_path / "track.json"
    run_json(capsys, "track", str(clip), "--scene", "walk", "--format", "json", "-o", str(lines))
    record = json.loads(lines.read_text().splitlines()[10])
    assert record["status"] == "tracking" and len(record["covariance"]) == 36 and len(record["quaternion_xyzw"]) == 4


def test_track_refuses_what_it_cannot_use(capsys, tmp_path, walk_clip):
    clip, _, imu = walk_clip
    for args, words in (
        (["--format", "xml"], "--format"),
        (["--estimator", "ukf"], "estimator"),
        (["--imu-offset-s", "nan"], "--imu-offset-s"),
        (["--gate", "2"], "--gate"),
        (["--accel-density", "-1"], "--accel-density"),
    ):
        code, _, err = run(capsys, "track", str(clip), "--scene", "walk", *args)
        assert code == 2 and words in err and len(err.strip().splitlines()) == 1, err
    degrees = tmp_path / "deg.csv"
    rows = imu.read_text().splitlines()
    header, body = rows[0], [r.split(",") for r in rows[1:]]
    degrees.write_text(header + "\n" + "\n".join(",".join([r[0], *(str(float(v) * 57.3) for v in r[1:4]), *r[4:]])
                                                  for r in body) + "\n")  # fmt: skip
    code, _, err = run(capsys, "track", str(clip), "--scene", "walk", "--imu", str(degrees))
    assert code == 2 and ("degrees per second" in err or "rad/s" in err), err
    code, _, err = run(capsys, "track", str(clip), "--scene", "phone-photo")
    assert code == 2 and "locate-image" in err


def test_a_rolling_shutter_walk_is_tracked_at_its_rows_times(capsys, tmp_path):
    scene = tmp_path / "rolling.yaml"
    scene.write_text("extends: walk\nname: walk-rolling\ndescription: The walk, rolling.\nsensor: {shutter: rolling}\n")
    clip, truth, imu = tmp_path / "walk.mp4", tmp_path / "truth.csv", tmp_path / "imu.csv"
    # 1.25 s of walking: its 4.2 ms readout skews the spots by up to 6 mm and 0.5 deg of turn
    run_json(capsys, "render", str(scene), "-o", str(clip), "--codec", "h264", "--start-s", "1.5",
             "--duration-s", "1.25", "--truth", str(truth), "--imu", str(imu))  # fmt: skip
    scores = {}
    for shutter in ("global", "rolling"):
        track = tmp_path / f"{shutter}.csv"
        run_json(capsys, "track", str(clip), "--scene", str(scene), "--imu", str(imu), "--sigma-deg", "0.01",
                 "--shutter", shutter, "-o", str(track))  # fmt: skip
        scores[shutter] = run_json(capsys, "evaluate", str(track), str(truth))
    held, carried = scores["global"], scores["rolling"]
    # measured: 4.4 mm and NEES 42 (9 % inside its band) held; 1.0 mm and NEES 1.8 (85 %) carried to the frame
    assert carried["position"]["mean_m"] < 0.5 * held["position"]["mean_m"]
    assert carried["nees"]["position_inside_95_band"] > 0.7 > 0.3 > held["nees"]["position_inside_95_band"]
    code, _, error = run(capsys, "track", str(clip), "--scene", str(scene), "--shutter", "sideways")
    assert code == 2 and "--shutter" in error
