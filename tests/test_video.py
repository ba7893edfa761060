import json

import numpy as np
import pytest

from optiloc.errors import InputError, OutputError
from optiloc.render import Renderer
from optiloc.video import VideoError, VideoWriter, open_video, rgb_from_yuv
from tests.scenes import STATIC, small_scene


@pytest.fixture(scope="module")
def frames():
    return [f.image for f in Renderer(small_scene(trajectory=STATIC[:1])).frames(0, 12)]


@pytest.mark.parametrize(("name", "codec"), [("clip.mkv", "ffv1"), ("folder", "png")])
def test_lossless_round_trips(tmp_path, frames, name, codec):
    path = tmp_path / name
    with VideoWriter(path, 240.0, 640, 360, codec=codec) as writer:
        for image in frames:
            writer.write(image)
    with open_video(path) as reader:
        assert (reader.info.width, reader.info.height, reader.info.fps) == (640, 360, 240.0)
        read = list(reader.frames())
    assert len(read) == len(frames)
    for k, planes in enumerate(read):
        assert planes.index == k and planes.time_s == pytest.approx(k / 240.0)
        assert np.array_equal(planes.luma, frames[k])
    if codec == "png":
        assert json.loads((path / "video.json").read_text())["fps"] == 240.0


def test_h264_is_close_and_keeps_the_timing(tmp_path, frames):
    path = tmp_path / "clip.mp4"
    with VideoWriter(path, 240.0, 640, 360, codec="h264", crf=12) as writer:
        for image in frames:
            writer.write(image)
    with open_video(path) as reader:
        assert reader.info.frames == len(frames)
        read = list(reader.frames(colour=False))
    assert [p.time_s for p in read] == pytest.approx([k / 240 for k in range(len(frames))])
    assert max(np.abs(p.luma.astype(int) - f.astype(int)).mean() for p, f in zip(read, frames, strict=True)) < 0.5
    with pytest.raises(InputError, match="8-bit"):
        VideoWriter(tmp_path / "deep.mp4", 240.0, 64, 48, codec="h264", bit_depth=12)
    with pytest.raises(OutputError, match="ffv1 video goes to"):
        VideoWriter(tmp_path / "lossless.mp4", 240.0, 64, 48, codec="ffv1")


def test_colour_video_keeps_its_channels(tmp_path):
    rng = np.random.default_rng(2)
    image = rng.integers(0, 255, (48, 64, 3), dtype=np.uint8)
    with VideoWriter(tmp_path / "rgb.mkv", 30.0, 64, 48, colour="rgb") as writer:
        writer.write(image)
    with open_video(tmp_path / "rgb.mkv") as reader:
        planes = next(iter(reader.frames()))
    assert [np.array_equal(plane, image[:, :, c]) for c, plane in enumerate(planes.rgb)] == [True, True, True]
    with VideoWriter(tmp_path / "rgb.mp4", 30.0, 64, 48, colour="rgb", codec="h264", crf=0) as writer:
        writer.write(np.full((48, 64, 3), (200, 60, 30), dtype=np.uint8))
    with open_video(tmp_path / "rgb.mp4") as reader:
        planes = next(iter(reader.frames()))
    y, u, v = (float(np.mean(p)) for p in (planes.luma, *planes.chroma))
    rgb = rgb_from_yuv(planes.colorspace) @ np.array([y - 16, u - 128, v - 128]) * 255 / 219
    assert rgb == pytest.approx([200, 60, 30], abs=6)  # swscale's BT.601 limited range, read back


def test_bad_videos_say_what_is_wrong(tmp_path, frames):
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(np.random.default_rng(0).bytes(50_000))
    with pytest.raises(VideoError, match="cannot open the video"):
        open_video(junk)
    with pytest.raises(VideoError, match="no such file"):
        open_video(tmp_path / "missing.mkv")
    path = tmp_path / "clip.mkv"
    with VideoWriter(path, 240.0, 640, 360, codec="h264") as writer:
        for image in frames * 10:
            writer.write(image)
    data = path.read_bytes()
    (tmp_path / "cut.mkv").write_bytes(data[: len(data) // 2])
    seen: list[object] = []
    with open_video(tmp_path / "cut.mkv") as reader:
        frames_read = reader.frames()
        with pytest.raises(VideoError, match="truncated"):
            seen.extend(frames_read)
    assert 0 < len(seen) < 120  # the frames before the cut were delivered
    folder = tmp_path / "images"
    with VideoWriter(folder, 30.0, 640, 360, codec="png") as writer:
        writer.write(frames[0])
    (folder / "video.json").unlink()
    with pytest.raises(InputError, match="frame rate"):
        open_video(folder)
    with open_video(folder, fps=30.0) as reader:
        assert reader.info.fps == 30.0
