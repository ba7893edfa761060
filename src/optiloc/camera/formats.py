"""Camera files from the ecosystem: OpenCV ``FileStorage`` and ROS ``camera_info``.

OpenCV ``FileStorage`` (YAML beginning ``%YAML:1.0`` or ``%YAML 1.2`` with ``!!opencv-matrix`` nodes, or JSON with
``"type_id": "opencv-matrix"``), as a calibration script writes it after ``cv2.calibrateCamera`` or
``cv2.fisheye.calibrate``: ``camera_matrix`` (3x3), ``distortion_coefficients`` (any shape OpenCV
returns: (1, n), (n, 1)), ``image_width``, ``image_height``, and optionally ``distortion_model``
(``fisheye``/``equidistant``; without it, four coefficients from ``cv2.fisheye`` cannot be told from
a pinhole's ``k1, k2, p1, p2``, and a pinhole is assumed). ROS ``camera_info`` YAML:
``image_width``, ``image_height``, ``camera_matrix: {rows, cols, data}``, ``distortion_model``
(``plumb_bob``, ``rational_polynomial``: the ``opencv`` model; ``equidistant``: ``fisheye``) and
``distortion_coefficients: {data}``. Both are pixel models: no ``pixel_pitch_m`` is needed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from optiloc.camera.model import CameraModel, camera_from_document
from optiloc.errors import FileFormatError

__all__ = [
    "ROS_MODELS", "is_opencv_storage", "is_ros_camera_info", "load_opencv_camera", "ros_camera", "save_opencv_camera",
]  # fmt: skip

ROS_MODELS = {"plumb_bob": "opencv", "rational_polynomial": "opencv", "equidistant": "fisheye"}
"""ROS ``distortion_model`` -> optiloc's projection model."""
_FISHEYE_NAMES = ("fisheye", "equidistant")


def is_opencv_storage(text: str) -> bool:
    """Whether a file's text is an OpenCV ``FileStorage`` document."""
    return text.lstrip().startswith("%YAML") or "opencv-matrix" in text[:100_000]


def is_ros_camera_info(document: Any) -> bool:
    """Whether a parsed document is a ROS ``camera_info`` (its matrix a ``{rows, cols, data}`` mapping)."""
    return isinstance(document, dict) and isinstance(document.get("camera_matrix"), dict)


def _camera(path: Path, model: str, width: Any, height: Any, matrix: Any, distortion: Any) -> CameraModel:
    """A camera from the pieces every format has, checked as a native camera file is."""
    coefficients = np.asarray(distortion, dtype=np.float64).ravel().tolist() if distortion is not None else []
    document = {"model": model, "width_px": width, "height_px": height, "camera_matrix": matrix,
                "distortion": coefficients}  # fmt: skip
    return camera_from_document(document, path)


def load_opencv_camera(path: str | Path) -> CameraModel:
    """Read an OpenCV ``FileStorage`` camera (module notes).

    Raises
    ------
    FileFormatError
        Naming the file and the node: unreadable, a node missing or of the wrong shape.
    """
    import cv2

    file_path = Path(path)
    try:
        storage = cv2.FileStorage(str(file_path), cv2.FILE_STORAGE_READ)
    except (cv2.error, SystemError) as error:  # the parser's error surfaces as either
        raise FileFormatError(
            file_path, "", f"OpenCV cannot read it as FileStorage: {str(error).strip()[:200]}"
        ) from None
    try:
        if not storage.isOpened():
            raise FileFormatError(file_path, "", "OpenCV cannot open it as FileStorage")
        values: dict[str, Any] = {}
        for name in ("camera_matrix", "distortion_coefficients"):
            node = storage.getNode(name)
            if node.empty() or not node.isMap():
                raise FileFormatError(file_path, name, "expected an opencv-matrix node")
            values[name] = node.mat()
        for name in ("image_width", "image_height"):
            node = storage.getNode(name)
            if node.empty() or not node.isInt():
                raise FileFormatError(file_path, name, "expected the image size in pixels, an integer")
            values[name] = int(node.real())
        kind = storage.getNode("distortion_model")
        model_name = kind.string() if not kind.empty() and kind.isString() else ""
    finally:
        storage.release()
    matrix = values["camera_matrix"]
    if matrix is None or np.asarray(matrix).shape != (3, 3):
        raise FileFormatError(file_path, "camera_matrix", "expected a 3x3 matrix")
    model = "fisheye" if model_name.lower() in _FISHEYE_NAMES else "opencv"
    return _camera(file_path, model, values["image_width"], values["image_height"],
                   np.asarray(matrix).tolist(), values["distortion_coefficients"])  # fmt: skip


def ros_camera(document: dict[str, Any], path: str | Path) -> CameraModel:
    """A camera from a parsed ROS ``camera_info`` document (module notes).

    Raises
    ------
    FileFormatError
        Naming the file and the field: an unknown distortion model, a matrix of the wrong size.
    """
    file_path = Path(path)
    model_name = str(document.get("distortion_model", "plumb_bob"))
    if model_name not in ROS_MODELS:
        raise FileFormatError(
            file_path, "distortion_model", f"unknown {model_name!r}; expected one of {', '.join(ROS_MODELS)}"
        )

    def data(name: str, size: int | None) -> list[float]:
        entry = document.get(name)
        values = entry.get("data") if isinstance(entry, dict) else None
        if not isinstance(values, list) or (size is not None and len(values) != size):
            raise FileFormatError(file_path, f"{name}.data", f"expected a list of {size or 'the'} numbers")
        return values

    flat = data("camera_matrix", 9)
    distortion = data("distortion_coefficients", None) if "distortion_coefficients" in document else []
    matrix = [flat[0:3], flat[3:6], flat[6:9]]
    return _camera(file_path, ROS_MODELS[model_name], document.get("image_width"), document.get("image_height"),
                   matrix, distortion)  # fmt: skip


def save_opencv_camera(camera: CameraModel, path: str | Path) -> Path:
    """Write a pixel-model camera (``opencv``, ``fisheye``) as OpenCV ``FileStorage`` (``.yaml``,
    ``.yml``, ``.json`` or ``.xml``), readable by ``cv2.FileStorage`` and :func:`load_opencv_camera`.

    Raises
    ------
    FileFormatError
        A metric model (thin-lens, linear), which OpenCV has no matrix for, or an unknown suffix.
    """
    import cv2

    file_path = Path(path)
    if camera.model not in ("opencv", "fisheye") or camera.camera_matrix is None:
        raise FileFormatError(file_path, "model", f"OpenCV stores pixel models (opencv, fisheye), not {camera.model}")
    if file_path.suffix.lower() not in (".yaml", ".yml", ".json", ".xml"):
        raise FileFormatError(file_path, "", "unknown FileStorage type; expected .yaml, .yml, .json or .xml")
    file_path.parent.mkdir(parents=True, exist_ok=True)
    storage = cv2.FileStorage(str(file_path), cv2.FILE_STORAGE_WRITE)
    try:
        storage.write("image_width", camera.width_px)
        storage.write("image_height", camera.height_px)
        storage.write("camera_matrix", np.asarray(camera.camera_matrix, dtype=np.float64))
        coefficients = camera.distortion or (0.0,) * (4 if camera.model == "fisheye" else 5)
        storage.write("distortion_coefficients", np.asarray(coefficients, dtype=np.float64).reshape(1, -1))
        storage.write("distortion_model", "fisheye" if camera.model == "fisheye" else "plumb_bob")
    finally:
        storage.release()
    return file_path
