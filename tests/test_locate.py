import math

import cv2
import numpy as np
import pytest

from optiloc.beacons import BeaconMap
from optiloc.errors import InputError
from optiloc.evaluate import error_stats, evaluate_fixes
from optiloc.locate import locate_image, locate_video
from optiloc.records import FixesWriter, TruthWriter, load_fixes, load_truth
from optiloc.render import Renderer
from optiloc.scene import load_scene
from optiloc.video import VideoError, VideoWriter
from tests.scenes import MOVING, STATIC, small_scene


def _film(scene, folder, name="clip.mkv", codec="ffv1", crf=12):
    renderer = Renderer(scene)
    camera = scene.true_camera
    clip, truth = folder / name, folder / f"{name}.truth.csv"
    with (
        VideoWriter(
            clip,
            scene.fps,
            camera.width_px,
            camera.height_px,
            colour=scene.sensor.colour,
            bit_depth=scene.sensor.bit_depth,
            codec=codec,
            crf=crf,
        ) as writer,
        TruthWriter(truth, scene.beacons.ids) as truth_writer,
    ):
        for frame in renderer.frames():
            writer.write(frame.image)
            truth_writer.write(frame.truth)
    return clip, truth


def _locate(scene, clip, folder, method_name="aoa", **options):
    fixes = folder / f"fixes_{method_name}.csv"
    orientation = lambda t: scene.trajectory.poses(t).rotations[0]  # noqa: E731
    with FixesWriter(fixes) as writer:
        for located in locate_video(
            clip, scene.beacons, scene.camera, scene.temporal_plan, method_name=method_name, hop_s=scene.hop_s,
            orientation=orientation, **options,
        ):  # fmt: skip
            writer.write(located)
    return load_fixes(fixes)


@pytest.fixture(scope="module")
def filmed(tmp_path_factory):
    folder = tmp_path_factory.mktemp("filmed")
    scene = small_scene(trajectory=[*STATIC, *MOVING])
    clip, truth = _film(scene, folder)
    return scene, clip, load_truth(truth), folder


@pytest.mark.parametrize("method_name", ["aoa", "pose"])
def test_an_ideal_camera_positions_to_millimetres(filmed, method_name):
    """Issue 5: every beacon in view identified in every window; mean 3D error <= 3 mm, with the
    orientation known and without."""
    scene, clip, truth, folder = filmed
    result = evaluate_fixes(_locate(scene, clip, folder, method_name), truth)
    assert result.windows["static"] == 4 and result.windows["moving"] >= 5
    assert result.identified == result.in_view > 30
    assert result.windows_all_identified == result.scored_windows
    assert result.static.count == 4 and result.static.mean_m < 3e-3
    assert result.moving.count == result.windows["moving"] and result.moving.mean_m < 3e-3  # a fix every window


def test_a_located_run_is_reported_against_its_truth(filmed, capsys, tmp_path):
    from tests.cli._helpers import run_json

    scene, clip, _, folder = filmed
    _locate(scene, clip, tmp_path, "aoa")
    (truth_file,) = folder.glob("*.truth.csv")
    document = run_json(capsys, "report", str(tmp_path / "fixes_aoa.csv"), "--truth", str(truth_file), "-o",
                        str(tmp_path / "run.html"))  # fmt: skip
    assert document["kind"] == "run" and document["static"]["count"] == 4
    html = (tmp_path / "run.html").read_text()
    assert html.count("data:image/png;base64,") == 1 and "fixes scored" in html
    assert html.count("<tr>") == 4 + 1 + 3  # the inputs, the header, static, moving and all


def test_an_imperfect_camera_errs_like_its_bearings(tmp_path):
    """A calibration error of about 1 deg: centimetre errors, of the size the stated 1 deg predicts."""
    scene = small_scene(
        trajectory=STATIC, calibration_error={"k_scale": 1.015, "principal_point_offset_px": [2.33, -1.67]}
    )
    assert math.degrees(scene.calibration_error_rad()) == pytest.approx(0.94, abs=0.1)
    clip, truth = _film(scene, tmp_path)
    result = evaluate_fixes(_locate(scene, clip, tmp_path, sigma_floor_deg=1.0), load_truth(truth))
    assert result.static.count == 4
    assert 3e-3 < result.static.mean_m < 5e-2
    # measured 1.477 (mean 23.1 mm, predicted RMS 15.6 mm; the noise is seeded, so this is deterministic);
    # +-20% leaves room for numerical changes in the solvers, not for a wrong stated sigma
    assert result.static.mean_m / result.static.predicted_m == pytest.approx(1.48, rel=0.2)


def test_a_beacon_missing_from_the_map_is_counted_not_used(filmed):
    scene, clip, _, _ = filmed
    named = [b for b in scene.beacons.ids if b != "B5"]
    partial = scene.beacons.subset(named)
    windows = list(locate_video(clip, partial, scene.camera, scene.temporal_plan, hop_s=scene.hop_s))
    static = [w for w in windows if w.fix.ok][:2]
    assert all("B5" not in w.fix.used_ids and w.unidentified >= 1 for w in static)


def test_bad_inputs_are_refused_clearly(filmed, tmp_path):
    scene, clip, _, _ = filmed
    wrong = scene.camera.with_changes(width_px=320, height_px=180)
    with pytest.raises(InputError, match="the video is 640x360 pixels but the camera is 320x180"):
        next(locate_video(clip, scene.beacons, wrong, scene.temporal_plan))
    other_rate = small_scene(fps=120).temporal_plan
    with pytest.raises(InputError, match="runs at 240 fps but the plan was made for 120 fps"):
        next(locate_video(clip, scene.beacons, scene.camera, other_rate))
    data = clip.read_bytes()
    cut = tmp_path / "cut.mkv"
    cut.write_bytes(data[: len(data) * 2 // 3])
    done: list[object] = []
    stream = locate_video(cut, scene.beacons, scene.camera, scene.temporal_plan, hop_s=scene.hop_s)
    with pytest.raises(VideoError, match="truncated"):
        done.extend(stream)
    assert len(done) >= 4  # the windows before the cut were delivered
    dark = small_scene(trajectory=STATIC[:1], led={"flux_e_per_s": 1.0})
    dark_clip, _ = _film(dark, tmp_path, "dark.mkv")
    windows = list(locate_video(dark_clip, dark.beacons, dark.camera, dark.temporal_plan, hop_s=dark.hop_s))
    assert windows and all(w.spots == 0 and not w.fix.status.has_position for w in windows)


def test_a_rolling_shutter_photo_gives_ids_and_pose(tmp_path):
    scene = load_scene("rolling-photo")
    frame = Renderer(scene).frame(0)
    photo = tmp_path / "photo.png"
    with VideoWriter(photo, scene.fps, 1920, 1080) as writer:
        writer.write(frame.image)
    located = locate_image(photo, scene.beacons, scene.camera, frequency_tolerance=scene.frequency_tolerance)
    visible = {b for b, seen in zip(scene.beacons.ids, frame.truth.visible, strict=True) if seen}
    assert set(located.identified) == visible and len(visible) >= 6
    assert located.fix.ok
    assert np.linalg.norm(located.fix.position_m - frame.truth.position_m) < 3e-3
    assert located.fix.orientation is not None
    turn = located.fix.orientation * frame.truth.rotation.inv()
    assert turn.magnitude() < math.radians(0.1)
    several = BeaconMap(
        scene.beacons.ids, scene.beacons.positions, {b: {"luma": [100.0, 200.0]} for b in scene.beacons.ids}
    )
    with pytest.raises(InputError, match="one frequency per beacon"):
        locate_image(photo, several, scene.camera)


def test_a_downscaled_photo_gets_the_camera_scaled_with_a_note(tmp_path):
    scene = load_scene("rolling-photo")
    frame = Renderer(scene).frame(0)
    half = cv2.resize(frame.image, (960, 540), interpolation=cv2.INTER_AREA)  # a phone's downscaled output
    photo = tmp_path / "half.png"
    with VideoWriter(photo, scene.fps, 960, 540) as writer:
        writer.write(half)
    located = locate_image(photo, scene.beacons, scene.camera, frequency_tolerance=0.0)
    assert "camera scaled to the photo's 960x540 pixels" in located.note
    visible = {b for b, seen in zip(scene.beacons.ids, frame.truth.visible, strict=True) if seen}
    # half the rows: the highest identifier's stripes may no longer be resolved; none is misnamed
    assert set(located.identified) <= visible and len(located.identified) >= len(visible) - 1 and located.fix.ok
    assert np.linalg.norm(located.fix.position_m - frame.truth.position_m) < 2e-3
    # the scaled camera maps a direction where the full one does, in the scaled pixel grid
    directions = np.array([[0.2, -0.1, 1.0], [-0.4, 0.3, 1.0]])
    full, scaled = scene.camera, scene.camera.scaled_to(960, 540)
    np.testing.assert_allclose(scaled.project(directions).pixels, (full.project(directions).pixels + 0.5) / 2 - 0.5)
    assert full.row_rate_hz is not None and scaled.row_rate_hz == pytest.approx(full.row_rate_hz / 2)
    for width, height in ((1280, 720), (960, 600)):  # 2/3, and another aspect ratio
        with pytest.raises(InputError, match="whole factor"):
            full.scaled_to(width, height)


def test_error_statistics_by_hand():
    stats = error_stats(np.array([[3e-3, 4e-3, 0.0], [0.0, 0.0, -1e-3], [0.0, 2e-3, 0.0]]))
    assert stats.count == 3
    assert stats.mean_m == pytest.approx((5e-3 + 1e-3 + 2e-3) / 3)
    assert stats.median_m == pytest.approx(2e-3) and stats.max_m == pytest.approx(5e-3)
    assert stats.mean_axis_m == pytest.approx((1e-3, 2e-3, -1e-3 / 3))
    assert math.isnan(error_stats(np.empty((0, 3))).mean_m)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("changes", "codec", "share"),
    [
        ({"sensor": {"colour": "rgb"}, "identification": {"colours": 3}}, "ffv1", 0.95),
        (  # a Bayer sensor's crosstalk between the colours
            {"sensor": {"colour": "rgb", "crosstalk": [[1, 0.1, 0.02], [0.1, 1, 0.1], [0.02, 0.1, 1]]},
             "identification": {"colours": 3}},
            "ffv1", 0.95,
        ),
        (  # through 4:2:0 H.264 the colours survive on bright spots only
            {"sensor": {"colour": "rgb"}, "identification": {"colours": 3}, "led": {"flux_e_per_s": 4.2e7}},
            "h264", 0.9,
        ),
        ({"sensor": {"bit_depth": 12, "gain_dn_per_e": 0.6}}, "ffv1", 1.0),
        # square waves: odd harmonics kept off the others' bins (a faint spot in its low phase at both
        # searches of a window's first frames misses that window)
        ({"identification": {"waveform": "square"}}, "ffv1", 0.95),
    ],
)  # fmt: skip
def test_colour_codes_and_deep_pixels(tmp_path, changes, codec, share):
    scene = small_scene(trajectory=STATIC, **changes)
    clip, truth = _film(scene, tmp_path, "clip.mkv" if codec == "ffv1" else "clip.mp4", codec, crf=4)
    result = evaluate_fixes(_locate(scene, clip, tmp_path), load_truth(truth))
    assert result.identified >= share * result.in_view
    assert result.static.count == 4 and result.static.mean_m < 3e-3


def test_a_fix_at_every_frame_with_the_ids_of_its_window(tmp_path):
    """``rate="frame"``: one fix per frame, each frame's centroids with the ids their window decoded."""
    scene = small_scene(trajectory=STATIC)
    clip, truth_path = _film(scene, tmp_path)
    plan = scene.temporal_plan
    windows = list(locate_video(clip, scene.beacons, scene.camera, plan, hop_s=scene.hop_s))
    frames = list(locate_video(clip, scene.beacons, scene.camera, plan, hop_s=scene.hop_s, rate="frame"))
    assert len(frames) == scene.frame_count and [f.fix.time_s for f in frames] == pytest.approx(
        [k / scene.fps for k in range(scene.frame_count)]
    )
    truth = load_truth(truth_path)
    hop = round(scene.hop_s * scene.fps)
    for k, located in enumerate(frames):
        window = windows[min(k // hop, len(windows) - 1)]
        assert set(located.identified) <= set(window.identified)  # its window's ids, where its spots are lit
        if located.fix.ok:
            error = np.linalg.norm(located.fix.position_m - truth.positions_m[k])
            assert error < 5e-3
    assert sum(f.fix.ok for f in frames) >= 0.6 * len(frames)
    with pytest.raises(InputError, match="rate"):
        next(locate_video(clip, scene.beacons, scene.camera, plan, rate="sometimes"))
