import math

import numpy as np
import pytest

from optiloc.beacons import BeaconMap, grid_layout
from optiloc.errors import InputError
from optiloc.ids import (
    PAPER_FIG4,
    Code,
    DecodeStatus,
    alias_frequency,
    capacity,
    code_table,
    decode_series,
    decode_stripes,
    enumerate_codes,
    fit_paper_fig4,
    plan_frequencies,
    simulate_series,
    stripe_spot,
)
from optiloc.ids.codes import hamming
from optiloc.ids.roc import rolling_rates, temporal_rates


def test_capacity_both_ways():
    assert capacity(2, 3) == {"every-colour": 27, "at-least-one": 63}
    assert capacity(1, 3) == {"every-colour": 1, "at-least-one": 7}
    for nf in range(1, 4):
        for nc in range(1, 4):
            counts = capacity(nf, nc)
            assert (
                len(enumerate_codes([float(k + 1) for k in range(nf)], ("a", "b", "c")[:nc], "every-colour"))
                == counts["every-colour"]
            )
            assert (
                len(enumerate_codes([float(k + 1) for k in range(nf)], ("a", "b", "c")[:nc])) == counts["at-least-one"]
            )


def test_paper_fig4_aliases():
    aliases = alias_frequency([f for f, _ in PAPER_FIG4], 240.0)
    for alias, (_, peak) in zip(aliases, PAPER_FIG4, strict=True):
        assert abs(alias - peak) <= 3.0
    fit = fit_paper_fig4()
    assert fit.best_fps == 240.0
    assert fit.fps_for_each == (240.0, 239.0, 241.0)
    assert alias_frequency(500.0, 240.0) == pytest.approx(20.0)
    with pytest.raises(InputError, match="frame rate"):
        alias_frequency(70.0, 0.0)


def _plan_holds_its_constraints(plan):
    bins = np.array(plan.alias_bins)
    half = plan.frames // 2
    assert np.all(np.array(plan.frequencies) >= plan.flicker_floor_hz)
    assert np.all((bins >= plan.guard_bins) & (bins <= half - plan.guard_bins))
    distances = np.abs(bins[:, None] - bins[None, :]) + np.eye(len(bins), dtype=int) * 99
    assert distances.min() >= plan.guard_bins
    for f in plan.frequencies:
        for other in bins[bins != plan.alias_bins[plan.frequencies.index(f)]]:
            assert all(abs(h - other) >= plan.guard_bins for h in plan.harmonic_bins(f))
    codes = plan.codes
    assert len(codes) == plan.beacons_requested
    assert min(hamming(a, b) for i, a in enumerate(codes) for b in codes[i + 1 :]) >= plan.min_distance


def test_default_plan_for_nine_beacons():
    plan = plan_frequencies(240.0, 9)
    assert plan.frames == 120 and plan.bin_hz == 2.0
    assert len(plan.frequencies) == 2
    _plan_holds_its_constraints(plan)
    beacons = plan.assign(grid_layout(3, 3, 0.5, 1.25))
    assert len(code_table(beacons)) == 9


@pytest.mark.parametrize(
    "options",
    [
        {"colours": 1},
        {"colours": 1, "waveform": "square"},
        {"colours": 2, "window_s": 0.25},
        {"scheme": "every-colour"},
    ],
)
def test_plans_hold_their_constraints(options):
    _plan_holds_its_constraints(plan_frequencies(240.0, 9, **options))


def test_under_sampling_when_the_band_below_nyquist_is_full():
    plan = plan_frequencies(60.0, 100, colours=1, window_s=1.0, max_frequency_hz=200.0)
    _plan_holds_its_constraints(plan)
    assert any(f > 30.0 for f in plan.frequencies)  # above Nyquist: recognised by its alias


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"fps": 240.0, "beacons": 9, "max_frequency_hz": 60.0}, "below the flicker floor"),
        ({"fps": 100.0, "beacons": 20, "colours": 1, "max_frequency_hz": 75.0}, "only"),
        ({"fps": 0.0, "beacons": 9}, "frame rate"),
        ({"fps": 240.0, "beacons": 9, "window_s": 0.01}, "frames"),
    ],
)
def test_impossible_plans_say_why(options, message):
    with pytest.raises(InputError, match=message):
        plan_frequencies(**options)


def test_colliding_codes_and_bad_codes():
    beacons = BeaconMap(["A", "B"], [[0, 0, 1], [1, 0, 1]], {"A": {"red": [70.0]}, "B": {"red": [70.0]}})
    with pytest.raises(InputError, match="same code"):
        code_table(beacons)
    with pytest.raises(InputError, match="all colours DC"):
        Code(("red",), ((),))
    with pytest.raises(InputError, match="no identifier code"):
        code_table(BeaconMap(["A"], [[0, 0, 1]]))
    plan = plan_frequencies(240.0, 2)
    stray = BeaconMap(["A", "B"], [[0, 0, 1], [1, 0, 1]], {"A": {"red": [50.0]}, "B": {"blue": [plan.frequencies[0]]}})
    with pytest.raises(InputError, match="beacon A: code uses 50 Hz, not among the plan's"):
        plan.table(stray)
    with pytest.raises(InputError, match="beacon A: code: unknown colour"):
        code_table(BeaconMap(["A"], [[0, 0, 1]], {"A": {"ultraviolet": [70.0]}}))


@pytest.fixture(scope="module")
def nine():
    plan = plan_frequencies(240.0, 9)
    return plan, code_table(plan.assign(grid_layout(3, 3, 0.5, 1.25)))


def test_temporal_decoder_at_10_db(nine):
    """Issue 4: default plan, 0.5 s window, SNR >= 10 dB: >= 99.9 % correct over >= 10^4 decodes."""
    plan, table = nine
    rng = np.random.default_rng(4)
    correct = confident_wrong = total = 0
    for code, beacon in table.items():
        decodes = decode_series(simulate_series(code, plan, snr_db=10.0, count=1200, rng=rng), plan, table)
        total += len(decodes)
        correct += sum(d.beacon_id == beacon for d in decodes)
        confident_wrong += sum(d.confident and d.beacon_id != beacon for d in decodes)
    assert total >= 10_000
    assert correct / total >= 0.999
    assert confident_wrong == 0


def test_temporal_decoder_never_guesses(nine):
    plan, table = nine
    rng = np.random.default_rng(5)
    noise = 10.0 + rng.normal(0.0, 1.0, size=(200, plan.frames, 3))
    assert all(d.status is not DecodeStatus.OK for d in decode_series(noise, plan, table))
    flat = np.full((plan.frames, 3), 7.0)
    assert decode_series(flat, plan, table)[0].status is DecodeStatus.UNKNOWN
    weak = decode_series(simulate_series(next(iter(table)), plan, snr_db=-12.0, count=500, rng=rng), plan, table)
    assert not any(d.confident and d.beacon_id != table[next(iter(table))] for d in weak)
    gap = simulate_series(next(iter(table)), plan, snr_db=10.0, rng=rng)[0]
    gap[10, 1] = np.nan
    with pytest.raises(InputError, match="gap"):
        decode_series(gap, plan, table)
    with pytest.raises(InputError, match="expected shape"):
        decode_series(np.zeros((plan.frames - 1, 3)), plan, table)


def test_rolling_shutter_decoder():
    identifiers = {2000.0: "A", 2600.0: "B", 3200.0: "C"}
    for frequency, name in identifiers.items():
        image = stripe_spot((81, 81), (40.3, 39.7), 10.0, frequency, 30_000.0, rng=7)
        decode = decode_stripes(image, 30_000.0, identifiers)
        assert decode.status is DecodeStatus.OK and decode.beacon_id == name
        assert abs(decode.residual_hz) < 0.05 * frequency
        assert decode.stripes > 2.0
    few = decode_stripes(stripe_spot((41, 41), (20, 20), 4.0, 2000.0, 30_000.0, rng=8), 30_000.0, identifiers)
    assert few.status is DecodeStatus.UNKNOWN  # under two stripes: no decision
    columns = stripe_spot((81, 81), (40, 40), 10.0, 2600.0, 30_000.0, rng=9).T
    assert decode_stripes(columns, 30_000.0, identifiers, readout="columns").beacon_id == "B"


def test_identification_rates_are_measured():
    temporal = temporal_rates(snr_db=(-15.0, 10.0), windows_s=(0.5,), trials=90)
    assert temporal[0].correct_rate < 0.5 < temporal[1].correct_rate
    assert all(row.wrong_confident == 0 for row in temporal)
    rolling = rolling_rates(stripes=(0.5, 6.0), trials=40)
    assert rolling[0].correct == 0 and rolling[1].correct_rate > 0.9
    assert math.isclose(rolling[1].correct_rate + rolling[1].error_rate + rolling[1].no_id / rolling[1].trials, 1.0)
