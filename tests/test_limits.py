"""The stated limits of every input (README, "Limits"): each refused with a clear error."""

import cv2
import numpy as np
import pytest

from optiloc._files import MAX_TEXT_BYTES
from optiloc._validate import MAX_SIDE_PX
from optiloc.beacons import BeaconMap, load_beacons
from optiloc.beacons.map import MAX_BEACONS, MapEntryError
from optiloc.camera.model import camera_from_document
from optiloc.errors import FileFormatError
from optiloc.scene import MAX_FPS, MAX_SCENE_S, default_scene
from optiloc.video import VideoError, open_video


def test_a_text_input_over_its_limit_is_refused_unread(tmp_path):
    huge = tmp_path / "beacons.csv"
    with huge.open("wb") as file:
        file.truncate(MAX_TEXT_BYTES + 1)  # sparse: nothing is written, nothing need be read
    with pytest.raises(FileFormatError, match="limited to 256 MiB") as caught:
        load_beacons(huge)
    assert caught.value.path == str(huge)


def test_a_map_holds_at_most_a_million_beacons():
    count = MAX_BEACONS + 1
    positions = np.column_stack([np.arange(count, dtype=float) * 1e-3, np.zeros(count), np.ones(count)])
    with pytest.raises(MapEntryError, match="at most"):
        BeaconMap([f"B{k}" for k in range(count)], positions)


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"trajectory": [{"position_m": [0, 0, 0], "hold_s": 1e308}]}, "hold_s"),
        ({"trajectory": [{"position_m": [0, 0, 0], "hold_s": MAX_SCENE_S}, {"position_m": [0, 0, 0], "hold_s": 1}]},
         "trajectory"),
        ({"identification": {"window_s": 1e9}}, "window_s"),
        ({"fps": MAX_FPS * 10}, "fps"),
    ],
)  # fmt: skip
def test_a_scene_beyond_its_limits_is_refused(changes, field):
    with pytest.raises(FileFormatError, match=field):
        default_scene(**changes)


def test_a_camera_or_a_frame_larger_than_the_largest_side_is_refused(tmp_path):
    document = {"model": "opencv", "width_px": MAX_SIDE_PX + 1, "height_px": 100, "pixel_pitch_m": 1e-6,
                "camera_matrix": [[100.0, 0.0, 50.0], [0.0, 100.0, 50.0], [0.0, 0.0, 1.0]]}  # fmt: skip
    with pytest.raises(FileFormatError, match="width_px"):
        camera_from_document(document, "cam.yaml")
    photo = tmp_path / "wide.png"
    cv2.imwrite(str(photo), np.zeros((1, MAX_SIDE_PX + 1), dtype=np.uint8))
    with pytest.raises(VideoError, match=f"at most {MAX_SIDE_PX} px"):
        open_video(photo)


def test_a_distortion_that_would_overflow_is_refused_and_a_large_one_warns_of_nothing():
    import warnings

    from optiloc.camera import angular_sigma

    base = {"model": "opencv", "width_px": 640, "height_px": 480, "pixel_pitch_m": 2e-6,
            "camera_matrix": [[500.0, 0.0, 320.0], [0.0, 500.0, 240.0], [0.0, 0.0, 1.0]]}  # fmt: skip
    with pytest.raises(FileFormatError, match="distortion"):
        camera_from_document({**base, "distortion": [1e300, 0, 0, 0, 0]}, "cam.yaml")
    camera = camera_from_document({**base, "distortion": [1e6, 0, 0, 0, 1e6]}, "cam.yaml")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the fuzzer's finding: overflow warnings on stderr
        sigma = angular_sigma(camera, np.radians([0.5, 10.0, 30.0]), 0.3)
    assert sigma.isotropic_rad.shape == (3,)
