import math

import numpy as np
import pytest

from optiloc.errors import InputError
from optiloc.photodiode import TdoaLink, measure_distance_differences, phase_difference
from optiloc.solve import FixStatus
from optiloc.solve.tdoa import (
    TdoaReceiver,
    distance_differences,
    intersect_conics,
    solve_tdoa,
    tdoa_conic,
    tdoa_covariance,
    tdoa_jacobian,
)
from optiloc.tdoa_study import NoiseSpec, error_grid, paper_scenario, parse_noise, room_sweep, simulate_point

LEDS = np.array([[2.0, 4.0, 3.0], [4.0, 2.0, 3.0]])
RECEIVER = TdoaReceiver(0.127, math.radians(30.0), 0.85)
ROOM = (0.0, 0.0, 5.0, 5.0)


def test_the_conic_of_eq_10_holds_the_midpoint_and_the_line_of_eq_13():
    rng = np.random.default_rng(0)
    for point in rng.uniform(0.0, 5.0, (20, 2)):
        d = distance_differences(point, LEDS, RECEIVER)
        for i in range(2):
            conic = tdoa_conic(LEDS[i], d[i], RECEIVER)
            h = np.array([*point, 1.0])
            assert abs(h @ conic @ h) < 1e-12 * max(1.0, float(np.abs(conic).max()))
    # D = 0: the straight line x_i cos(theta) + y_i sin(theta) = 0 through the LED's foot
    line = tdoa_conic(LEDS[0], 0.0, RECEIVER)
    for s in (-1.0, 0.5, 2.0):
        x, y = LEDS[0, :2] + s * np.array([-math.sin(RECEIVER.azimuth_rad), math.cos(RECEIVER.azimuth_rad)])
        assert abs(np.array([x, y, 1.0]) @ line @ np.array([x, y, 1.0])) < 1e-12
    assert distance_differences(LEDS[0, :2] + [-0.5, 0.5 * math.sqrt(3)], LEDS, RECEIVER)[0] == pytest.approx(0.0)


def test_two_circles_meet_where_they_should():
    circle = lambda cx, cy, r: np.array([[1, 0, -cx], [0, 1, -cy], [-cx, -cy, cx * cx + cy * cy - r * r]])  # noqa: E731
    points = intersect_conics(circle(0, 0, 1), circle(1, 0, 1))
    assert np.allclose(sorted(map(tuple, points)), [(0.5, -math.sqrt(3) / 2), (0.5, math.sqrt(3) / 2)], atol=1e-9)
    assert len(intersect_conics(circle(0, 0, 1), circle(5, 0, 1))) == 0


def test_the_jacobian_is_the_derivative():
    point = np.array([1.3, 3.1])
    numeric = np.empty((2, 2))
    for k in range(2):
        step = np.eye(2)[k] * 1e-6
        plus = distance_differences(point + step, LEDS, RECEIVER)
        minus = distance_differences(point - step, LEDS, RECEIVER)
        numeric[:, k] = (plus - minus) / 2e-6
    assert np.allclose(tdoa_jacobian(point, LEDS, RECEIVER), numeric, atol=1e-8)


def test_the_paper_point_and_its_fig_4_noise():
    """Paper 002 Figs. 3-4 at (2.5, 2): exact noise-free; with 1 mm distance-difference noise the errors
    match the Cramer-Rao bound and the paper's single estimate (2.4597, 2.0767) is a typical draw."""
    fix = solve_tdoa(distance_differences([2.5, 2.0], LEDS, RECEIVER), LEDS, RECEIVER, room_m=ROOM)
    assert fix.status is FixStatus.OK and np.allclose(fix.position_m, [2.5, 2.0, 0.85], atol=1e-9)
    assert len(fix.alternatives) == 1 and fix.alternatives[0][1] < 0.0  # the other crossing: outside the room
    result = simulate_point(paper_scenario(), [2.5, 2.0], NoiseSpec("distance", 1e-3), trials=300, rng=1)
    errors = result.errors_m
    assert np.all(np.isfinite(errors))
    assert np.sqrt(np.mean(errors**2)) == pytest.approx(result.crb_rms_m, rel=0.15)
    paper_error = math.hypot(2.5 - 2.4597, 2.0 - 2.0767)
    assert 0.2 < np.mean(errors < paper_error) < 0.8
    for kind in ("phase", "time"):  # the other readings of "1e-3" are far off the paper's 8.7 cm
        sigma = simulate_point(paper_scenario(), [2.5, 2.0], NoiseSpec(kind, 1e-3)).crb_rms_m
        assert sigma > 20 * paper_error


def test_noise_free_the_exact_solver_recovers_every_grid_point():
    """Fig. 6's grid without noise: the intersection nearest the truth is the truth to < 1e-6 m at every
    point; where two crossings lie in the room the fix says ``ambiguous``."""
    result = error_grid(paper_scenario(), 0.2)
    summary = result.summary()
    assert summary["points"] == 625 and set(summary["statuses"]) <= {"ok", "ambiguous"}
    assert summary["max_error_nearest_m"] < 1e-6
    ok = result.status == "ok"
    assert np.all(result.errors_m[ok] < 1e-6)
    assert 0 < summary["statuses"]["ambiguous"] < 625


def test_a_prior_picks_the_right_crossing():
    point = np.array([3.1, 2.1])  # in the band where both crossings lie in the room
    d = distance_differences(point, LEDS, RECEIVER)
    fix = solve_tdoa(d, LEDS, RECEIVER, room_m=ROOM, prior_m=point + 0.3)
    assert fix.status is FixStatus.AMBIGUOUS and np.allclose(fix.position_m[:2], point, atol=1e-9)
    other = fix.alternatives[0][:2]
    assert np.allclose(solve_tdoa(d, LEDS, RECEIVER, room_m=ROOM, prior_m=other).position_m[:2], other, atol=1e-9)


def test_the_error_grows_with_the_room():
    rows = room_sweep([1.0, 3.0, 5.0], NoiseSpec("distance", 1e-3), points_per_side=8)
    means = [row["mean_error_nearest_m"] for row in rows]
    assert means[0] < means[1] < means[2]
    assert [row["median_dop"] for row in rows] == pytest.approx([67.0 * s for s in (1, 3, 5)], rel=0.25)


@pytest.mark.parametrize("method", ["xcorr", "iq"])
def test_the_signal_chain_measures_the_distance_differences(method):
    link = TdoaLink(LEDS, np.array([1e6, 2e6]), RECEIVER)
    exact = distance_differences([1.7, 3.3], LEDS, RECEIVER)
    measured = measure_distance_differences(link.signals([1.7, 3.3]), link.sample_rate_hz, link.frequencies_hz, method)
    assert np.allclose(measured, exact, atol=5e-9)
    noise = link.noise_a([1.7, 3.3])  # shot and thermal noise of a 1 cm^2 photodiode, 1 W LEDs
    draws = [
        measure_distance_differences(
            link.signals([1.7, 3.3], noise_a=noise, rng=k), link.sample_rate_hz, link.frequencies_hz, method
        )
        - exact
        for k in range(60)
    ]
    predicted = link.phase_sigma_rad([1.7, 3.3], noise) * 299_792_458.0 / (2 * math.pi * link.frequencies_hz)
    ratio = np.std(draws, axis=0) / predicted  # the bound, and what the windows and the edges cost
    assert np.all((ratio > 0.75) & (ratio < 2.0))


def test_reflections_bias_the_phases():
    """The multipath the paper neglects: walls reflecting 10 % move the fix by centimetres."""
    clean = simulate_point(paper_scenario(), [2.5, 2.0]).errors_m[0]
    from optiloc.tdoa_study import with_reflections

    reflected = simulate_point(with_reflections(paper_scenario(reflections=True), 0.1), [2.5, 2.0]).errors_m[0]
    assert clean < 1e-6 and reflected > 0.01


def test_bad_tdoa_input_is_refused_or_flagged():
    d = distance_differences([2.5, 2.0], LEDS, RECEIVER)
    fix = solve_tdoa([0.2, d[1]], LEDS, RECEIVER)
    assert fix.status is FixStatus.INCONSISTENT and "no hyperbola" in fix.note and np.isnan(fix.position_m).all()
    with pytest.raises(InputError, match="finite"):
        solve_tdoa([math.nan, 0.0], LEDS, RECEIVER)
    with pytest.raises(InputError, match="L must be > 0"):
        TdoaReceiver(0.0, 0.0, 0.85)
    with pytest.raises(InputError, match="above the receiver plane"):
        solve_tdoa(d, LEDS, TdoaReceiver(0.127, 0.0, 3.5))
    with pytest.raises(InputError, match="below half"):
        TdoaLink(LEDS, np.array([1e6, 2e6]), RECEIVER, sample_rate_hz=4e6)
    with pytest.raises(InputError, match="outside the 5 x 5 m room"):
        simulate_point(paper_scenario(), [6.0, 1.0])
    with pytest.raises(InputError, match="does not fit"):
        paper_scenario(length_m=6.0)
    with pytest.raises(InputError, match="NaN"):
        phase_difference(np.array([1.0, math.nan] * 50), np.ones(100), 1e6, 1e5)
    with pytest.raises(InputError, match="KIND:SIGMA"):
        parse_noise("distance")
    assert np.all(np.isinf(tdoa_covariance([3.0, 3.0], LEDS[[0, 0]], RECEIVER, 1e-3)))  # one LED twice: singular


def test_the_tdoa_benchmark_compares_on_the_same_points():
    from optiloc.bench import run_benchmarks

    rows = {row.name: row for row in run_benchmarks(1, ["tdoa"])}
    among = rows["tdoa true crossing among the answers, 100 points"]
    assert among.value == 1.0 and among.baseline < 1.0  # least squares from one start misses crossings
    assert rows["tdoa single fix, 2 LEDs"].unit == "us"


def test_points_on_the_straight_lines_of_eq_13():
    """Where one LED's D is (nearly) 0 its conic is (nearly) a double line: the crossing is still found."""
    rng = np.random.default_rng(4)
    across = np.array([-math.sin(RECEIVER.azimuth_rad), math.cos(RECEIVER.azimuth_rad)])
    points = [LEDS[i, :2] + s * across + rng.uniform(-1e-4, 1e-4, 2) for i in (0, 1) for s in np.linspace(-4, 4, 81)]
    points = [p for p in points if np.all((p >= 0.0) & (p <= 5.0))]
    points += [np.array([3.905, 0.70044]), np.array([3.5, 1.40192379]), np.array([3.04330129757, 2.19048608771])]
    assert len(points) > 60
    for point in points:
        fix = solve_tdoa(distance_differences(point, LEDS, RECEIVER), LEDS, RECEIVER, room_m=ROOM)
        assert fix.status.has_position
        assert min(np.linalg.norm(c[:2] - point) for c in (fix.position_m, *fix.alternatives)) < 1e-6
    on_wall = solve_tdoa(distance_differences([5.0, 1.0], LEDS, RECEIVER), LEDS, RECEIVER, room_m=ROOM)
    assert on_wall.status is not FixStatus.OUT_OF_BOUNDS  # a midpoint on the wall is in the room


def test_singular_receivers_and_physical_limits():
    tiny = TdoaReceiver(1e-7, 0.5, 0.85)
    fix = solve_tdoa(distance_differences([2.5, 2.0], LEDS, tiny), LEDS, tiny, room_m=ROOM)
    assert fix.status is FixStatus.DEGENERATE_GEOMETRY and fix.dop > 1e7
    with pytest.raises(InputError, match="wrap their phase difference"):
        TdoaLink(LEDS, np.array([1e9, 1.3e9]), TdoaReceiver(0.5, 0.0, 0.85), sample_rate_hz=1e10, duration_s=1e-6)
    with pytest.raises(InputError, match="through a wall"):
        simulate_point(paper_scenario(), [0.02, 2.5])
    with pytest.raises(InputError, match="beyond any receiver"):
        NoiseSpec("signal", 1e300)


def test_the_modelled_photodiode_noise():
    """``photodiode:1``: the shot and thermal noise of the link at each point, and its SNR reported."""
    scenario = paper_scenario()
    result = simulate_point(scenario, [2.5, 2.0], NoiseSpec("photodiode", 1e-3), trials=20, rng=2)
    snr = np.array(result.as_dict()["photodiode_snr_db"])
    assert snr.shape == (2, 2) and np.all((snr > 10.0) & (snr < 30.0))  # 1 W LEDs, 1 cm^2, 10 MHz
    assert result.crb_rms_m == pytest.approx(
        1e-3 * simulate_point(scenario, [2.5, 2.0], NoiseSpec("photodiode", 1.0)).crb_rms_m
    )
    assert 0.3 < np.sqrt(np.mean(result.errors_m**2)) / result.crb_rms_m < 3.0
