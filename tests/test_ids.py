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
            assert all(abs(h - other) >= plan.guard_bins + 1 for h in plan.harmonic_bins(f))  # off its search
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
    plan = plan_frequencies(60.0, 30, colours=1, window_s=1.0, max_frequency_hz=200.0)
    _plan_holds_its_constraints(plan)
    assert any(f > 30.0 for f in plan.frequencies)  # above Nyquist: recognised by its alias


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"fps": 240.0, "beacons": 9, "max_frequency_hz": 60.0}, "not above the flicker floor"),
        ({"fps": 30.0, "beacons": 9}, "default highest identifier"),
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
    rolling = rolling_rates(stripes=(0.0, 0.5, 6.0), trials=40)
    assert rolling[0].wrong <= 1  # unmodulated spots: no stripes, no id
    assert rolling[1].correct == 0 and rolling[2].correct_rate > 0.9


def _series(plan, code, *, snr_db, count, offset_hz=0.0, mixing=None, seed=0):
    """Like simulate_series, but with the LED ``offset_hz`` off its identifiers and optional colour mixing."""
    rng = np.random.default_rng(seed)
    t = np.arange(plan.frames) / plan.fps
    sigma = 1.0 / math.sqrt(2.0 * 10 ** (snr_db / 10.0))
    series = np.full((count, plan.frames, len(plan.colours)), 10.0)
    for c, values in enumerate(code.frequencies):
        for f in values:
            series[:, :, c] += np.sin(2 * math.pi * (f + offset_hz) * t + rng.uniform(0, 2 * math.pi, (count, 1)))
    if mixing is not None:
        series = series @ np.asarray(mixing).T
    return series + rng.normal(0.0, sigma, series.shape)


@pytest.mark.parametrize("offset_hz", [0.3, 0.7])
def test_an_led_off_its_frequency_is_still_read_at_high_snr(nine, offset_hz):
    plan, table = nine
    for code, beacon in table.items():
        decodes = decode_series(_series(plan, code, snr_db=35.0, count=60, offset_hz=offset_hz), plan, table)
        assert all(d.status is DecodeStatus.OK and d.beacon_id == beacon for d in decodes)


def test_colour_crosstalk_never_names_another_beacon(nine):
    plan, table = nine
    leak = [[1.0, 0.08, 0.02], [0.1, 1.0, 0.1], [0.02, 0.12, 1.0]]  # a Bayer sensor's colour mixing
    wrong = named = 0
    for code, beacon in table.items():
        for d in decode_series(_series(plan, code, snr_db=30.0, count=100, offset_hz=0.5, mixing=leak), plan, table):
            named += d.status is DecodeStatus.OK
            wrong += d.status is DecodeStatus.OK and d.beacon_id != beacon
    assert wrong == 0 and named >= 0.99 * 900
    unmixed = decode_series(_series(plan, plan.codes[0], snr_db=30.0, count=20, mixing=leak), plan, table, mixing=leak)
    assert all(d.status is DecodeStatus.OK for d in unmixed)


def test_low_snr_never_gives_a_wrong_ok(nine):
    """Issue 4: never a guess. At -8 to -3 dB per sample most decodes are refused, none is wrong."""
    plan, table = nine
    rng = np.random.default_rng(11)
    for snr in (-8.0, -5.0, -3.0):
        for code, beacon in table.items():
            for d in decode_series(simulate_series(code, plan, snr_db=snr, count=300, rng=rng), plan, table):
                assert d.status is not DecodeStatus.OK or d.beacon_id == beacon


def test_codes_never_contain_each_other_by_default():
    for colours in (1, 2, 3):
        plan = plan_frequencies(240.0, 9, colours=colours)
        assert not plan.nested
        sizes = {sum(len(values) for values in code.frequencies) for code in plan.codes}
        assert len(sizes) == 1
    assert plan_frequencies(240.0, 9, nested=True).nested


@pytest.mark.parametrize("colours", [1, 2])
def test_one_and_two_colour_plans_decode(colours):
    plan = plan_frequencies(240.0, 9, colours=colours)
    table = plan.table(plan.assign(grid_layout(3, 3, 0.5, 1.25)))
    rng = np.random.default_rng(colours)
    for code, beacon in table.items():
        decodes = decode_series(simulate_series(code, plan, snr_db=10.0, count=20, rng=rng), plan, table)
        assert all(d.beacon_id == beacon and d.status is DecodeStatus.OK for d in decodes)
    if colours == 2:  # a table built for red, green and blue (DC) does not fit a red-green plan
        with pytest.raises(InputError, match=r"build the table with plan\.table"):
            decode_series(np.zeros((plan.frames, colours)), plan, code_table(plan.assign(grid_layout(3, 3, 0.5, 1.0))))


def test_frame_time_gaps_are_refused(nine):
    plan, table = nine
    series = simulate_series(plan.codes[0], plan, snr_db=10.0, rng=1)[0]
    times = np.arange(plan.frames) / plan.fps
    assert decode_series(series, plan, table, times_s=times)[0].status is DecodeStatus.OK
    dropped = times.copy()
    dropped[60:] += 1.0 / plan.fps
    with pytest.raises(InputError, match="not evenly spaced"):
        decode_series(series, plan, table, times_s=dropped)


def test_counting_codes_in_closed_form_matches_enumeration():
    from optiloc.ids.codes import choose_codes, codes_available

    for n in range(1, 5):
        for c in range(1, 4):
            if n * c > 9:
                continue
            candidates = enumerate_codes([float(k + 1) for k in range(n)], tuple(f"c{k}" for k in range(c)))
            for nested in (False, True):
                found = choose_codes(candidates, len(candidates), 2, nested)
                assert len(found) == codes_available(n, c, "at-least-one", 2, nested)
                assert all(hamming(a, b) >= 2 for i, a in enumerate(found) for b in found[i + 1 :])


def test_plans_keep_harmonics_off_dc_and_nyquist_and_decodable():
    for fps in (60.0, 120.0, 240.0):
        for window in (0.5, 1.0):
            try:
                plan = plan_frequencies(fps, 9, colours=1, window_s=window, waveform="square", max_frequency_hz=3 * fps)
            except InputError:
                continue
            half = plan.frames // 2
            for f in plan.frequencies:
                assert all(plan.guard_bins <= h <= half - plan.guard_bins for h in plan.harmonic_bins(f))
            assert len(plan.noise_bins()) >= 4
    with pytest.raises(InputError, match="odd positive integer"):
        plan_frequencies(240.0, 9, waveform="square", harmonic_order=2)
    assert plan_frequencies(240.0, 9, colours=1, window_s=1.0).frequencies[0] > 65.0  # strictly above the floor


def test_plan_from_codes_reads_a_real_installation():
    from optiloc.ids import plan_from_codes

    coded = plan_frequencies(240.0, 9, colours=1).assign(grid_layout(3, 3, 0.5, 1.25))
    plan = plan_from_codes(coded, 240.0)
    assert plan.colours == ("luma",) and plan.frequencies == (66.0, 74.0, 82.0, 90.0, 98.0)
    assert len(plan.table(coded)) == 9
    clash = BeaconMap(["A", "B"], [[0, 0, 1], [1, 0, 1]], {"A": {"luma": [70.0]}, "B": {"luma": [170.0]}})
    with pytest.raises(InputError, match="land within"):
        plan_from_codes(clash, 240.0)  # 170 Hz aliases to 70 Hz
    with pytest.raises(InputError, match="not above the flicker floor"):
        plan_from_codes(BeaconMap(["A"], [[0, 0, 1]], {"A": {"luma": [50.0]}}), 240.0)


def test_stripes_on_noise_name_no_beacon():
    identifiers = {2000.0: "A", 2600.0: "B", 3200.0: "C"}
    rng = np.random.default_rng(3)
    named = 0
    for _ in range(300):
        noise = rng.normal(5.0, 2.0, (81, 81))
        flat = stripe_spot((81, 81), (40.3, 39.7), rng.uniform(5, 12), 2000.0, 30_000.0, modulation=0.0, rng=rng)
        for patch in (noise, flat):
            named += decode_stripes(patch, 30_000.0, identifiers).beacon_id is not None
    assert named <= 3  # false alarm 1e-3 per patch
