"""Camera files from the ecosystem: OpenCV FileStorage (YAML, JSON) and ROS camera_info."""

import json

import cv2
import numpy as np
import pytest
import yaml

from optiloc.camera import CameraModel, load_camera
from optiloc.camera.formats import save_opencv_camera
from optiloc.errors import FileFormatError
from tests.cli._helpers import run, run_json

K = [[1480.5, 0.0, 962.3], [0.0, 1478.9, 541.7], [0.0, 0.0, 1.0]]
DISTORTION = [0.11, -0.23, 0.001, -0.002, 0.05]


def _storage(path, matrix, distortion, width=1920, height=1080, model=None):
    """A FileStorage file as a calibration script writes it after cv2.calibrateCamera."""
    storage = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    storage.write("image_width", width)
    storage.write("image_height", height)
    storage.write("camera_matrix", np.asarray(matrix, dtype=np.float64))
    storage.write("distortion_coefficients", np.asarray(distortion, dtype=np.float64))
    if model:
        storage.write("distortion_model", model)
    storage.release()
    return path


@pytest.mark.parametrize("name", ["calib.yaml", "calib.json", "calib.xml"])
@pytest.mark.parametrize("shape", [(1, 5), (5, 1)])
def test_an_opencv_calibration_file_is_read_as_written(tmp_path, name, shape):
    path = _storage(tmp_path / name, K, np.reshape(DISTORTION, shape))
    text = path.read_text()
    assert ("opencv-matrix" in text) and (name != "calib.yaml" or text.startswith("%YAML"))
    camera = load_camera(path)
    assert camera.model == "opencv" and (camera.width_px, camera.height_px) == (1920, 1080)
    assert camera.pixel_pitch_m is None  # a pixel model needs none
    np.testing.assert_allclose(np.asarray(camera.camera_matrix), np.array(K))
    np.testing.assert_allclose(camera.distortion, DISTORTION)
    # it projects as OpenCV does
    directions = np.array([[0.1, -0.05, 1.0], [-0.3, 0.2, 1.0]])
    expected, _ = cv2.projectPoints(directions, np.zeros(3), np.zeros(3), np.array(K), np.array(DISTORTION))
    np.testing.assert_allclose(camera.project(directions).pixels, expected.reshape(-1, 2), atol=1e-6)


CLASSIC = """%YAML:1.0
image_width: 1280
image_height: 720
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 9.1e+02, 0., 6.4e+02, 0., 9.1e+02, 3.6e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -0.05, 0.02, 0., 0., 0. ]
"""


def test_an_older_opencv_file_with_its_yaml_1_0_header(tmp_path):
    path = tmp_path / "old.yml"
    path.write_text(CLASSIC)
    camera = load_camera(path)
    assert camera.matrix[0, 0] == 910.0 and camera.distortion == (-0.05, 0.02, 0.0, 0.0, 0.0)


def test_a_fisheye_calibration_and_a_round_trip(tmp_path):
    fisheye = CameraModel("fisheye", 1920, 1080, camera_matrix=[[640.0, 0, 959.5], [0, 640.0, 539.5], [0, 0, 1]],
                          distortion=[0.01, -0.002, 0.0, 0.0])  # fmt: skip
    for name in ("fisheye.yaml", "fisheye.json"):
        written = save_opencv_camera(fisheye, tmp_path / name)
        assert load_camera(written) == fisheye
    four = _storage(tmp_path / "four.yaml", K, [0.01, -0.002, 0.0, 0.0])  # no distortion_model: a pinhole's k1 k2 p1 p2
    assert load_camera(four).model == "opencv"
    tagged = _storage(tmp_path / "tagged.yaml", K, [0.01, -0.002, 0.0, 0.0], model="equidistant")
    assert load_camera(tagged).model == "fisheye"


def test_a_ros_camera_info_is_read(tmp_path):
    info = {"image_width": 640, "image_height": 480, "camera_name": "narrow_stereo",
            "camera_matrix": {"rows": 3, "cols": 3, "data": [525.0, 0.0, 319.5, 0.0, 525.0, 239.5, 0.0, 0.0, 1.0]},
            "distortion_model": "plumb_bob",
            "distortion_coefficients": {"rows": 1, "cols": 5, "data": [0.1, -0.2, 0.0, 0.0, 0.0]},
            "rectification_matrix": {"rows": 3, "cols": 3, "data": [1, 0, 0, 0, 1, 0, 0, 0, 1]},
            "projection_matrix": {"rows": 3, "cols": 4,
                                  "data": [525, 0, 319.5, 0, 0, 525, 239.5, 0, 0, 0, 1, 0]}}  # fmt: skip
    path = tmp_path / "camera_info.yaml"
    path.write_text(yaml.safe_dump(info))
    camera = load_camera(path)
    assert camera.model == "opencv" and camera.matrix[0, 0] == 525.0 and len(camera.distortion) == 5
    for model, expected in (("equidistant", "fisheye"), ("rational_polynomial", "opencv")):
        coefficients = [0.01, 0.0, 0.0, 0.0] if model == "equidistant" else [0.1, -0.2, 0, 0, 0, 0.01, 0, 0]
        path.write_text(yaml.safe_dump({**info, "distortion_model": model,
                                        "distortion_coefficients": {"data": coefficients}}))  # fmt: skip
        assert load_camera(path).model == expected


def test_broken_ecosystem_files_are_refused_naming_the_field(tmp_path):
    singular = _storage(tmp_path / "singular.yaml", [[0.0, 0, 960], [0, 0.0, 540], [0, 0, 1]], DISTORTION)
    with pytest.raises(FileFormatError, match=r"singular\.yaml"):
        load_camera(singular)
    missing = tmp_path / "missing.yaml"
    storage = cv2.FileStorage(str(missing), cv2.FILE_STORAGE_WRITE)
    storage.write("camera_matrix", np.array(K))
    storage.release()
    with pytest.raises(FileFormatError) as caught:
        load_camera(missing)
    assert caught.value.where == "distortion_coefficients"
    broken = tmp_path / "broken.yaml"
    broken.write_text("%YAML:1.0\n---\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: [\n")
    with pytest.raises(FileFormatError, match=r"broken\.yaml"):
        load_camera(broken)
    ros = tmp_path / "ros.yaml"
    ros.write_text(yaml.safe_dump({"image_width": 640, "image_height": 480, "distortion_model": "kannala",
                                   "camera_matrix": {"data": [1, 0, 0, 0, 1, 0, 0, 0, 1]}}))  # fmt: skip
    with pytest.raises(FileFormatError) as caught:
        load_camera(ros)
    assert caught.value.where == "distortion_model"
    ros.write_text(json.dumps({"image_width": 640, "image_height": 480, "camera_matrix": {"data": [1, 0, 0]}}))
    with pytest.raises(FileFormatError) as caught:
        load_camera(ros)
    assert caught.value.where == "camera_matrix.data"


def test_the_camera_check_command_reads_an_opencv_file(capsys, tmp_path):
    path = _storage(tmp_path / "calib.yaml", K, DISTORTION)
    document = run_json(capsys, "camera", "check", str(path))
    assert document["model"] == "opencv"


def test_the_convert_command_writes_either_format(capsys, tmp_path):
    info = tmp_path / "camera_info.yaml"
    info.write_text(yaml.safe_dump({"image_width": 640, "image_height": 480, "distortion_model": "plumb_bob",
                                    "camera_matrix": {"data": [525.0, 0, 319.5, 0, 525.0, 239.5, 0, 0, 1]},
                                    "distortion_coefficients": {"data": [0.1, -0.2, 0, 0, 0]}}))  # fmt: skip
    native = run_json(capsys, "camera", "convert", str(info), "-o", str(tmp_path / "native.yaml"))
    opencv = run_json(capsys, "camera", "convert", str(info), "-o", str(tmp_path / "cv.yaml"), "--opencv")
    assert native["format"] == "optiloc" and opencv["format"] == "opencv"
    assert load_camera(tmp_path / "native.yaml") == load_camera(tmp_path / "cv.yaml") == load_camera(info)
    storage = cv2.FileStorage(str(tmp_path / "cv.yaml"), cv2.FILE_STORAGE_READ)
    assert storage.getNode("camera_matrix").mat()[0, 0] == 525.0 and int(storage.getNode("image_width").real()) == 640
    storage.release()


def test_a_first_camera_from_a_photo_s_exif(capsys, tmp_path):
    from PIL import Image

    def photo(name, **tags):
        exif = Image.Exif()
        ifd = exif.get_ifd(0x8769)
        for key, value in tags.items():
            (exif if key == "orientation" else ifd)[{"orientation": 0x0112, "f35": 0xA405, "f": 0x920A,
                                                     "xres": 0xA20E, "unit": 0xA210}[key]] = value  # fmt: skip
        path = tmp_path / name
        Image.new("L", (4000, 3000)).save(path, exif=exif)
        return path

    document = run_json(capsys, "camera", "from-photo", str(photo("a.jpg", f35=26, orientation=6)), "-o",
                        str(tmp_path / "a.yaml"))  # fmt: skip
    assert document["calibrated"] is False and document["orientation"] == 6
    camera = load_camera(tmp_path / "a.yaml")
    assert (camera.width_px, camera.height_px) == (4000, 3000)
    assert camera.matrix[0, 0] == pytest.approx(26 * 5000 / np.hypot(36, 24)) and camera.matrix[0, 2] == 1999.5
    # focal length and the focal plane's resolution: 4.25 mm at 1000 px per mm
    from optiloc.camera.exif import camera_from_photo

    metric, source = camera_from_photo(photo("b.jpg", f=4.25, xres=1000.0, unit=4))
    assert metric.matrix[1, 1] == pytest.approx(4250.0) and "FocalPlaneXResolution" in source["focal_from"]
    code, _, error = run(capsys, "camera", "from-photo", str(photo("c.jpg")), "-o", str(tmp_path / "c.yaml"))
    assert code == 2 and "no focal length" in error and "c.jpg" in error
    (tmp_path / "d.jpg").write_bytes(b"\xff\xd8 not really a jpeg")
    code, _, error = run(capsys, "camera", "from-photo", str(tmp_path / "d.jpg"), "-o", str(tmp_path / "d.yaml"))
    assert code == 2 and "d.jpg" in error


def test_readme_s_camera_examples_are_valid_camera_files():
    import re
    from pathlib import Path

    from optiloc.camera import camera_from_document

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    section = readme[readme.index("## Camera files") : readme.index("## The Python API")]
    blocks = re.findall(r"```yaml\n(.*?)```", section, flags=re.S)
    models = [camera_from_document(yaml.safe_load(block), "README.md").model for block in blocks]
    assert models == ["thin-lens", "linear", "opencv", "fisheye"]
    fields = set(re.findall(r"^\| `([a-z_]+)`", section, flags=re.M))
    named = {
        name for row in re.findall(r"^\| (`.*?) \|", section, flags=re.M) for name in re.findall(r"`([a-z_]+)`", row)
    }
    from optiloc.camera.model import _CameraFile

    assert named == set(_CameraFile.model_fields) and fields <= named  # every field documented, no other
