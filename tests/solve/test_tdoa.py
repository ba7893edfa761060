import math

import numpy as np
import pytest

from optiloc.errors import InputError
from optiloc.photodiode import TdoaReceiver
from optiloc.solve import FixStatus
from optiloc.solve.tdoa import (
    distance_differences,
    intersect_conics,
    solve_tdoa,
    tdoa_conic,
    tdoa_covariance,
    tdoa_jacobian,
)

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


def test_the_paper_point_is_exact_noise_free():
    """Paper 002 Fig. 3 at (2.5, 2): the crossing is the receiver; the other lies outside the room."""
    fix = solve_tdoa(distance_differences([2.5, 2.0], LEDS, RECEIVER), LEDS, RECEIVER, room_m=ROOM)
    assert fix.status is FixStatus.OK and np.allclose(fix.position_m, [2.5, 2.0, 0.85], atol=1e-9)
    assert len(fix.alternatives) == 1 and fix.alternatives[0][1] < 0.0  # the other crossing: outside the room


def test_a_prior_picks_the_right_crossing():
    point = np.array([3.1, 2.1])  # in the band where both crossings lie in the room
    d = distance_differences(point, LEDS, RECEIVER)
    fix = solve_tdoa(d, LEDS, RECEIVER, room_m=ROOM, prior_m=point + 0.3)
    assert fix.status is FixStatus.AMBIGUOUS and np.allclose(fix.position_m[:2], point, atol=1e-9)
    other = fix.alternatives[0][:2]
    assert np.allclose(solve_tdoa(d, LEDS, RECEIVER, room_m=ROOM, prior_m=other).position_m[:2], other, atol=1e-9)


def test_bad_tdoa_input_is_refused_or_flagged():
    d = distance_differences([2.5, 2.0], LEDS, RECEIVER)
    fix = solve_tdoa([0.2, d[1]], LEDS, RECEIVER)
    assert fix.status is FixStatus.INCONSISTENT and "no hyperbola" in fix.note and np.isnan(fix.position_m).all()
    with pytest.raises(InputError, match="finite"):
        solve_tdoa([math.nan, 0.0], LEDS, RECEIVER)
    with pytest.raises(InputError, match="above the receiver plane"):
        solve_tdoa(d, LEDS, TdoaReceiver(0.127, 0.0, 3.5))
    assert np.all(np.isinf(tdoa_covariance([3.0, 3.0], LEDS[[0, 0]], RECEIVER, 1e-3)))  # one LED twice: singular


def test_the_tdoa_benchmark_shows_least_squares_missing_crossings():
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


def test_a_receiver_too_short_to_tell_the_hyperbolas_apart_is_singular():
    tiny = TdoaReceiver(1e-7, 0.5, 0.85)
    fix = solve_tdoa(distance_differences([2.5, 2.0], LEDS, tiny), LEDS, tiny, room_m=ROOM)
    assert fix.status is FixStatus.DEGENERATE_GEOMETRY and fix.dop > 1e7


def test_amplitudes_choose_the_crossing():
    """At (3.3, 1.1) two crossings fit the phases; the first was 23 cm off. The amplitudes choose."""
    from optiloc.photodiode import paper_scenario
    from optiloc.solve.tdoa import ToneAmplitudes

    link = paper_scenario().link
    point = np.array([3.3, 1.1])
    measured = distance_differences(point, link.leds_m, link.receiver)
    plain = solve_tdoa(measured, link.leds_m, link.receiver, room_m=(0, 0, 5, 5))
    assert plain.status.value == "ambiguous" and np.linalg.norm(plain.position_m[:2] - point) > 0.2
    sigma = np.full((2, 2), 1e-9)
    for gains in (link.line_of_sight_gains(), None):  # known gains, or one common scale fitted
        tones = ToneAmplitudes(link.amplitudes_a(point), sigma, gains, np.ones(2))
        fix = solve_tdoa(measured, link.leds_m, link.receiver, room_m=(0, 0, 5, 5), amplitudes=tones)
        assert fix.status.value == "ok" and np.linalg.norm(fix.position_m[:2] - point) < 1e-9
        assert "amplitudes chose" in fix.note and fix.amplitude_misfits[0] < 1e-6 < fix.amplitude_misfits[1]
        assert np.linalg.norm(fix.alternatives[0][:2] - plain.position_m[:2]) < 1e-9
    vague = ToneAmplitudes(link.amplitudes_a(point), np.full((2, 2), 1.0), None, np.ones(2))
    unsure = solve_tdoa(measured, link.leds_m, link.receiver, room_m=(0, 0, 5, 5), amplitudes=vague, prior_m=point)
    assert unsure.status.value == "ambiguous" and np.linalg.norm(unsure.position_m[:2] - point) < 1e-9
    with pytest.raises(InputError, match=r"expected \(2, 2\)"):
        solve_tdoa(measured, link.leds_m, link.receiver, room_m=(0, 0, 5, 5),
                   amplitudes=ToneAmplitudes(np.ones((3, 2)), np.ones((3, 2)), None, np.ones(3)))  # fmt: skip
    with pytest.raises(InputError, match="finite and >= 0"):
        ToneAmplitudes(-np.ones((2, 2)), np.ones((2, 2)), None, np.ones(2))
