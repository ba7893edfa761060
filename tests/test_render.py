import math

import numpy as np
import pytest

from optiloc.ids import decode_stripes
from optiloc.render import Renderer, exposure_mean
from optiloc.scene import load_scene
from tests.scenes import STATIC, small_scene


@pytest.mark.parametrize("waveform", ["sine", "square"])
def test_exposure_mean_is_the_integral(waveform):
    rng = np.random.default_rng(1)
    x0 = rng.uniform(-10, 10, 50)
    x1 = x0 + rng.uniform(0.01, 7.0, 50)
    wave = np.sin if waveform == "sine" else (lambda x: np.sign(np.sin(x)))
    for a, b, mean in zip(x0, x1, exposure_mean(waveform, x0, x1), strict=True):
        grid = np.linspace(a, b, 200_001)
        assert mean == pytest.approx(np.trapezoid(wave(grid), grid) / (b - a), abs=2e-4)
    assert exposure_mean("sine", np.array(0.3), np.array(0.3)) == pytest.approx(math.sin(0.3))


def test_an_ideal_sensor_puts_each_spot_on_its_true_pixel():
    scene = small_scene(trajectory=STATIC[:1])
    renderer = Renderer(scene, noise=False)
    frame = renderer.frame(5)
    image = frame.image.astype(np.float64) - renderer.flat_level
    assert frame.image.shape == (360, 640) and frame.image.dtype == np.uint8
    seen = np.flatnonzero(frame.truth.visible)
    assert len(seen) >= 6
    assert frame.image.max() < 255  # unsaturated: the centroid is the spot's
    for b in seen:
        u, v = frame.truth.pixels_px[b]
        rows, cols = np.mgrid[round(v) - 6 : round(v) + 7, round(u) - 6 : round(u) + 7]
        patch = image[rows, cols]
        assert (patch * cols).sum() / patch.sum() == pytest.approx(u, abs=0.05)
        assert (patch * rows).sum() / patch.sum() == pytest.approx(v, abs=0.05)


def test_frames_are_reproducible_and_noisy_like_the_sensor():
    scene = small_scene(trajectory=STATIC[:1])
    renderer = Renderer(scene)
    a, b = renderer.frame(3).image, Renderer(scene).frame(3).image
    assert np.array_equal(a, b)  # a frame depends on the seed and its index only
    c = renderer.frame(4).image
    corner = (slice(0, 60), slice(0, 120))  # no beacon there
    sensor = scene.sensor
    rng = np.random.default_rng(0)  # a dark pixel drawn directly: Poisson light, read noise, gain, rounding
    electrons = rng.poisson(sensor.ambient_e_per_s * sensor.exposure_s, 400_000) + rng.normal(
        0.0, sensor.read_noise_e, 400_000
    )
    direct = np.clip(np.rint(sensor.black_level_dn + sensor.gain_dn_per_e * electrons), 0, 255)
    samples = np.concatenate([a[corner].ravel(), c[corner].ravel()]).astype(np.float64)
    assert samples.mean() == pytest.approx(direct.mean(), abs=0.01)
    assert samples.std() == pytest.approx(direct.std(), rel=0.03)
    assert not np.array_equal(a[corner], c[corner])


def test_the_modulation_shows_in_the_spot_sums():
    scene = small_scene(trajectory=STATIC[:1])
    renderer = Renderer(scene, noise=False)
    frames = [renderer.frame(k) for k in range(scene.temporal_plan.frames)]
    b = int(np.argmax([f if v else 0 for f, v in zip(frames[0].truth.signal_e, frames[0].truth.visible, strict=True)]))
    u, v = np.round(frames[0].truth.pixels_px[b]).astype(int)
    series = np.array([f.image[v - 6 : v + 7, u - 6 : u + 7].astype(float).sum() for f in frames])
    spectrum = np.abs(np.fft.rfft((series - series.mean()) * np.hanning(len(series))))
    code = scene.beacons.codes[scene.beacons.ids[b]]["luma"]
    strongest = sorted(np.argsort(spectrum)[-2:])
    assert [round(f / scene.temporal_plan.bin_hz) for f in code] == strongest  # its two identifiers, nothing else


def test_a_rolling_shutter_paints_stripes_of_the_identifier():
    scene = load_scene("rolling-photo")
    renderer = Renderer(scene)
    frame = renderer.frame(0)
    identifiers = scene.identifiers()
    by_beacon = {beacon: f for f, beacon in identifiers.items()}
    checked = 0
    for b in np.flatnonzero(frame.truth.visible):
        u, v = np.round(frame.truth.pixels_px[b]).astype(int)
        if not (50 <= u < 1870 and 50 <= v < 1030):
            continue
        patch = frame.image[v - 45 : v + 46, u - 45 : u + 46].astype(float) - renderer.flat_level
        assert scene.camera.row_rate_hz is not None
        decode = decode_stripes(patch, scene.camera.row_rate_hz, identifiers)
        assert decode.beacon_id == scene.beacons.ids[b]
        assert decode.frequency_hz == pytest.approx(by_beacon[scene.beacons.ids[b]], rel=0.02)
        checked += 1
    assert checked >= 5


def test_a_moving_rolling_shutter_images_each_beacon_from_the_pose_at_its_row():
    from dataclasses import replace

    walk = load_scene("walk")
    rolling = replace(walk, sensor=walk.sensor.model_copy(update={"shutter": "rolling"}))
    index = int(2.0 * walk.fps)  # walking, turning
    held, skewed = Renderer(walk, noise=False).truth(index), Renderer(rolling, noise=False).truth(index)
    assert np.allclose(held.position_m, skewed.position_m)  # the truth's pose: the frame's first row's
    shown = held.drawn & skewed.drawn
    assert shown.sum() >= 5
    moved = np.linalg.norm(skewed.pixels_px[shown] - held.pixels_px[shown], axis=1)
    rows = skewed.pixels_px[shown, 1]
    assert moved.max() > 1.0 and moved[rows.argmin()] < moved[rows.argmax()]  # later rows moved further
    camera = rolling.true_camera
    assert camera.row_rate_hz is not None
    for b, (u, v) in zip(np.flatnonzero(shown), skewed.pixels_px[shown], strict=True):
        pose = rolling.trajectory.poses(index / walk.fps + v / camera.row_rate_hz)
        direction = pose.rotations[0].inv().apply(walk.beacons.positions[b] - pose.positions_m[0])
        expected = camera.project(direction / np.linalg.norm(direction)).pixels
        np.testing.assert_allclose([u, v], expected.reshape(2), atol=0.01)  # the row's time fits the row
    # a round LED's outline is drawn from the same pose as its truth (its rim's mean within the perspective term)
    round_leds = replace(rolling, led=walk.led.model_copy(update={"diameter_m": 0.07}))
    renderer = Renderer(round_leds, noise=False)
    truth = renderer.truth(index)
    for emitter in renderer._emitters(truth):
        assert emitter.outline_px is not None
        assert np.linalg.norm(emitter.outline_px.mean(axis=0) - truth.pixels_px[emitter.beacon]) < 0.2  # measured 0.07
