import math

import numpy as np
import pytest
from scipy import special

from optiloc.extract import ExtractSettings, Tracker, background_level, find_spots
from optiloc.video import FramePlanes


def _spot_image(shape, centres, sigma=1.5, total=20_000.0, background=16.0, noise=0.5, rng=None):
    """Gaussian spots integrated over pixels, on a noisy background (pixel values, float)."""
    rows, cols = np.arange(shape[0]), np.arange(shape[1])
    image = np.full(shape, background)
    s = sigma * math.sqrt(2.0)
    for u, v in centres:
        wx = 0.5 * (special.erf((cols + 0.5 - u) / s) - special.erf((cols - 0.5 - u) / s))
        wy = 0.5 * (special.erf((rows + 0.5 - v) / s) - special.erf((rows - 0.5 - v) / s))
        image += total * 0.04 * wy[:, None] * wx[None, :]
    if rng is not None:
        image += rng.normal(0.0, noise, shape)
    return image


def test_spots_are_found_at_their_centroids():
    rng = np.random.default_rng(1)
    centres = [(100.3, 50.7), (400.6, 200.2), (250.0, 120.45)]
    image = _spot_image((360, 640), [*centres, (1.0, 180.0)], rng=rng)  # the last one touches the border
    spots = find_spots(image)
    assert len(spots) == 3
    found = sorted(map(tuple, spots[:, 10:12]))
    for (u, v), (fu, fv) in zip(sorted(centres), found, strict=True):
        assert fu == pytest.approx(u, abs=0.05) and fv == pytest.approx(v, abs=0.05)
    level, noise = background_level(image)
    assert level == pytest.approx(16.0, abs=0.05) and noise == pytest.approx(0.5, rel=0.1)
    assert len(find_spots(_spot_image((360, 640), [], rng=rng))) == 0  # noise alone: no spots


def test_tracks_follow_a_moving_blinking_spot():
    """A spot crossing the image at 1.5 px/frame, dark one frame in four, with a second one still."""
    rng = np.random.default_rng(2)
    settings = ExtractSettings()
    tracker = Tracker(640, 360, 240.0, ("luma",), window=48, hop=24, settings=settings)
    windows = []
    for frame in range(120):
        moving = (100.0 + 1.5 * frame, 180.0 + 0.3 * frame)
        lit = [moving] if frame % 4 != 3 else []
        image = _spot_image((360, 640), [*lit, (500.0, 100.0)], rng=rng)
        window = tracker.update(FramePlanes(frame, frame / 240.0, image.astype(np.float32)))
        if window is not None:
            windows.append(window)
    assert len(windows) == 4
    for window in windows:
        assert len(window.tracks) == 2  # both followed through the whole window, the blink included
        middle = (window.start_index + window.end_index) / 2.0
        expected = np.array([100.0 + 1.5 * middle, 180.0 + 0.3 * middle])
        errors = np.min(np.linalg.norm(window.centroids_px - expected, axis=1))
        assert errors < 0.05
        assert np.min(np.linalg.norm(window.centroids_px - [500.0, 100.0], axis=1)) < 0.05
    assert tracker.created == 2
