"""Photos as real phones take them: the renderer draws them, the photo front end reads them."""

import dataclasses
import itertools
import math

import numpy as np
import pytest

from optiloc.beacons import BeaconMap
from optiloc.camera.exif import camera_from_photo
from optiloc.errors import FileFormatError, InputError
from optiloc.geometry import global_to_body, unit_vectors
from optiloc.ids import measure_stripes
from optiloc.locate import locate_image
from optiloc.photo import bridge_rows, row_rate_scale
from optiloc.render import Renderer, exposure_mean
from optiloc.scene import _embedded, load_scene
from optiloc.video import VideoWriter


def _phone(**changes):
    return _embedded("phone-photo", **changes)


def _photo(scene, path, quality=None):
    frame = Renderer(scene).frame(0)
    camera = scene.true_camera
    with VideoWriter(path, scene.fps, camera.width_px, camera.height_px, colour="rgb",
                     quality=quality or scene.sensor.jpeg_quality) as writer:  # fmt: skip
        writer.write(frame.image)
    return frame


@pytest.mark.parametrize("duty", [0.2, 0.5, 0.8])
def test_the_square_wave_of_any_duty_cycle_is_averaged_exactly(duty):
    rng = np.random.default_rng(3)
    starts = rng.uniform(-20.0, 20.0, 40)
    ends = starts + rng.uniform(0.0, 9.0, 40)

    def average(a, b):  # a midpoint sum on a fine grid: within 2 / 200_000 per switching edge
        if b == a:
            return 1.0 if np.mod(a, 2 * math.pi) < 2 * math.pi * duty else -1.0
        x = a + (b - a) * (np.arange(200_000) + 0.5) / 200_000
        return float(np.where(np.mod(x, 2 * math.pi) < 2 * math.pi * duty, 1.0, -1.0).mean())

    numeric = [average(a, b) for a, b in zip(starts, ends, strict=True)]
    np.testing.assert_allclose(exposure_mean("square", starts, ends, duty), numeric, atol=1e-4)
    # a whole period averages to the duty cycle's offset, 2 d - 1
    assert exposure_mean("square", np.array([0.3]), np.array([0.3 + 2 * math.pi]), duty)[0] == pytest.approx(
        2 * duty - 1
    )


def test_a_round_led_is_drawn_as_its_projected_disc():
    scene = _phone(sensor={"vignetting": [0.0, 0.0, 0.0], "ambient_e_per_s": 0.0}, distractors=[], reflections=[],
                   identification={"depth": 0.01})  # fmt: skip
    renderer = Renderer(scene, noise=False)
    frame = renderer.frame(0)
    image = frame.image.astype(np.float64).sum(axis=2) - 3 * float(renderer.flat_level)
    truth = frame.truth
    for b in np.flatnonzero(truth.visible):
        u, v = truth.pixels_px[b]
        box = image[round(v) - 200 : round(v) + 201, round(u) - 200 : round(u) + 201]
        lit = box > 0.5 * box.max()
        distance = np.linalg.norm(scene.beacons.positions[b] - truth.position_m)
        focal = scene.camera.camera_matrix[0][0]
        # the disc seen at an angle: its area shrinks with the cosine of the view off its axis
        body = unit_vectors(global_to_body(truth.rotation, scene.beacons.positions[b] - truth.position_m))
        slant = abs(unit_vectors(scene.beacons.positions[b] - truth.position_m)[2])
        expected = math.pi * (focal * 0.06 / distance) ** 2 * slant / body[2] ** 3
        assert lit.sum() == pytest.approx(expected, rel=0.08)
        rows, cols = np.nonzero(lit)
        # the outline's centroid is the centre's projection up to the perspective term, f (r / d)^2
        assert abs(cols.mean() + round(u) - 200 - u) < 3.0 and abs(rows.mean() + round(v) - 200 - v) < 3.0


def test_distractors_reflections_and_vignetting_are_drawn():
    scene = _phone()
    renderer = Renderer(scene, noise=False)
    frame = renderer.frame(0)
    luma = frame.image.astype(np.float64).mean(axis=2)
    # the window: a saturated quadrilateral; its projected cells cover pixels at the image's top value
    cells = renderer._rectangle(scene.distractors[0], frame.truth.position_m, frame.truth.rotation)
    centre = np.mean(np.concatenate(cells), axis=0)
    assert luma[round(centre[1]), round(centre[0])] == 255
    # the reflection of L1 in the window's wall: where its mirror image projects, a third of its light
    point, normal = np.array([-0.3, 0.0, 0.0]), np.array([1.0, 0.0, 0.0])
    source = scene.beacons.positions[0]
    image = source - 2 * np.dot(source - point, normal) * normal
    pixel = scene.true_camera.project(global_to_body(frame.truth.rotation, image - frame.truth.position_m)).pixels
    patch = luma[round(pixel[1]) - 20 : round(pixel[1]) + 21, round(pixel[0]) - 20 : round(pixel[0]) + 21]
    assert patch.max() > luma[5, 2000] + 50
    # vignetting: the background falls off by 1 - 0.35 r^2 towards a corner (r = 1 there)
    dark = renderer._vignetting(np.array([0, 1499]), np.array([0, 1999]))
    assert dark[0, 0] == pytest.approx(1 - 0.35 * (math.hypot(1999.5, 1499.5) / 2500.0) ** 2, rel=1e-6)
    assert dark[1, 1] == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("duty", [0.2, 0.8])
def test_a_pwm_spot_is_read_at_its_fundamental_not_a_harmonic(duty):
    rows, cols = np.mgrid[0:260, 0:260].astype(np.float64)
    disc = ((rows - 130) ** 2 + (cols - 130) ** 2 <= 110**2).astype(np.float64)
    rate, frequency = 47500.0, 2000.0
    phase = np.mod(frequency * rows / rate + 0.3, 1.0)
    pwm = np.where(phase < duty, 1.0, 0.05)
    patch = np.minimum(disc * pwm * 300.0, 200.0) + np.random.default_rng(1).normal(0, 1.0, disc.shape)
    found = measure_stripes(patch, rate, (1000.0, 6000.0))
    assert found.detected and found.frequency_hz == pytest.approx(frequency, rel=0.01)
    flat = np.minimum(disc * 300.0, 200.0)  # an unmodulated, clipped lamp: no stripes
    assert not measure_stripes(flat, rate, (1000.0, 6000.0)).detected


def test_one_row_rate_scale_is_found_over_all_spots():
    rng = np.random.default_rng(5)
    nominal = np.array([2000.0, 2500.0, 3000.0, 3500.0, 4000.0])
    for truth in (0.981, 1.0, 1.019):
        led = nominal * (1 + rng.uniform(-0.03, 0.03, 5))
        measured = led / truth  # read at the file's row rate: every frequency off by the same factor
        scale, mapped = row_rate_scale(measured, nominal, 0.02, 0.03)
        assert mapped == 5 and scale == pytest.approx(truth, abs=0.015)
    assert row_rate_scale(np.array([]), nominal, 0.02, 0.03) == (1.0, 0)
    # the longest dark stretch: a period at the slowest clock and fastest rate
    assert bridge_rows(47500.0, 2000.0, 0.02, 0.03) == math.ceil(47500 * 1.02 / (2000 * 0.97)) + 1


@pytest.mark.parametrize(
    "changes",
    [
        {},
        {"identification": {"duty_cycle": 0.2, "frequency_error_fraction": 0.03},
         "calibration_error": {"row_rate_scale": 1.02}},
        {"identification": {"duty_cycle": 0.8}, "calibration_error": {"row_rate_scale": 0.985}, "seed": 4},
    ],
    ids=["phone-photo", "duty-0.2-offsets-3%-rate+2%", "duty-0.8-rate-1.5%"],
)  # fmt: skip
def test_a_phone_jpeg_names_every_beacon_in_view_and_rejects_the_reflection(tmp_path, changes):
    scene = _phone(**changes)
    frame = _photo(scene, tmp_path / "photo.jpg")
    located = locate_image(tmp_path / "photo.jpg", scene.beacons, scene.camera,
                           frequency_tolerance=max(scene.frequency_tolerance, 0.01))  # fmt: skip
    visible = {b for b, seen in zip(scene.beacons.ids, frame.truth.visible, strict=True) if seen}
    assert set(located.identified) == visible and len(visible) == 5
    report = located.photo
    assert report is not None
    # the row rate: one scale over all the stripes, within the LEDs' spread of the true one
    # (five LEDs each up to t off, uniformly: the mean's sigma is t / sqrt(15); 3.3 sigma)
    spread = 3.3 * scene.frequency_tolerance / math.sqrt(15)
    assert report.row_rate_scale == pytest.approx(scene.calibration_error.row_rate_scale, abs=max(spread, 0.004))
    statuses = [spot.status for spot in report.spots]
    assert statuses.count("used") == 5 and statuses.count("rejected") == 1
    rejected = next(spot for spot in report.spots if spot.status == "rejected")
    assert rejected.beacon_id == "L1" and "L1" in located.fix.rejected_ids  # the window glass's mirror image
    window = max(report.spots, key=lambda spot: spot.area_px)
    assert window.beacon_id is None and window.status in ("edge", "no-stripes")
    fix = located.fix
    assert fix.ok
    error = fix.position_m - frame.truth.position_m
    assert np.linalg.norm(error) < 5e-3
    assert float(error @ np.linalg.solve(fix.covariance_m2, error)) < 16.27  # chi-square, 3 dof, 99.9 %


def test_identifiers_closer_than_the_leds_tolerance_are_refused(tmp_path):
    scene = load_scene("phone-photo")
    _photo(scene, tmp_path / "photo.jpg")
    close = BeaconMap(scene.beacons.ids, scene.beacons.positions,
                      {b: {"luma": [2000.0 + 50.0 * k]} for k, b in enumerate(scene.beacons.ids)})  # fmt: skip
    with pytest.raises(InputError, match="closer than the decoder tells apart"):
        locate_image(tmp_path / "photo.jpg", close, scene.camera, frequency_tolerance=0.03)
    # no tolerance given: as far as the spacing allows, which at 50 Hz is not even exact LEDs' share
    located = locate_image(tmp_path / "photo.jpg", close, scene.camera)
    assert located.photo is not None and not located.identified
    assert any(spot.status == "unresolved" and "cannot tell" in spot.reason for spot in located.photo.spots)
    same = BeaconMap(scene.beacons.ids, scene.beacons.positions, {b: {"luma": [2000.0]} for b in scene.beacons.ids})
    with pytest.raises(InputError, match="both have 2000 Hz"):
        locate_image(tmp_path / "photo.jpg", same, scene.camera)
    for bad in (0.0, -5.0, float("nan")):
        codes = {b: {"luma": [bad if k == 0 else 2000.0 + 500 * k]} for k, b in enumerate(scene.beacons.ids)}
        odd = BeaconMap(scene.beacons.ids, scene.beacons.positions, codes)
        with pytest.raises(InputError, match="positive number of Hz"):
            locate_image(tmp_path / "photo.jpg", odd, scene.camera)


def test_a_rendered_jpeg_carries_the_exif_a_first_camera_comes_from(capsys, tmp_path):
    from tests.cli._helpers import run_json

    run_json(capsys, "render", "phone-photo", "-o", str(tmp_path / "photo.jpg"), "--quality", "80")
    camera, source = camera_from_photo(tmp_path / "photo.jpg")
    assert (camera.width_px, camera.height_px) == (4000, 3000) and not source["calibrated"]
    # the 35 mm equivalent is a whole number of millimetres: the focal length comes back within 2 %
    assert camera.camera_matrix is not None and camera.camera_matrix[0][0] == pytest.approx(2900.0, rel=0.02)
    result = run_json(capsys, "locate-image", str(tmp_path / "photo.jpg"), "--scene", "phone-photo")
    assert result["status"] == "ok" and result["identified"] == 5
    assert {spot["status"] for spot in result["spots_found"]} >= {"used", "rejected"}


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"reflections": [{"beacon": "nope", "plane_point_m": [0, 0, 0], "plane_normal": [0, 0, 1],
                           "reflectance": 0.3}]}, "reflections[0].beacon"),
        ({"reflections": [{"beacon": "L1", "plane_point_m": [0, 0, 0], "plane_normal": [0, 0, 0],
                           "reflectance": 0.3}]}, "reflections[0].plane_normal"),
        ({"distractors": [{"centre_m": [0, 0, 2], "size_m": [1, 1], "normal": [1, 0, 0], "along": [2, 0, 0],
                           "radiance_e_per_s": 1e6}]}, "distractors[0].along"),
        ({"identification": {"duty_cycle": 0.99}}, "identification.duty_cycle"),
    ],
)  # fmt: skip
def test_bad_photo_scene_fields_are_named(changes, field):
    with pytest.raises(FileFormatError, match=field.replace("[", r"\[").replace("]", r"\]")):
        _phone(**changes)


@pytest.mark.parametrize(("diameter_m", "statuses"), [(0.006, ("small", "no-stripes")), (0.3, ("used",))])
def test_a_striped_blob_is_one_blob_whatever_its_size(tmp_path, diameter_m, statuses):
    """10 px across (too few stripes to read: listed as such) to 500 px (read and used)."""
    # the same surface brightness: the light grows with the LED's area. The planner refuses a scene of
    # tiny LEDs (their spots cannot separate the frequencies); the photo of one is drawn all the same
    led = {"diameter_m": diameter_m, "flux_e_per_s": 3.0e13 * (diameter_m / 0.12) ** 2}
    if diameter_m < 0.01:
        with pytest.raises(FileFormatError, match="closer than a spot"):
            _phone(led=led)
        scene = dataclasses.replace(_phone(), led=_phone().led.model_copy(update=led))
    else:
        scene = _phone(led=led)
    frame = _photo(scene, tmp_path / "photo.jpg")
    located = locate_image(tmp_path / "photo.jpg", scene.beacons, scene.camera, led_diameter_m=diameter_m,
                           frequency_tolerance=0.01)  # fmt: skip
    assert located.photo is not None
    spots = located.photo.spots
    for b in np.flatnonzero(frame.truth.visible):
        u, v = frame.truth.pixels_px[b]
        holding = [s for s in spots if s.box[0] <= u <= s.box[1] and s.box[2] <= v <= s.box[3]]
        assert len(holding) == 1, (scene.beacons.ids[b], [s.box for s in holding])  # never split by its stripes
        size = max(holding[0].box[1] - holding[0].box[0], holding[0].box[3] - holding[0].box[2]) + 1
        assert (size < 30) if diameter_m < 0.01 else (size > 350)
        assert holding[0].status in statuses, holding[0].reason


def test_the_photo_study_counts_what_it_sees():
    from optiloc.bench.photos import photo_trials

    trials = photo_trials({}, 2, seed=3)
    assert len(trials) == 2
    for trial in trials:
        assert trial.in_view >= 3 and trial.named == trial.in_view and trial.misnamed == 0
        assert trial.locate_s > 0 and trial.read_s > 0
        if trial.status == "ok":
            assert trial.error_m < 5e-3 and trial.nees < 16.27


def test_the_stripe_planner_spaces_for_the_leds_tolerance_and_refuses_what_it_cannot_separate():
    from optiloc.photo import separable_spacing_hz
    from optiloc.scene import stripe_frequencies

    planned = stripe_frequencies(6, 47500.0, 10.0, 4.0, tolerance=0.03)
    extent = 2.0 * 10.0 * math.sqrt(2.0 * math.log(10.0))
    for low, high in itertools.pairwise(planned):
        assert high - low >= separable_spacing_hz(high, extent, 47500.0, 0.03) - 1e-9
        assert high - low >= 47500.0 / extent - 1e-9  # at least a stripe more
    with pytest.raises(FileFormatError, match="closer than a spot"):
        _phone(identification={"frequency_error_fraction": 0.08})
    # a planned scene spaces for its drivers' fixed error too, and its own photos read back
    from optiloc.photo import check_separable
    from optiloc.scene import _embedded

    drifting = _embedded(
        "rolling-photo", identification={"frequency_error_fraction": 0.05, "frequency_error_hz": 200.0}
    )
    assert drifting.camera.row_rate_hz is not None
    check_separable(drifting.identifiers(), extent, drifting.camera.row_rate_hz, drifting.frequency_tolerance)
    # for exact LEDs the plan is a stripe apart, exactly as before: min_stripes + k stripes
    exact = stripe_frequencies(4, 32400.0, 10.0, 4.0)
    assert exact == [(4.0 + k) * 32400.0 / extent for k in range(4)]


def test_an_exif_rotation_is_noted_and_rotated_pixels_are_refused(tmp_path):
    from PIL import Image

    scene = _phone()
    _photo(scene, tmp_path / "photo.jpg")
    with Image.open(tmp_path / "photo.jpg") as image:
        exif = image.getexif()
        exif[0x0112] = 6  # "turn 90 deg clockwise to view": the pixels stay the sensor's
        image.save(tmp_path / "tagged.jpg", quality=95, exif=exif)
        turned = image.transpose(Image.Transpose.ROTATE_270)
        turned.save(tmp_path / "turned.jpg", quality=95)
    located = locate_image(tmp_path / "tagged.jpg", scene.beacons, scene.camera, frequency_tolerance=0.01)
    assert "EXIF orientation 6 (90 deg clockwise) not applied" in located.note and located.fix.ok
    with pytest.raises(InputError, match="turned a quarter"):
        locate_image(tmp_path / "turned.jpg", scene.beacons, scene.camera)


def test_photos_without_a_position_say_why_and_exit_2(capsys, tmp_path):
    from tests.cli._helpers import run

    dark = tmp_path / "dark.jpg"
    scene = load_scene("phone-photo")
    with VideoWriter(dark, 10, 4000, 3000, colour="rgb") as writer:
        writer.write(np.full((3000, 4000, 3), 40, dtype=np.uint8))
    code, out, err = run(capsys, "locate-image", str(dark), "--scene", "phone-photo")
    assert code == 2 and "no position (too_few_beacons): 0 beacon(s)" in err and err.count("\n") == 1
    # only distractors: the LEDs off, the window listed (cut by the edge), nothing used
    unlit = _phone(led={"flux_e_per_s": 1.0})
    _photo(unlit, tmp_path / "window.jpg")
    code, out, err = run(capsys, "locate-image", str(tmp_path / "window.jpg"), "--scene", "phone-photo", "--json")
    assert code == 2 and "no position" in err
    import json

    listed = json.loads(out)["spots_found"]
    assert listed and all(spot["beacon_id"] is None for spot in listed)
    broken = tmp_path / "broken.jpg"
    broken.write_bytes((tmp_path / "window.jpg").read_bytes()[:5000])
    code, _, err = run(capsys, "locate-image", str(broken), "--scene", "phone-photo")
    assert code == 2 and "broken.jpg" in err and err.count("\n") == 1
    assert scene.camera.row_rate_hz == 47500
