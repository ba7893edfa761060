"""Reading and writing video (PyAV), streaming: one frame in memory at a time.

Reading takes what the pipeline needs straight from the decoder's planes, without converting whole
frames: the luma plane of YUV video (or a grey plane), the chroma planes for colour codes, the colour
planes of RGB video. Any container FFmpeg reads works (mp4, mov, mkv, avi, ...), and so does a folder
of images (``png``, ``jpg``, ``tif``, ...; its frame rate from ``video.json`` beside them, or given).

Writing: ``.mkv`` / ``.avi`` with lossless FFV1 (grey or 16-bit grey for mono, BGR0 or 16-bit planar
RGB for colour), ``.mkv`` / ``.mp4`` / ``.mov`` / ``.avi`` with H.264 (libx264, 8-bit 4:2:0, mono as
luma with neutral chroma), or a folder of PNG files (with ``video.json``), or a single ``.png`` still.
"""

from __future__ import annotations

import json
import math
import re
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from fractions import Fraction
from pathlib import Path
from typing import Any, Literal

import av
import av.logging
import cv2
import numpy as np
from numpy.typing import NDArray

from optiloc._files import STDIN
from optiloc._validate import MAX_SIDE_PX
from optiloc.errors import FileFormatError, InputError, OutputError

__all__ = [
    "CODECS",
    "IMAGE_SUFFIXES",
    "FramePlanes",
    "VideoError",
    "VideoInfo",
    "VideoReader",
    "VideoWriter",
    "open_video",
    "rgb_from_yuv",
]

CODECS = ("ffv1", "h264", "png", "jpeg")
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp")
_STREAM_TIMEOUT_S = 10.0
"""A stream URL that sends nothing for this long is an error [s]."""
_VIDEO_JSON = "video.json"
_LUMA_FORMATS = {"gray", "gray10le", "gray12le", "gray16le", "gray16be"}
_YUV_FORMATS = {  # planar YUV: chroma subsampling (columns, rows)
    "yuv420p": (2, 2), "yuvj420p": (2, 2), "yuv420p10le": (2, 2), "yuv420p12le": (2, 2), "yuv420p16le": (2, 2),
    "yuv422p": (2, 1), "yuvj422p": (2, 1), "yuv422p10le": (2, 1),
    "yuv444p": (1, 1), "yuvj444p": (1, 1), "yuv444p10le": (1, 1), "yuv444p16le": (1, 1),
}  # fmt: skip
_RGB_PLANAR = {"gbrp": (2, 0, 1), "gbrp10le": (2, 0, 1), "gbrp12le": (2, 0, 1), "gbrp16le": (2, 0, 1)}
"""Planar RGB: which plane holds red, green, blue."""
_RGB_PACKED = {"bgr0": (2, 1, 0), "bgra": (2, 1, 0), "rgb24": (0, 1, 2), "bgr24": (2, 1, 0)}


class VideoError(FileFormatError):
    """A video cannot be read (missing, not a video, corrupt or truncated); names the file and frame."""


@dataclass(frozen=True)
class VideoInfo:
    """What a video source is."""

    path: str
    fps: float
    width: int
    height: int
    frames: int | None
    """Frame count if the container says it (or its duration does)."""
    pixel_format: str
    codec: str


def rgb_from_yuv(colorspace: int) -> NDArray[np.float64]:
    """The 3x3 matrix taking (Y, U - mid, V - mid) to (R, G, B) for an FFmpeg colorspace code: BT.709
    (1) or BT.601 (every other, FFmpeg's default for standard-definition and unspecified video).

    Notes
    -----
    ``Y = kr R + kg G + kb B``, ``U = (B - Y) / (2 (1 - kb))``, ``V = (R - Y) / (2 (1 - kr))`` solved for
    ``R, G, B``, with the luma coefficients of BT.601 [1]_ (``kr = 0.299``, ``kb = 0.114``) or BT.709 [2]_
    (``kr = 0.2126``, ``kb = 0.0722``); in full range, so the limited-range scale factors are not applied.

    References
    ----------
    .. [1] Recommendation ITU-R BT.601-7, "Studio encoding parameters of digital television for standard 4:3
       and wide-screen 16:9 aspect ratios," International Telecommunication Union, Mar. 2011.
    .. [2] Recommendation ITU-R BT.709-6, "Parameter values for the HDTV standards for production and
       international programme exchange," International Telecommunication Union, Jun. 2015.
    """
    kr, kb = (0.2126, 0.0722) if colorspace == 1 else (0.299, 0.114)
    kg = 1.0 - kr - kb
    return np.array(
        [[1.0, 0.0, 2 * (1 - kr)], [1.0, -2 * (1 - kb) * kb / kg, -2 * (1 - kr) * kr / kg], [1.0, 2 * (1 - kb), 0.0]]
    )


@dataclass(frozen=True)
class FramePlanes:
    """One decoded frame's planes, as views into the decoder's buffers (no copies).

    Attributes
    ----------
    luma : ndarray, shape (H, W)
        The plane spots are found and measured on: Y, grey, or (RGB sources) a computed luma.
    chroma : tuple of ndarray
        ``(U, V)`` of YUV sources (subsampled by ``subsampling``), empty otherwise.
    rgb : tuple of ndarray
        ``(R, G, B)`` planes of RGB sources, empty otherwise.
    """

    index: int
    time_s: float
    luma: NDArray[Any]
    chroma: tuple[NDArray[Any], ...] = ()
    rgb: tuple[NDArray[Any], ...] = ()
    subsampling: tuple[int, int] = (1, 1)
    colorspace: int = 2
    damaged: bool = False
    """The decoder reported errors while decoding this frame (and concealed them)."""
    keep: Any = field(default=None, repr=False, compare=False)
    """The decoded frame the views point into."""


def _plane(frame: av.VideoFrame, index: int, dtype: type, rows: int, columns: int) -> NDArray[Any]:
    plane = frame.planes[index]
    item = np.dtype(dtype).itemsize
    buffer: NDArray[Any] = np.frombuffer(memoryview(plane), dtype=dtype)
    # rows are padded to the decoder's alignment: reshape by the line size, then crop to the picture
    return buffer.reshape(-1, plane.line_size // item)[:rows, :columns]


def _planes(frame: av.VideoFrame, index: int, time_s: float, colour: bool = True) -> FramePlanes:
    """Wrap a decoded frame's planes (only the luma of YUV video unless ``colour``); unusual formats are
    converted once (to grey or planar RGB)."""
    name = frame.format.name
    height, width = frame.height, frame.width
    deep = any(tag in name for tag in ("10", "12", "14", "16"))  # more than 8 bits: stored as 16-bit words
    dtype = np.uint16 if deep else np.uint8
    if (name in _LUMA_FORMATS and not name.endswith("be")) or (name in _YUV_FORMATS and not colour):
        return FramePlanes(index, time_s, _plane(frame, 0, dtype, height, width), keep=frame)
    if name in _YUV_FORMATS:
        sx, sy = _YUV_FORMATS[name]
        rows, cols = -(-height // sy), -(-width // sx)  # ceiling division: an odd size keeps its last row
        chroma = (_plane(frame, 1, dtype, rows, cols), _plane(frame, 2, dtype, rows, cols))
        return FramePlanes(
            index, time_s, _plane(frame, 0, dtype, height, width), chroma, (), (sx, sy), int(frame.colorspace),
            keep=frame,
        )  # fmt: skip
    if name in _RGB_PLANAR:
        order = _RGB_PLANAR[name]
        planes = tuple(_plane(frame, order[c], dtype, height, width) for c in range(3))
    elif name in _RGB_PACKED:
        depth = 3 if name.endswith("24") else 4
        array = _plane(frame, 0, np.uint8, height, width * depth).reshape(height, width, depth)
        planes = tuple(array[:, :, _RGB_PACKED[name][c]] for c in range(3))
    elif name.startswith(("gray", "ya")):
        grey = frame.reformat(format="gray16le" if deep else "gray")
        return FramePlanes(index, time_s, _plane(grey, 0, dtype, height, width), keep=grey)
    else:
        converted = frame.reformat(format="gbrp16le" if deep else "gbrp")
        planes = tuple(_plane(converted, _RGB_PLANAR["gbrp"][c], dtype, height, width) for c in range(3))
        frame = converted
    # RGB sources: a BT.601 luma to find spots on, float32 (spots are measured in floats anyway)
    luma = (0.299 * planes[0] + 0.587 * planes[1] + 0.114 * planes[2]).astype(np.float32)
    return FramePlanes(index, time_s, luma, (), planes, keep=frame)


def _check_size(path: Path, width: int, height: int) -> None:
    """:class:`VideoError` for frames wider or taller than :data:`optiloc._validate.MAX_SIDE_PX`."""
    if max(width, height) > MAX_SIDE_PX:
        raise VideoError(path, "", f"{width}x{height} px frames; optiloc takes at most {MAX_SIDE_PX} px a side")


_URL = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*://")


def video_source(text: str) -> str | Path:
    """What a command line's video argument names: a stream URL FFmpeg opens (``rtsp://``, ``http://``,
    ``udp://``, ...), a camera device (``/dev/video0``) or a camera index (``0``: OpenCV
    ``VideoCapture``) as given; a file, a folder or ``-`` (standard input) as a path."""
    if _URL.match(text) or text.startswith("/dev/video") or text.isdigit():
        return text
    return Path(text)


class VideoReader:
    """Frames of a video file, an image folder, standard input, a stream URL or a camera, decoded one at
    a time (:func:`open_video`)."""

    def __init__(self, path: str | Path, fps: float | None = None) -> None:
        self.path = Path(path)
        self.source = str(path)
        self._container: Any = None
        self._capture: Any = None
        self._first = 0
        self.damaged = 0
        """Frames the decoder reported errors in (it conceals them: a CRC mismatch, a broken slice)."""
        self.dropped = 0
        """Frames missing from the frame grid so far: dropped, or so late that their slot stayed empty."""
        live = isinstance(path, str) and video_source(path) == path
        if live and self.source.isdigit():
            self._open_capture(int(self.source), fps)
            return
        if live:
            self._images = []
            self._open_stream(fps)
            return
        if self.path.is_dir():
            self._images = sorted(p for p in self.path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
            if not self._images:
                raise VideoError(self.path, "", f"no images ({', '.join(IMAGE_SUFFIXES)}) in the folder")
            folder_rate, self._first = _folder_meta(self.path)
            rate = fps if fps is not None else folder_rate
            if rate is None:
                raise InputError(f"{self.path}: an image folder needs its frame rate: give --fps or add {_VIDEO_JSON}")
            first = self._decode_image(self._images[0])
            _check_size(self._images[0], first.width, first.height)
            self.info = VideoInfo(str(self.path), rate, first.width, first.height, len(self._images),
                                  first.format.name, "images")  # fmt: skip
            return
        if self.path != STDIN and not self.path.exists():
            raise VideoError(self.path, "", "no such file")
        if self.path.suffix.lower() in IMAGE_SUFFIXES:
            self._images = [self.path]
            first = self._decode_image(self.path)
            _check_size(self.path, first.width, first.height)
            self.info = VideoInfo(str(self.path), fps or 1.0, first.width, first.height, 1, first.format.name, "image")
            return
        self._images = []
        self._open_stream(fps)

    def _open_stream(self, fps: float | None) -> None:
        """A file, standard input (``-``, read once as it comes), a stream URL or a camera device, by FFmpeg."""
        try:
            if self.path == STDIN:
                self._container = av.open(sys.stdin.buffer)
            elif self.source.startswith("/dev/video"):
                if not Path(self.source).exists():
                    raise VideoError(self.source, "", "no such camera device")
                self._container = av.open(self.source, format="v4l2")
            elif _URL.match(self.source):
                self._container = av.open(self.source, timeout=_STREAM_TIMEOUT_S)
            else:
                self._container = av.open(str(self.path))
        except (av.FFmpegError, OSError, UnicodeDecodeError) as error:
            raise VideoError(self.source, "", f"cannot open the video: {_message(error)}") from None
        if not self._container.streams.video:
            self._container.close()
            raise VideoError(self.source, "", "the file has no video stream")
        stream = self._container.streams.video[0]
        stream.thread_type = "AUTO"  # frame and slice threads: decoding is the pipeline's largest cost
        rate = fps if fps is not None else float(stream.average_rate or stream.guessed_rate or 0)
        if not rate:
            self._container.close()
            raise VideoError(self.source, "", "the video does not say its frame rate; give one")
        context = stream.codec_context
        try:
            _check_size(self.path, context.width, context.height)
        except VideoError:
            self._container.close()
            raise
        self._stream = stream
        announced = stream.frames or None
        duration, start = self._container.duration, self._container.start_time or 0
        if announced is None and duration:  # Matroska reports where the clip ends, others how long it is
            announced = round((duration - start if duration > start else duration) / 1e6 * rate)
        self.info = VideoInfo(
            str(self.path), rate, context.width, context.height, announced, context.pix_fmt or "unknown",
            context.name,
        )  # fmt: skip

    def _open_capture(self, index: int, fps: float | None) -> None:
        """Camera ``index`` through OpenCV's ``VideoCapture`` (its own log silenced: the error says it)."""
        self._images = []
        level = cv2.utils.logging.getLogLevel()
        cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
        try:
            capture = cv2.VideoCapture(index)
            opened = capture.isOpened()
        finally:
            cv2.utils.logging.setLogLevel(level)
        if not opened:
            capture.release()
            raise VideoError(self.source, "", f"no camera at index {index} (OpenCV VideoCapture could not open it)")
        self._capture = capture
        width, height = int(capture.get(cv2.CAP_PROP_FRAME_WIDTH)), int(capture.get(cv2.CAP_PROP_FRAME_HEIGHT))
        rate = fps or float(capture.get(cv2.CAP_PROP_FPS) or 0)
        if not rate > 0:
            capture.release()
            raise VideoError(self.source, "", "the camera does not say its frame rate; give one (--fps)")
        self.info = VideoInfo(self.source, rate, width, height, None, "bgr24", "VideoCapture")

    def _capture_frames(self, colour: bool) -> Iterator[FramePlanes]:
        """Frames of an OpenCV camera, timed by the capture's clock (else the arrival time)."""
        rate, index, previous, start = self.info.fps, 0, -math.inf, time.monotonic()
        while True:
            ok, image = self._capture.read()
            if not ok:
                return
            stamp = float(self._capture.get(cv2.CAP_PROP_POS_MSEC) or 0.0) / 1000.0 or time.monotonic() - start
            moment = round(stamp * rate) / rate
            if moment <= previous:  # late: its slot is taken; the next free one
                moment = previous + 1.0 / rate
            self.dropped += max(round((moment - previous) * rate) - 1, 0) if index else 0
            previous = moment
            frame = av.VideoFrame.from_ndarray(cv2.cvtColor(image, cv2.COLOR_BGR2RGB), format="rgb24")
            yield _planes(frame, index, moment, colour)
            index += 1

    def _decode_image(self, path: Path) -> av.VideoFrame:
        try:
            with av.open(str(path)) as container:
                return next(iter(container.decode(video=0)))
        except (av.FFmpegError, OSError, StopIteration) as error:
            raise VideoError(path, "", f"cannot read the image: {_message(error)}") from None

    def frames(self, colour: bool = True) -> Iterator[FramePlanes]:
        """The frames in order; a frame's time is its timestamp snapped to the frame grid (``index / fps``
        when the container has no timestamps; an image folder's ``first_frame`` counts), so dropped frames
        show as gaps and a clip cut from the middle of a scene keeps the scene's times. Without
        ``colour`` only the luma of YUV video is wrapped.

        Raises
        ------
        VideoError
            A frame cannot be decoded (corrupt or truncated data), naming the frame.
        """
        rate = self.info.fps
        if self._capture is not None:
            yield from self._capture_frames(colour)
            return
        if self._images:
            for index, path in enumerate(self._images):
                frame = self._decode_image(path)
                if (frame.width, frame.height) != (self.info.width, self.info.height):
                    raise VideoError(path, "", f"{frame.width}x{frame.height}, the first image is "
                                     f"{self.info.width}x{self.info.height}")  # fmt: skip
                yield _planes(frame, index, (self._first + index) / rate, colour)
            return
        index = 0
        level = av.logging.get_level()
        av.logging.set_level(av.logging.ERROR)  # the decoder's complaints are how damage shows
        try:
            with av.logging.Capture(local=False) as complaints:
                reported = 0
                previous = -math.inf
                for frame in self._container.decode(self._stream):
                    if (frame.width, frame.height) != (self.info.width, self.info.height):
                        raise VideoError(
                            self.source, f"frame {index}",
                            f"{frame.width}x{frame.height}, but the stream began at {self.info.width}x"
                            f"{self.info.height}: the size changes mid-stream",
                        )  # fmt: skip
                    stamp = frame.time
                    # snapped to the frame grid: timestamp jitter must not look like uneven sampling
                    time = index / rate if stamp is None else round(stamp * rate) / rate
                    if time <= previous:
                        raise VideoError(
                            self.source, f"frame {index}",
                            f"at {time:g} s, not after the frame before ({previous:g} s): the frame rate "
                            f"rises above the {rate:g} fps the stream announced (give the real one with --fps)",
                        )  # fmt: skip
                    if index:  # slots of the frame grid left empty: frames dropped on the way
                        self.dropped += max(round((time - previous) * rate) - 1, 0)
                    previous = time
                    planes = _planes(frame, index, time, colour)
                    if len(complaints) > reported or frame.is_corrupt:
                        reported = len(complaints)
                        self.damaged += 1
                        planes = replace(planes, damaged=True)
                    yield planes
                    index += 1
        except av.FFmpegError as error:
            # an MP4 or MOV keeps its index at the end: a pipe, read once, cannot reach it
            hint = "; a pipe needs a stream format (Matroska, NUT, MPEG-TS), not MP4" if self.path == STDIN else ""
            raise VideoError(self.source, f"frame {index}", f"cannot decode: {_message(error)}{hint}") from None
        finally:
            av.logging.set_level(level)
        expected = self.info.frames
        # a duration-derived count is only approximate: allow 2 frames or 50 ms of shortfall
        if expected is not None and index < expected - max(2, round(0.05 * rate)):
            raise VideoError(
                self.source, f"frame {index}",
                f"the stream ends here but the container announces {expected} frames: the file is truncated",
            )  # fmt: skip

    def close(self) -> None:
        if self._container is not None:
            self._container.close()
        if self._capture is not None:
            self._capture.release()

    def __enter__(self) -> VideoReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _message(error: BaseException) -> str:
    """An FFmpeg error as one line: its reason, without the errno and the file name."""
    reason = getattr(error, "strerror", None) or str(error) or type(error).__name__
    return " ".join(str(reason).split())


def _folder_meta(folder: Path) -> tuple[float | None, int]:
    """An image folder's frame rate and first frame number from its ``video.json`` (None, 0 without)."""
    meta = folder / _VIDEO_JSON
    if not meta.exists():
        return None, 0
    try:
        document = json.loads(meta.read_text(encoding="utf-8"))
        rate, first = float(document["fps"]), int(document.get("first_frame", 0))
    except (ValueError, KeyError, TypeError, OverflowError, OSError) as error:  # OverflowError: int(Infinity)
        raise FileFormatError(meta, "fps", f"expected a frame rate and a whole first_frame: {error}") from None
    if not (math.isfinite(rate) and rate > 0):
        raise FileFormatError(meta, "fps", f"expected a positive frame rate, got {rate}")
    return rate, first


def open_video(path: str | Path, fps: float | None = None) -> VideoReader:
    """Open a video file, an image folder, a single image, or standard input (``-``) for reading (use
    as a context manager)."""
    if fps is not None and not (math.isfinite(fps) and fps > 0):
        raise InputError(f"fps must be a positive frame rate, got {fps}")
    return VideoReader(path, fps)


class VideoWriter:
    """Write frames (``(H, W)`` mono or ``(H, W, 3)`` RGB, uint8 or uint16) to a video, a PNG folder or a
    still (use as a context manager).

    Parameters
    ----------
    path : path
        ``.mkv``, ``.avi`` (FFV1 or H.264), ``.mp4``, ``.mov`` (H.264); a folder (PNG frames); ``.png``
        or ``.jpg`` (one still: only the first frame is kept).
    codec : {"ffv1", "h264", "png", "jpeg"}
        Default: ``png`` for a folder or ``.png``, ``jpeg`` for ``.jpg``, otherwise ``ffv1`` (lossless).
    quality : int
        JPEG quality (1-100); RGB chroma is subsampled 4:2:0, as phones write it.
    exif : dict, optional
        EXIF tags of a JPEG still, by number (e.g. ``0xA405``, the 35 mm equivalent focal length).
    crf : int
        H.264 quality (0 lossless luma ... 51); ``preset`` its speed.
    first_frame : int
        Number of the first frame: its timestamp is ``first_frame / fps`` (a clip cut from a scene).
    """

    def __init__(
        self,
        path: str | Path,
        fps: float,
        width: int,
        height: int,
        *,
        colour: Literal["mono", "rgb"] = "mono",
        bit_depth: int = 8,
        codec: str | None = None,
        crf: int = 12,
        preset: str = "ultrafast",
        first_frame: int = 0,
        quality: int = 95,
        exif: dict[int, Any] | None = None,
    ) -> None:
        self.path = Path(path)
        self.first_frame = int(first_frame)
        suffix = self.path.suffix.lower()
        jpeg = suffix in (".jpg", ".jpeg")
        self.codec = codec or ("png" if suffix in ("", ".png") else "jpeg" if jpeg else "ffv1")
        self.colour, self.bit_depth, self.count = colour, bit_depth, 0
        self.fps = fps
        self.quality, self.exif = quality, dict(exif or {})
        if self.codec not in CODECS:
            raise InputError(f"unknown codec {self.codec!r}; expected one of {', '.join(CODECS)}")
        if self.codec == "jpeg" or jpeg:
            if not jpeg or self.codec != "jpeg":
                raise OutputError(self.path, "a JPEG still goes to .jpg or .jpeg, with the jpeg codec")
            if bit_depth != 8:
                raise InputError("JPEG holds 8-bit pixels; use png for deeper ones")
            if not 1 <= quality <= 100:
                raise InputError(f"JPEG quality: expected 1 to 100, got {quality}")
            return
        if self.codec == "png":
            if suffix not in ("", ".png"):
                raise OutputError(self.path, "PNG frames go to a folder (no suffix) or one still (.png)")
            if suffix == "":
                try:
                    self.path.mkdir(parents=True, exist_ok=True)
                except OSError as error:
                    raise OutputError(self.path, f"cannot make the folder: {error.strerror or error}") from None
            return
        if self.codec == "h264" and bit_depth != 8:
            raise InputError("h264 writes 8-bit video; use ffv1 or png for deeper pixels")
        allowed = (".mkv", ".avi") if self.codec == "ffv1" else (".mkv", ".mp4", ".mov", ".avi")
        if suffix not in allowed:
            raise OutputError(self.path, f"{self.codec} video goes to {', '.join(allowed)}")
        if self.codec == "ffv1":
            self.pix_fmt = {("mono", 8): "gray", ("rgb", 8): "bgr0"}.get(
                (colour, bit_depth), "gray16le" if colour == "mono" else "gbrp16le"
            )
        else:
            self.pix_fmt = "yuv420p"
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._container = av.open(str(self.path), "w")
            rate = Fraction(fps).limit_denominator(1001000)  # NTSC rates exactly: 29.97... -> 30000/1001
            self._stream = self._container.add_stream("libx264" if self.codec == "h264" else "ffv1", rate=rate)
        except (av.FFmpegError, OSError) as error:
            raise OutputError(self.path, f"cannot write the video: {error}") from None
        self._stream.width, self._stream.height = width, height
        self._stream.pix_fmt = self.pix_fmt
        self._stream.time_base = Fraction(1, 1) / rate  # one tick per frame: a frame's pts is its number
        if self.codec == "h264":
            self._stream.options = {"crf": str(crf), "preset": preset}
        else:
            # FFV1 version 3 with per-slice CRCs: a damaged file is detected (and concealed) slice by slice
            self._stream.options = {"slices": "4", "slicecrc": "1", "level": "3"}
        self._stream.thread_type = "AUTO"
        self._chroma: NDArray[np.uint8] | None = None

    def write(self, image: NDArray[Any]) -> None:
        """Append one frame.

        Raises
        ------
        InputError
            A frame of another kind (mono / RGB, 8 / 16 bits) than the writer was opened for.
        """
        colour = "rgb" if image.ndim == 3 else "mono"
        deep = image.dtype != np.uint8
        if colour != self.colour or deep != (self.bit_depth > 8):
            raise InputError(
                f"{self.path}: a {colour} {'16' if deep else '8'}-bit frame, but the writer was opened for "
                f"{self.colour} {self.bit_depth}-bit video"
            )
        if self.codec in ("png", "jpeg"):
            if self.codec == "png":
                self._write_png(image)
            elif not self.count:
                self._write_jpeg(image)
            self.count += 1
            return
        frame = self._video_frame(image)
        frame.pts = self.first_frame + self.count
        try:
            for packet in self._stream.encode(frame):
                self._container.mux(packet)
        except av.FFmpegError as error:
            raise OutputError(self.path, f"cannot encode frame {self.count}: {error}") from None
        self.count += 1

    def _video_frame(self, image: NDArray[Any]) -> av.VideoFrame:
        if self.codec == "h264":
            if image.ndim == 2:  # luma, neutral chroma
                if self._chroma is None:
                    # yuv420p as one array: H rows of Y, then U and V of H/4 rows each (H/2 in all), 128 = none
                    self._chroma = np.full((image.shape[0] // 2, image.shape[1]), 128, dtype=np.uint8)
                frame = av.VideoFrame.from_ndarray(np.concatenate([image, self._chroma]), format="yuv420p")
                frame.color_range = 2  # full range: the pixel values are the sensor's
                return frame
            return av.VideoFrame.from_ndarray(image, format="rgb24").reformat(format="yuv420p")
        if image.ndim == 2:
            return av.VideoFrame.from_ndarray(image, format=self.pix_fmt)
        if self.pix_fmt == "bgr0":
            return av.VideoFrame.from_ndarray(image, format="rgb24").reformat(format="bgr0")
        return av.VideoFrame.from_ndarray(image, format="rgb48le").reformat(format="gbrp16le")

    def _write_png(self, image: NDArray[Any]) -> None:
        if self.path.suffix.lower() == ".png":
            if self.count:
                return
            target = self.path
        else:
            target = self.path / f"frame_{self.first_frame + self.count:06d}.png"
        pixels = cv2.cvtColor(image, cv2.COLOR_RGB2BGR) if image.ndim == 3 else image
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            ok = cv2.imwrite(str(target), pixels)
        except (OSError, cv2.error) as error:
            raise OutputError(target, f"cannot write the image: {error}") from None
        if not ok:
            raise OutputError(target, "cannot write the image")

    def _write_jpeg(self, image: NDArray[Any]) -> None:
        from PIL import Image

        exif = Image.Exif()
        exif_ifd = exif.get_ifd(0x8769)  # the EXIF sub-IFD holds the camera tags
        for tag, value in self.exif.items():
            (exif_ifd if tag >= 0x8000 else exif)[tag] = value
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            Image.fromarray(image).save(self.path, "JPEG", quality=self.quality, subsampling="4:2:0", exif=exif)
        except (OSError, ValueError) as error:
            raise OutputError(self.path, f"cannot write the image: {error}") from None

    def close(self) -> None:
        """Flush the encoder and close the file (a PNG folder gets its ``video.json``)."""
        if self.codec == "jpeg":
            return
        if self.codec == "png":
            if self.path.suffix.lower() != ".png":
                document = {"fps": self.fps, "frames": self.count, "first_frame": self.first_frame}
                (self.path / _VIDEO_JSON).write_text(json.dumps(document) + "\n")
            return
        try:
            for packet in self._stream.encode():
                self._container.mux(packet)
        finally:
            self._container.close()

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
