import math

import numpy as np
import pytest

from optiloc.beacons import save_beacons
from tests.cli._helpers import run, run_json


def test_scene_commands(capsys, tmp_path):
    code, _, _ = run(capsys, "scene", "default", "-o", str(tmp_path / "scene.yaml"))
    assert code == 0 and (tmp_path / "scene.yaml").read_text().startswith("# optiloc's default scene")
    shown = run_json(capsys, "scene", "show", str(tmp_path / "scene.yaml"))
    assert shown["frames"] == 2760 and len(shown["beacons"]) == 9 and shown["bearing_error_rms_deg"] < 1e-6
    assert shown["plan"]["frequencies"] == [66.0, 74.0, 82.0, 90.0, 98.0]
    code, _, err = run(capsys, "scene", "show", str(tmp_path / "missing.yaml"))
    assert code == 2 and "no such file" in err


def test_a_video_piped_in_gives_fixes_streamed_out_as_json_lines(capsys, tmp_path):
    """``ffmpeg ... | optiloc locate - -o -``: a stream read once from standard input, one JSON object per
    fix on standard output, the same fixes as from the file."""
    import json
    import subprocess
    import sys

    clip = tmp_path / "clip.mkv"
    run_json(capsys, "render", "default", "-o", str(clip), "--codec", "h264", "--duration-s", "0.75")
    from_file = run_json(capsys, "locate", str(clip), "--scene", "default")["fixes"]

    def piped(*arguments: str) -> subprocess.CompletedProcess[str]:
        with clip.open("rb") as stdin:
            return subprocess.run([sys.executable, "-c", "from optiloc.cli import main; main()", "locate", "-",
                                   *arguments], stdin=stdin, capture_output=True, text=True, timeout=300)  # fmt: skip

    done = piped("--scene", "default", "-o", "-")
    assert done.returncode == 0, done.stderr
    streamed = [json.loads(line) for line in done.stdout.splitlines()]
    assert [row["status"] for row in streamed] == ["ok", "ok"] and "2 fixes streamed" in done.stderr
    assert [row["x_m"] for row in streamed] == pytest.approx([row["x_m"] for row in from_file], abs=1e-9)
    as_csv = piped("--scene", "default", "-o", "-", "--stream-format", "csv")
    assert as_csv.returncode == 0, as_csv.stderr
    lines = as_csv.stdout.splitlines()
    assert lines[0].startswith("t_s,") and len(lines) == 3  # the fixes CSV's header and a row per fix
    refused = piped("--beacons", str(tmp_path / "missing.yaml"))
    assert refused.returncode == 2 and len(refused.stderr.strip().splitlines()) == 1
    code, _, err = run(capsys, "locate", str(clip), "--scene", "default", "-o", "-", "--json")
    assert code == 2 and "JSON lines" in err


def test_render_locate_evaluate(capsys, tmp_path):
    """The end-to-end commands on the first static position of the default scene (1.5 s of it)."""
    clip, truth, fixes = tmp_path / "clip.mp4", tmp_path / "truth.csv", tmp_path / "fixes.csv"
    rendered = run_json(
        capsys, "render", "default", "-o", str(clip), "--codec", "h264", "--duration-s", "0.75", "--truth", str(truth)
    )
    assert rendered["frames"] == 180 and clip.stat().st_size > 0
    located = run_json(capsys, "locate", str(clip), "--scene", "default", "-o", str(fixes))
    assert located["statuses"] == {"ok": 2} and len(fixes.read_text().splitlines()) == 3
    scored = run_json(capsys, "evaluate", str(fixes), str(truth), "--plot", str(tmp_path / "evaluation.png"))
    assert scored["static"]["count"] == 2 and scored["static"]["mean_m"] < 3e-3
    assert scored["identification"]["rate"] == 1.0 and (tmp_path / "evaluation.png").stat().st_size > 0
    code, out, _ = run(capsys, "evaluate", str(fixes), str(truth))
    assert code == 0 and "static positions" in out
    strict = run_json(capsys, "locate", str(clip), "--scene", "default", "--alert-limit", "1e-6")
    assert strict["statuses"] == {"unavailable": 2}
    assert all(0.0 < row["protection_m"] < 0.1 for row in strict["fixes"])
    code, _, err = run(capsys, "locate", str(clip), "--scene", "default", "--alert-limit", "0")
    assert code == 2 and "alert limit must be a positive length" in err
    free = run_json(capsys, "locate", str(clip), "--scene", "default", "--method", "pose")
    assert [row["status"] for row in free["fixes"]] == ["ok", "ok"]
    assert all(not math.isnan(row["qw"]) for row in free["fixes"])
    code, _, err = run(capsys, "locate", str(clip), "--scene", "default", "--method", "pose", "--orientation", "level")
    assert code == 2 and "estimates the orientation" in err
    code, _, err = run(capsys, "locate", str(clip))
    assert code == 2 and "--scene" in err


@pytest.mark.slow
def test_locate_with_a_beacon_map_and_a_camera(capsys, tmp_path):
    from optiloc.camera import save_camera
    from optiloc.scene import default_scene

    scene = default_scene()
    save_beacons(scene.beacons, tmp_path / "coded.yaml")
    save_camera(scene.camera, tmp_path / "camera.yaml")
    save_camera(scene.camera.with_changes(width_px=1280), tmp_path / "other.yaml")
    clip = tmp_path / "clip.mkv"
    run_json(capsys, "render", "default", "-o", str(clip), "--duration-s", "0.5")
    coded, camera = str(tmp_path / "coded.yaml"), str(tmp_path / "camera.yaml")
    located = run_json(capsys, "locate", str(clip), "--beacons", coded, "--camera", camera)
    assert [row["status"] for row in located["fixes"]] == ["ok"]
    code, _, err = run(capsys, "locate", str(clip), "--beacons", coded, "--camera", str(tmp_path / "other.yaml"))
    assert code == 2 and "1920x1080 pixels but the camera is 1280x1080" in err
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(b"not a video at all" * 100)
    code, out, err = run(capsys, "locate", str(junk), "--scene", "default")
    assert code == 2 and err.count("\n") == 1 and "cannot open the video" in err and out == ""


def test_locate_image_on_a_rendered_photo(capsys, tmp_path):
    photo = tmp_path / "photo.png"
    run_json(capsys, "render", "rolling-photo", "-o", str(photo))
    result = run_json(capsys, "locate-image", str(photo), "--scene", "rolling-photo")
    assert result["status"] == "ok" and result["identified"] >= 6
    assert result["rotation_deg"] == pytest.approx([4.0, -3.0, 25.0], abs=0.1)
    assert [result["x_m"], result["y_m"], result["z_m"]] == pytest.approx([0.45, 0.55, 0.15], abs=3e-3)
    code, _, err = run(capsys, "locate-image", str(photo), "--scene", "rolling-photo", "--method", "aoa")
    assert code == 2 and "orientation-free" in err


@pytest.mark.parametrize("output", ["clip.mkv", "clip.mp4", "frames"])
def test_a_clip_rendered_from_a_later_start_keeps_its_times(capsys, tmp_path, output):
    """``render --start-s``: the frames carry the scene's times, so fixes meet their truth."""
    from tests.scenes import STATIC, small_scene_file

    scene = str(small_scene_file(tmp_path, STATIC))
    clip, truth, fixes = tmp_path / output, tmp_path / "truth.csv", tmp_path / "fixes.csv"
    codec = ["--codec", "h264"] if output.endswith(".mp4") else []
    rendered = run_json(
        capsys, "render", scene, "-o", str(clip), *codec, "--start-s", "0.75", "--duration-s", "0.75",
        "--truth", str(truth),
    )  # fmt: skip
    assert rendered["frames"] == 180
    located = run_json(capsys, "locate", str(clip), "--scene", scene, "-o", str(fixes))
    assert located["statuses"] == {"ok": 2}
    assert [row["t_s"] for row in located["fixes"]] == pytest.approx([1.0, 1.25], abs=0.01)
    scored = run_json(capsys, "evaluate", str(fixes), str(truth))
    assert scored["static"]["count"] == 2 and scored["static"]["mean_m"] < 3e-3


def test_locate_refuses_what_it_cannot_use(capsys, tmp_path):
    from tests.scenes import STATIC, small_scene_file

    scene = str(small_scene_file(tmp_path, STATIC[:1]))
    clip = tmp_path / "clip.mkv"
    run_json(capsys, "render", scene, "-o", str(clip), "--duration-s", "0.5")
    for args, message in [
        (["--scene", "rolling-photo"], "use optiloc locate-image"),
        (["--scene", scene, "--hop-s", "0"], "hop"),
        (["--scene", scene, "--crosstalk", "1,0,0,1"], "luma"),
    ]:
        code, _, err = run(capsys, "locate", str(clip), *args)
        assert code == 2 and message in err and err.count("\n") == 1, (args, err)


def test_colour_codes_with_the_sensors_crosstalk(capsys, tmp_path):
    from tests.scenes import STATIC, small_scene_file

    mixing = [[1.0, 0.15, 0.03], [0.15, 1.0, 0.15], [0.03, 0.15, 1.0]]
    scene = str(small_scene_file(
        tmp_path, STATIC[:1], sensor={"colour": "rgb", "crosstalk": mixing}, identification={"colours": 3}
    ))  # fmt: skip
    clip = tmp_path / "clip.mkv"
    run_json(capsys, "render", scene, "-o", str(clip), "--duration-s", "0.75")
    from_scene = run_json(capsys, "locate", str(clip), "--scene", scene)
    given = ",".join(str(value) for row in mixing for value in row)
    from_option = run_json(capsys, "locate", str(clip), "--scene", scene, "--crosstalk", given)
    assert from_scene["fixes"] == from_option["fixes"]  # the scene's mixing is the default
    assert all(row["status"] == "ok" for row in from_scene["fixes"])
    code, _, err = run(capsys, "locate", str(clip), "--scene", scene, "--crosstalk", "1,0,0,1")
    assert code == 2 and "--crosstalk" in err and "9" in err


def test_damaged_frames_are_flagged_not_hidden(capsys, tmp_path):
    from tests.scenes import STATIC, small_scene_file

    scene = str(small_scene_file(tmp_path, STATIC[:1]))
    clip, damaged = tmp_path / "clip.mkv", tmp_path / "damaged.mkv"
    run_json(capsys, "render", scene, "-o", str(clip))
    data = bytearray(clip.read_bytes())
    middle = len(data) // 2
    data[middle : middle + 2000] = np.random.default_rng(0).integers(0, 256, 2000, dtype=np.uint8).tobytes()
    damaged.write_bytes(bytes(data))
    code, _, err = run(capsys, "locate", str(damaged), "--scene", scene)
    assert code == 0 and "decoder reported damaged" in err
    located = run_json(capsys, "locate", str(damaged), "--scene", scene)
    notes = [row["note"] for row in located["fixes"]]
    assert any("damaged frame" in note for note in notes)
    clean = run_json(capsys, "locate", str(clip), "--scene", scene)
    assert not any("damaged" in row["note"] for row in clean["fixes"])


def test_a_stream_url_a_camera_device_and_a_camera_index(capsys, tmp_path):
    """A stream URL FFmpeg opens gives the file's fixes; a missing device or camera index: one clear line."""
    import functools
    import http.server
    import threading

    from tests.scenes import STATIC, small_scene_file

    scene = str(small_scene_file(tmp_path, STATIC))
    clip = tmp_path / "clip.mkv"
    run_json(capsys, "render", scene, "-o", str(clip), "--duration-s", "0.75")
    from_file = run_json(capsys, "locate", str(clip), "--scene", scene)["fixes"]
    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(tmp_path))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        url = f"http://127.0.0.1:{server.server_address[1]}/clip.mkv"
        from_url = run_json(capsys, "locate", url, "--scene", scene)
    finally:
        server.shutdown()
        server.server_close()
    assert from_url["video"] == url and from_url["dropped_frames"] == 0
    assert [f["x_m"] for f in from_url["fixes"]] == pytest.approx([f["x_m"] for f in from_file], abs=1e-12)
    for source, message in (("/dev/video97", "no such camera device"), ("97", "no camera at index 97")):
        code, _, err = run(capsys, "locate", source, "--scene", scene)
        assert code == 2 and message in err and err.count("\n") == 1, err


def test_frames_dropped_from_a_stream_are_counted_and_reported(capsys, tmp_path):
    """A stream whose timestamps skip frames: the windows across the gap say how many are missing, and
    the run reports the count (never a fix over mis-timed frames)."""
    from fractions import Fraction

    import av

    from optiloc.render import Renderer
    from tests.scenes import STATIC, small_scene, small_scene_file

    scene_file = str(small_scene_file(tmp_path, STATIC))
    scene = small_scene(trajectory=STATIC)
    renderer = Renderer(scene)
    clip = tmp_path / "gappy.mkv"
    with av.open(str(clip), "w") as container:
        stream = container.add_stream("ffv1", rate=Fraction(240))
        stream.width, stream.height, stream.pix_fmt = 640, 360, "gray"
        stream.time_base = Fraction(1, 240)
        for k in [*range(0, 100), *range(105, 240)]:  # frames 100-104 never arrive
            frame = av.VideoFrame.from_ndarray(np.asarray(renderer.frame(k).image, dtype=np.uint8), format="gray")
            frame.pts = k
            for packet in stream.encode(frame):
                container.mux(packet)
        for packet in stream.encode():
            container.mux(packet)
    result = run_json(capsys, "locate", str(clip), "--scene", scene_file)
    assert result["dropped_frames"] == 5
    gapped = [f for f in result["fixes"] if "dropped or late" in f["note"]]
    assert gapped and all("5 frame(s)" in f["note"] and f["status"] == "too_few_beacons" for f in gapped)
    code, _, err = run(capsys, "locate", str(clip), "--scene", scene_file)
    assert code == 0 and "5 frame(s) missing from the frame grid" in err


def test_large_round_leds_in_a_video_have_their_perspective_term_modelled_or_taken_out(capsys, tmp_path):
    scene = tmp_path / "big.yaml"
    # 12 cm LEDs 0.4-0.8 m from a 640 x 360 fisheye: spots up to 60 px across, whose centroids lie up to 3 px
    # off the images of the LEDs' centres
    scene.write_text(
        "extends: default\nname: big-leds\ndescription: Large LEDs close by.\n"
        "led: {diameter_m: 0.12, flux_e_per_s: 2.0e+9}\n"
        "camera: {width_px: 640, height_px: 360, row_rate_hz: 86400,\n"
        "         camera_matrix: [[213.3, 0.0, 319.5], [0.0, 213.3, 179.5], [0.0, 0.0, 1.0]]}\n"
    )
    clip = tmp_path / "big.mkv"
    run_json(capsys, "render", str(scene), "-o", str(clip), "--duration-s", "0.5")
    truth = np.array([0.942, 0.535, 0.815])  # the default scene's first pose

    def error_and_sigma(*options):
        (fix,) = run_json(capsys, "locate", str(clip), "--scene", str(scene), *options)["fixes"]
        assert fix["status"] == "ok" and fix["spots"] == 6
        position = np.array([fix["x_m"], fix["y_m"], fix["z_m"]])
        return np.linalg.norm(position - truth), np.linalg.norm([fix[f"sigma_{a}_m"] for a in "xyz"])

    # the scene's diameter: the term taken out (measured 0.01 mm, sigma 0.6 mm)
    corrected, sigma = error_and_sigma()
    assert corrected < 0.5 * sigma
    # unknown: each bearing's sigma carries it and the fix stays consistent (measured 2.2 mm at 1.2 sigma)
    modelled, widened = error_and_sigma("--led-diameter-m", "0")
    assert modelled > 10 * corrected and modelled < 3 * widened
    # a fix at every frame too (measured: median 0.05 mm with the diameter, 2.2 mm without)
    for options, low, high in (((), 0.0, 0.5e-3), (("--led-diameter-m", "0"), 1e-3, 5e-3)):
        fixes = run_json(capsys, "locate", str(clip), "--scene", str(scene), "--rate", "frame", *options)["fixes"]
        errors = [np.linalg.norm([f["x_m"], f["y_m"], f["z_m"]] - truth) for f in fixes if f["status"] == "ok"]
        assert len(errors) == 120 and low <= np.median(errors) < high
