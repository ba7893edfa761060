"""A first, uncalibrated camera from a photo's EXIF tags.

A phone photo says its image size and focal length: the 35 mm equivalent (``FocalLengthIn35mmFilm``),
or the focal length with the focal plane's resolution (``FocalLength``, ``FocalPlaneXResolution``,
``FocalPlaneResolutionUnit``). That gives a pinhole (``opencv`` model) with its principal point at the
image centre and no distortion: good to start with, not a calibration (``optiloc camera calibrate``
is). The 35 mm equivalent is taken over the diagonal (CIPA DC-008): ``f_px = f35 * hypot(w, h) /
hypot(36, 24)``. The camera describes the pixels as stored, which optiloc reads; an ``Orientation``
tag that rotates the displayed photo is reported, not applied (a rolling shutter reads the sensor's own
rows: :func:`optiloc.locate.locate_image` says so in its note).
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

from optiloc.camera.model import CameraModel
from optiloc.errors import FileFormatError

__all__ = ["EXIF_TAGS", "camera_from_photo", "exif_orientation"]

EXIF_TAGS = {"Orientation": 0x0112, "ExifIFD": 0x8769, "FocalLength": 0x920A, "FocalLengthIn35mmFilm": 0xA405,
             "FocalPlaneXResolution": 0xA20E, "FocalPlaneResolutionUnit": 0xA210}  # fmt: skip
"""The EXIF tags read, by name."""
_UNIT_MM = {2: 25.4, 3: 10.0, 4: 1.0, 5: 1e-3}
"""``FocalPlaneResolutionUnit``: inch, centimetre, millimetre, micrometre, in millimetres."""
_ROTATIONS = {1: "none", 2: "mirrored", 3: "180 deg", 4: "mirrored, 180 deg", 5: "mirrored, 90 deg",
              6: "90 deg clockwise", 7: "mirrored, 270 deg", 8: "90 deg counter-clockwise"}  # fmt: skip


def camera_from_photo(path: str | Path) -> tuple[CameraModel, dict[str, Any]]:
    """The uncalibrated camera of a photo (module notes) and what it was made from.

    Returns
    -------
    camera : CameraModel
    source : dict
        ``focal_px``, the tag it came from, the ``orientation`` tag and its meaning, and
        ``calibrated: False``.

    Raises
    ------
    FileFormatError
        Not an image, or no focal length in its EXIF.
    """
    file_path = Path(path)
    try:
        (width, height), tags = _size_and_tags(file_path)
    except _UNREADABLE as error:
        raise FileFormatError(file_path, "", f"not an image that can be read: {str(error)[:200]}") from None

    def number(name: str) -> float | None:
        value = tags.get(EXIF_TAGS[name])
        try:
            result = float(value) if value is not None else None
        except (TypeError, ValueError, ZeroDivisionError):
            return None
        return result if result is not None and math.isfinite(result) and result > 0 else None

    equivalent, focal_mm = number("FocalLengthIn35mmFilm"), number("FocalLength")
    resolution, unit = number("FocalPlaneXResolution"), tags.get(EXIF_TAGS["FocalPlaneResolutionUnit"], 2)
    if equivalent is not None:
        focal_px, source = equivalent * math.hypot(width, height) / math.hypot(36.0, 24.0), "FocalLengthIn35mmFilm"
    elif focal_mm is not None and resolution is not None and unit in _UNIT_MM:
        focal_px, source = focal_mm * resolution / _UNIT_MM[unit], "FocalLength x FocalPlaneXResolution"
    else:
        raise FileFormatError(
            file_path, "EXIF",
            "no focal length: expected FocalLengthIn35mmFilm, or FocalLength with FocalPlaneXResolution; "
            "calibrate the camera instead (optiloc camera calibrate)",
        )  # fmt: skip
    orientation = tags.get(EXIF_TAGS["Orientation"], 1)
    camera = CameraModel(
        "opencv", width, height,
        camera_matrix=[[focal_px, 0.0, (width - 1) / 2.0], [0.0, focal_px, (height - 1) / 2.0], [0.0, 0.0, 1.0]],
        distortion=(0.0, 0.0, 0.0, 0.0, 0.0),
    )  # fmt: skip
    rotation = _ROTATIONS.get(orientation, "unknown")
    return camera, {"calibrated": False, "focal_px": focal_px, "focal_from": source, "orientation": orientation,
                    "orientation_means": rotation}  # fmt: skip


def exif_orientation(path: str | Path) -> tuple[int, str]:
    """A photo's EXIF ``Orientation`` tag and what it asks a viewer to do (``(1, "none")`` without one,
    or for a file that is not an image Pillow reads)."""
    try:
        tag = int(_size_and_tags(Path(path))[1].get(EXIF_TAGS["Orientation"], 1))
    except _UNREADABLE:
        return 1, _ROTATIONS[1]
    return tag, _ROTATIONS.get(tag, "unknown")


_UNREADABLE = (OSError, SyntaxError, ValueError, TypeError, Warning)
"""What Pillow raises on a file it cannot read (``UnidentifiedImageError`` is an ``OSError``), with its
warnings about damaged tags (a truncated read) raised as errors: :func:`_size_and_tags`."""


def _size_and_tags(path: Path) -> tuple[tuple[int, int], dict[int, Any]]:
    """A photo's size and its EXIF tags (the main directory's and the Exif IFD's), Pillow's warnings
    raised as errors (:data:`_UNREADABLE`)."""
    from PIL import Image

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with Image.open(path) as image:
            exif = image.getexif()
            return image.size, {**dict(exif), **dict(exif.get_ifd(EXIF_TAGS["ExifIFD"]))}
