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


def _follow(frames, spots_at, window=48, hop=24):
    """Run a tracker over synthetic frames; ``spots_at(frame)`` lists the lit spots' centres."""
    rng = np.random.default_rng(3)
    tracker = Tracker(640, 360, 240.0, ("luma",), window=window, hop=hop)
    windows = []
    for frame in range(frames):
        image = _spot_image((360, 640), spots_at(frame), rng=rng)
        window = tracker.update(FramePlanes(frame, frame / 240.0, image.astype(np.float32)))
        if window is not None:
            windows.append(window)
    return tracker, windows


@pytest.mark.parametrize("speed_px", [3.0, 6.0])
def test_tracks_hold_a_fast_spot_that_speeds_up_and_blinks(speed_px):
    """A receiver starting to move fast: the spot stands still, then within 0.1 s runs at ``speed_px``
    per frame (1.1 and 2.3 m/s at 1 m from the ceiling in the default scene), dark two frames in five."""
    start, ramp = 30, 24

    def where(frame):
        run = float(np.clip(frame - start, 0, ramp))
        travelled = 0.5 * speed_px * run**2 / ramp + speed_px * max(frame - start - ramp, 0)
        return (60.0 + travelled, 150.0 + 0.25 * travelled)

    frames = int(start + ramp + 420 / speed_px)
    tracker, windows = _follow(frames, lambda f: [where(f)] if f % 5 not in (1, 2) else [])
    assert tracker.created == 1  # one track all the way: never lost and found again
    assert len(windows) >= 3 and all(len(window.tracks) == 1 for window in windows)
    steady = [w for w in windows if w.start_index >= start + ramp]
    assert steady
    for window in steady:  # at constant speed the window's centre fit is on the path
        middle = (window.start_index + window.end_index) / 2.0
        assert np.linalg.norm(window.centroids_px[0] - where(middle)) < 0.1


def test_close_spots_keep_their_own_tracks():
    """Two spots 8 px (5.3 PSF sigmas) apart, as far beacons on a wide lens, one lit one frame in three,
    the other steady: two tracks whose sums do not mix (a blob of both at a search is neither's)."""
    steady, blinking = (300.0, 180.0), (308.0, 181.0)
    tracker, windows = _follow(96, lambda f: [steady] + ([blinking] if f % 3 == 0 else []))
    assert tracker.created == 2
    for window in windows:
        assert len(window.tracks) == 2
        order = np.argsort(window.centroids_px[:, 0])
        assert window.centroids_px[order[0]] == pytest.approx(steady, abs=0.1)
        assert window.centroids_px[order[1]] == pytest.approx(blinking, abs=0.1)
        sums = window.series[order, :, 0]
        assert np.ptp(sums[0]) < 0.1 * sums[0].mean()  # the steady one's sum does not blink
        assert sums[1][::3].mean() > 5 * np.abs(np.delete(sums[1], np.s_[::3])).mean()


def test_spot_sizes_scale_with_the_frame():
    """Spots 200 px across on a 1080p frame (defocus, a large LED close by) are found and followed whole; a
    lit panel wider than a quarter of the frame's height is not a spot."""
    rng = np.random.default_rng(4)
    centres = [(600.3, 500.7), (1300.6, 420.2)]
    total = 4e7  # a peak of about 160 values over the background at sigma 40 px: 200 px above threshold
    clean = _spot_image((1080, 1920), centres, sigma=40.0, total=total)
    clean[700:1000, 1400:1750] += 60.0  # a window: 350 x 300 px
    image = clean + rng.normal(0.0, 0.5, clean.shape)
    spots = find_spots(image)
    assert len(spots) == 2 and np.all(spots[:, 0] > 20_000)  # areas; the panel (105,000 px) is left out
    found = sorted(map(tuple, spots[:, 10:12]))
    assert np.allclose(found, sorted(centres), atol=0.05)
    assert len(find_spots(image, ExtractSettings(max_area_px=5000))) == 0  # a fixed 5000 px (before): neither
    # a faint spot 11 px from a bright small one stays a spot of its own: small spots take in no specks
    pair = _spot_image((360, 640), [(200.0, 180.0)], total=200_000.0) + _spot_image((360, 640), [(211.0, 180.0)])
    assert len(find_spots(pair + rng.normal(0.0, 0.5, pair.shape) - 16.0)) == 2
    tracker = Tracker(1920, 1080, 240.0, ("luma",), window=24, hop=24)
    window = None
    for frame in range(24):
        noisy = clean + rng.normal(0.0, 0.5, clean.shape)
        window = tracker.update(FramePlanes(frame, frame / 240.0, noisy.astype(np.float32))) or window
    assert window is not None and len(window.tracks) == 2
    order = np.argsort(window.centroids_px[:, 0])
    assert np.allclose(window.centroids_px[order], sorted(centres), atol=0.05)
    # each box holds its spot (0.04 values per electron), less the Gaussian tail its border counts as
    # background: measured 0.95; a box capped at 60 px (before) held 0.41
    assert np.all(window.series[order, :, 0].mean(axis=1) > 0.7 * 0.04 * total)
