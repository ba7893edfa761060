"""Videos that real files and cameras produce when something goes wrong: each read up to the fault,
then one clear ``VideoError`` naming the file and the frame."""

import json

import av
import numpy as np
import pytest

from optiloc.errors import FileFormatError
from optiloc.video import FramePlanes, VideoError, VideoWriter, open_video


def _clip(path, size, count, fps=30.0, codec="h264"):
    """A clip of ``count`` frames of ``size`` (width, height) with a moving bright square."""
    width, height = size
    with VideoWriter(path, fps, width, height, codec=codec) as writer:
        for k in range(count):
            image = np.full((height, width), 20, dtype=np.uint8)
            image[10:30, 10 + 2 * k : 30 + 2 * k] = 220
            writer.write(image)
    return path


def _read_until_the_fault(path, **options):
    seen: list[FramePlanes] = []
    with open_video(path, **options) as reader, pytest.raises(VideoError) as caught:
        seen.extend(reader.frames())  # what came before the fault stays in the list
    return seen, caught.value


def _read_all(path):
    with open_video(path) as reader:
        return list(reader.frames())


@pytest.mark.parametrize("content", [b"", b"name: not a video\n", b"\x1a\x45\xdf\xa3" + bytes(64)])
def test_an_empty_or_foreign_file_is_refused_by_name(tmp_path, content):
    path = tmp_path / "clip.mkv"
    path.write_bytes(content)
    with pytest.raises(VideoError, match=r"cannot open the video|no video stream") as caught:
        _read_all(path)
    assert str(path) in str(caught.value)


def _transport_stream(path, size, count):
    """An MPEG-TS clip (optiloc writes none; cameras and recorders do), written by PyAV itself."""
    width, height = size
    with av.open(str(path), "w", format="mpegts") as container:
        stream = container.add_stream("mpeg2video", rate=30)
        stream.width, stream.height, stream.pix_fmt = width, height, "yuv420p"
        for k in range(count):
            image = np.full((height, width), 20 + 10 * k, dtype=np.uint8)
            frame = av.VideoFrame.from_ndarray(np.stack([image] * 3, axis=-1), format="rgb24")
            container.mux(stream.encode(frame))
        container.mux(stream.encode())
    return path


def test_a_size_change_mid_stream_stops_at_the_frame_that_changes(tmp_path):
    first = _transport_stream(tmp_path / "a.ts", (160, 96), 10)
    second = _transport_stream(tmp_path / "b.ts", (96, 64), 10)
    joined = tmp_path / "joined.ts"  # MPEG-TS concatenates: one stream whose size changes
    joined.write_bytes(first.read_bytes() + second.read_bytes())
    seen, error = _read_until_the_fault(joined)
    assert len(seen) >= 8 and all(p.luma.shape == (96, 160) for p in seen)
    assert "size changes mid-stream" in str(error) and "frame" in str(error)


def test_a_faster_stream_than_announced_is_named(tmp_path):
    clip = _clip(tmp_path / "fast.mkv", (96, 64), 20, fps=60.0)
    seen, error = _read_until_the_fault(clip, fps=30.0)  # the user's rate is half the real one
    assert len(seen) >= 1 and "frame rate" in str(error)


def test_an_image_folder_with_an_image_of_another_size_or_a_bad_first_frame(tmp_path):
    folder = tmp_path / "images"
    _clip(folder, (96, 64), 3, codec="png")
    _clip(tmp_path / "other", (64, 48), 1, codec="png")
    odd = sorted((tmp_path / "other").glob("*.png"))[0]
    odd.rename(folder / "zzz_last.png")
    seen, error = _read_until_the_fault(folder)
    assert len(seen) == 3 and "64x48" in str(error)
    (folder / "video.json").write_text(json.dumps({"fps": 30, "first_frame": float("inf")}))
    with pytest.raises(FileFormatError, match="first_frame"):
        open_video(folder)
