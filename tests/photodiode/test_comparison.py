import numpy as np
import pytest

from optiloc.beacons import grid_layout
from optiloc.channel import Room
from optiloc.photodiode import compare_receivers, paper_comparison


def test_corner_cube_errs_more_and_sees_less_than_a_camera():
    """Paper 000: corner cubes about 2.4 deg and 5 cm, cameras about 1 deg and 1.4 cm."""
    beacons = grid_layout(3, 3, 0.5, 1.25, center=(0.5, 0.5))
    cube, camera = compare_receivers(beacons, ((0, 1), (0, 1), (0, 1)), points=120)
    assert cube.bearing_error_rms_deg == pytest.approx(2.4, abs=0.8)
    assert camera.fixes == 120 and cube.fixes < 120 and cube.beacons_seen_mean < 9
    assert cube.beacons_seen_mean < camera.beacons_seen_mean
    assert 0.02 < cube.as_dict()["mean_error_m"] < 0.08
    assert 0.005 < camera.as_dict()["mean_error_m"] < 0.025
    assert cube.as_dict()["mean_error_m"] > camera.as_dict()["mean_error_m"]
    ideal, _ = compare_receivers(beacons, ((0, 1), (0, 1), (0, 1)), points=60, tilt_sigma_deg=0.0, gain_sigma=0.0)
    assert np.median(ideal.errors_m) < 1e-3  # an ideal cube: only photodiode noise


def test_wall_reflections_mislead_the_corner_cube():
    """Light off the walls reaches photodiodes the beacon's direct light misses: beacons outside the
    octant seem to be in it, with wrong AOAs."""
    beacons = grid_layout(3, 3, 0.5, 1.25, center=(1.5, 1.5))
    volume = ((1.0, 2.0), (1.0, 2.0), (0.0, 1.0))
    dry, _ = compare_receivers(beacons, volume, points=40, tilt_sigma_deg=0.0, gain_sigma=0.0)
    wet, _ = compare_receivers(
        beacons, volume, points=40, tilt_sigma_deg=0.0, gain_sigma=0.0, room=Room(3.0, 3.0, 1.25, 0.5)
    )
    assert wet.beacons_seen_mean > dry.beacons_seen_mean
    assert wet.bearing_error_rms_deg > 3 * dry.bearing_error_rms_deg
    assert np.mean(wet.errors_m) > 3 * np.mean(dry.errors_m)


def test_paper_comparison_is_paper_000s_nine_beacons_over_a_cubic_metre():
    """Nine beacons 0.5 m apart, 1.25 m up, in the middle of a 3 x 3 m room; receivers in the cubic
    metre under them; with ``reflectivity`` that room's walls reflect; progress counts to the points."""
    beacons = grid_layout(3, 3, 0.5, 1.25, center=(1.5, 1.5))
    volume = ((1.0, 2.0), (1.0, 2.0), (0.0, 1.0))
    calls: list[tuple[int, int]] = []
    ours = paper_comparison(
        points=15, reflectivity=0.3, rng=4, progress=lambda done, total: calls.append((done, total))
    )
    theirs = compare_receivers(beacons, volume, points=15, room=Room(3.0, 3.0, 1.25, 0.3), rng=4)
    for mine, expected in zip(ours, theirs, strict=True):
        assert mine.as_dict() == expected.as_dict()
        assert np.array_equal(mine.error_vectors_m, expected.error_vectors_m)
    assert calls == [(k, 15) for k in range(1, 16)]
    assert ours[1].fixes == 15  # the camera sees the beacons from everywhere in the volume


def test_three_methods_over_paper_002s_floor():
    """RSS, TDOA and the corner cube on a 1 m grid under the modelled photodiode noise: at 10 MHz of
    bandwidth the phases are too noisy for TDOA; RSS with two LEDs is ambiguous wherever both
    crossings lie in the room, and within a few bounds where it is not; measured values in comments."""
    from optiloc.photodiode import compare_methods, paper_scenario

    result = compare_methods(paper_scenario(), 1.0)
    rows = {row["method"]: row for row in result.as_dict()["methods"]}
    assert list(rows) == ["tdoa", "tdoa+rss", "rss", "corner cube"] and rows["rss"]["points"] == 25
    assert rows["tdoa"]["coverage_ok"] < 0.2 and rows["tdoa"]["median_crb_m"] > 1.0  # 4 %, 21.6 m
    assert rows["rss"]["statuses"].get("ambiguous", 0) >= 10  # 16 of 25
    assert rows["rss"]["median_error_m"] < 5 * rows["rss"]["median_crb_m"]  # 1.0 cm against 0.6 cm
    assert rows["rss"]["mean_error_nearest_m"] < 0.05
    rss_map = result.methods[2]
    ambiguous = rss_map.status == "ambiguous"
    xs, ys = np.meshgrid(result.xs_m, result.ys_m, indexing="xy")
    mirror_inside = (6.0 - ys >= 0.0) & (6.0 - ys <= 5.0) & (6.0 - xs >= 0.0) & (6.0 - xs <= 5.0)
    assert np.all(mirror_inside[ambiguous])  # the mirror across x + y = 6 is in the room wherever ambiguous
