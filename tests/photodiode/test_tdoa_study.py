import math

import numpy as np
import pytest

from optiloc.errors import InputError
from optiloc.photodiode import (
    NoiseSpec,
    error_grid,
    measure_distance_differences,
    paper_scenario,
    parse_noise,
    room_sweep,
    simulate_point,
    with_reflections,
)
from optiloc.solve.tdoa import distance_differences


def test_the_paper_points_fig_4_noise():
    """Paper 002 Fig. 4 at (2.5, 2): with 1 mm distance-difference noise the errors match the
    Cramer-Rao bound and the paper's single estimate (2.4597, 2.0767) is a typical draw."""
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
    assert summary["statuses"]["ambiguous"] == 152  # noise-free, the count is exact: 152 cells see both crossings


def test_the_error_grows_with_the_room():
    rows = room_sweep([1.0, 3.0, 5.0], NoiseSpec("distance", 1e-3), points_per_side=8)
    means = [row["mean_error_nearest_m"] for row in rows]
    assert means[0] < means[1] < means[2]
    assert [row["median_dop"] for row in rows] == pytest.approx([67.0 * s for s in (1, 3, 5)], rel=0.25)


def test_the_grid_and_the_sweep_report_their_progress_against_the_total():
    calls: list[tuple[int, int]] = []
    error_grid(paper_scenario(), 1.0, progress=lambda done, total: calls.append((done, total)))
    assert calls == [(5 * k, 25) for k in range(1, 6)]  # after each row of five cells
    calls.clear()
    room_sweep([1.0, 2.0], None, points_per_side=3, progress=lambda done, total: calls.append((done, total)))
    assert calls == [(3 * k, 18) for k in range(1, 7)]  # both rooms' rows on one count


def test_reflections_bias_the_phases():
    """The multipath the paper neglects: walls reflecting 10 % shift the measured distance differences
    and move the fix by centimetres."""
    clean = simulate_point(paper_scenario(), [2.5, 2.0]).errors_m[0]
    scenario = with_reflections(paper_scenario(reflections=True), 0.1)
    link = scenario.link
    measured = measure_distance_differences(link.signals([2.5, 2.0]), link.sample_rate_hz, link.frequencies_hz)
    exact = distance_differences([2.5, 2.0], scenario.leds_m, scenario.receiver)
    assert np.all(np.abs(measured - exact) > 1e-4)  # 1.1 and 2.1 mm; without walls the chain is good to 5e-9 m
    reflected = simulate_point(scenario, [2.5, 2.0]).errors_m[0]
    assert clean < 1e-6 and reflected > 0.01


def test_the_modelled_photodiode_noise():
    """``photodiode:1``: the shot and thermal noise of the link at each point, and its SNR reported."""
    scenario = paper_scenario()
    result = simulate_point(scenario, [2.5, 2.0], NoiseSpec("photodiode", 1e-3), trials=20, rng=2)
    snr = np.array(result.as_dict()["photodiode_snr_db"])
    assert snr.shape == (2, 2) and np.all((snr > 10.0) & (snr < 30.0))  # 1 W LEDs, 1 cm^2, 10 MHz
    assert result.crb_rms_m == pytest.approx(
        1e-3 * simulate_point(scenario, [2.5, 2.0], NoiseSpec("photodiode", 1.0)).crb_rms_m
    )
    # 0.983 with this seed (20 trials): the fixes follow the bound; the band is +-15 % around that
    assert 0.84 < np.sqrt(np.mean(result.errors_m**2)) / result.crb_rms_m < 1.13


def test_bad_scenarios_points_and_noise_are_refused():
    with pytest.raises(InputError, match="outside the 5 x 5 m room"):
        simulate_point(paper_scenario(), [6.0, 1.0])
    with pytest.raises(InputError, match="through a wall"):
        simulate_point(paper_scenario(), [0.02, 2.5])
    with pytest.raises(InputError, match="does not fit"):
        paper_scenario(length_m=6.0)
    with pytest.raises(InputError, match="KIND:SIGMA"):
        parse_noise("distance")
    with pytest.raises(InputError, match="beyond any receiver"):
        NoiseSpec("signal", 1e300)


def test_amplitudes_tell_the_crossings_apart():
    """RSS-aided TDOA on paper 002's floor grid, noise-free: of the 152 points where two crossings lie
    in the room, the tones' amplitudes choose the true one at every point where they can tell them
    apart (151, measured), exactly; the one left ambiguous the amplitudes cannot tell apart."""
    from optiloc.solve.tdoa import ToneAmplitudes

    scenario = paper_scenario()
    result = error_grid(scenario, amplitudes=True)
    summary = result.summary()
    assert summary["amplitude_choices"] == {"right": 151, "wrong": 0, "undecided": 1}
    assert summary["statuses"] == {"ok": 624, "ambiguous": 1} and summary["max_error_m"] < 1e-6
    link = scenario.link
    iy, ix = np.argwhere(result.choice == "undecided")[0]
    point = np.array([result.xs_m[ix], result.ys_m[iy]])
    fix = simulate_point(scenario, point, amplitudes=True).fixes[0]
    assert fix.status.value == "ambiguous" and "not the 2 that fit them as well" in fix.note
    exact = ToneAmplitudes(
        link.amplitudes_a(point), np.repeat(link.amplitude_sigma_a(link.noise_a(point))[:, None], 2, axis=1),
        link.line_of_sight_gains(), np.full(2, link.order),
    )  # fmt: skip
    other = fix.alternatives[0][:2] if np.linalg.norm(fix.position_m[:2] - point) < 1e-6 else fix.position_m[:2]
    assert exact.misfit(other, link.leds_m, link.receiver) < 10.83  # below the chi-square(1) quantile at 1e-3
    # with 0.1 mm distance-difference noise (amplitudes at the modelled photodiode noise): 139 right, 1 wrong
    noisy = error_grid(scenario, noise=NoiseSpec("distance", 1e-4), amplitudes=True).summary()
    assert noisy["amplitude_choices"]["wrong"] <= 3 and noisy["amplitude_choices"]["right"] >= 130
