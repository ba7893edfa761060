"""RSS positioning: exact without noise, at the Cramer-Rao bound with it, every solution found,
blunders left out."""

import math

import numpy as np
import pytest

from optiloc.beacons import BeaconMap
from optiloc.errors import InputError
from optiloc.rss import RssEpoch, RssModel, rss_prediction, simulate_rss
from optiloc.solve import METHODS, FixStatus, rss, rss_batch

LEDS = np.array([[x, y, 2.8] for x in (1.0, 3.0, 5.0) for y in (1.0, 3.0)])
IDS = tuple(f"L{k}" for k in range(len(LEDS)))
BEACONS = BeaconMap(IDS, LEDS)
GAINS = np.linspace(1.0, 2.0, len(LEDS))
ORDERS = np.array([1.0, 1.2, 0.8, 1.0, 1.5, 1.0])
MODEL = RssModel(gains=dict(zip(IDS, GAINS, strict=True)), orders=dict(zip(IDS, ORDERS, strict=True)))
TRUTH = np.array([2.2, 1.7, 0.9])


def _readings(position=TRUTH, normal=(0.0, 0.0, 1.0), gains=GAINS):
    return rss_prediction(LEDS, position, gains, ORDERS, normals=np.asarray(normal) / np.linalg.norm(normal))


def test_registered():
    entry = METHODS["rss"]
    assert entry.measures == "rss" and entry.single is rss and entry.batch is rss_batch


@pytest.mark.parametrize(
    ("options", "model", "normal", "gains"),
    [
        ({}, MODEL, (0, 0, 1), GAINS),
        ({"height_m": 0.9}, MODEL, (0, 0, 1), GAINS),
        ({"estimate_tilt": True}, MODEL, (0.15, -0.1, 1.0), GAINS),
        ({}, RssModel(orders=dict(zip(IDS, ORDERS, strict=True))), (0, 0, 1), np.full(6, 3.7)),  # one common gain
    ],
    ids=["known-gains", "known-height", "tilt", "common-gain"],
)
def test_exact_without_noise(options, model, normal, gains):
    fix = rss(RssEpoch(IDS, _readings(normal=normal, gains=gains), math.nan), BEACONS, model=model, **options)
    assert fix.status is FixStatus.OK and fix.used_ids == IDS
    assert np.linalg.norm(fix.position_m - TRUTH) < 1e-8
    assert fix.residual_rms_sigma < 1e-6 and math.isnan(fix.residual_rms_rad)
    if "height_m" in options:
        assert fix.covariance_m2[2].tolist() == [0.0, 0.0, 0.0]


def test_known_normal_from_the_epoch():
    normal = np.array([0.1, 0.2, 1.0]) / math.sqrt(1.05)
    epoch = RssEpoch(IDS, _readings(normal=normal), math.nan, normal=normal)
    assert np.linalg.norm(rss(epoch, BEACONS, model=MODEL).position_m - TRUTH) < 1e-8


def test_errors_follow_the_cramer_rao_bound():
    """200 noisy epochs (1 % per reading): RMS error over the bound's RMS measured 0.99-1.01."""
    epochs = simulate_rss(BEACONS, np.tile(TRUTH, (200, 1)), MODEL, rng=5)
    fixes = [rss(epoch, BEACONS, model=MODEL) for epoch in epochs]
    assert sum(f.status is FixStatus.OK for f in fixes) >= 197
    errors = np.array([f.position_m - TRUTH for f in fixes])
    bound = np.mean([np.trace(f.covariance_m2) for f in fixes])
    assert np.sqrt(np.mean(np.sum(errors**2, axis=1)) / bound) == pytest.approx(1.0, abs=0.1)
    spread = np.mean([f.residual_rms_sigma for f in fixes])
    assert 0.5 < spread < 1.0  # RMS over 6 readings of 3 degrees of freedom: sqrt(3/6) = 0.71 on average


def test_two_circles_cross_twice():
    """Two LEDs and a known height: the mirror image across the LEDs' line fits as well."""
    epoch = RssEpoch(IDS[:2], _readings()[:2], math.nan)
    fix = rss(epoch, BEACONS, model=MODEL, height_m=0.9)
    assert fix.status is FixStatus.AMBIGUOUS and len(fix.alternatives) == 1
    mirror = np.array([-0.2, 1.7, 0.9])  # the two LEDs stand on x = 1
    found = sorted([fix.position_m.tolist(), fix.alternatives[0].tolist()])
    np.testing.assert_allclose(found, sorted([TRUTH.tolist(), mirror.tolist()]), atol=1e-8)
    chosen = rss(epoch, BEACONS, model=MODEL, height_m=0.9, prior_m=[2.0, 2.0, 0.9])
    assert chosen.status is FixStatus.AMBIGUOUS and np.linalg.norm(chosen.position_m - TRUTH) < 1e-8
    inside = rss(epoch, BEACONS, model=MODEL, height_m=0.9, bounds=(0, 0, 0, 6, 4, 2.8))
    assert inside.status is FixStatus.OK and np.linalg.norm(inside.position_m - TRUTH) < 1e-8


def test_under_the_line_of_the_leds_is_degenerate():
    """Straight under the line of two LEDs the two crossings merge: no across-line information."""
    below = np.array([2.0, 1.0, 0.9])
    epoch = RssEpoch(IDS[::2][:2], _readings(below)[::2][:2], math.nan)
    assert rss(epoch, BEACONS, model=MODEL, height_m=0.9).status is FixStatus.DEGENERATE_GEOMETRY


@pytest.mark.parametrize("factor", [0.15, 2.0], ids=["blocked", "reflection"])
def test_a_blunder_is_left_out(factor):
    readings = simulate_rss(BEACONS, TRUTH, MODEL, rng=2)[0].rss
    readings[2] *= factor
    fix = rss(RssEpoch(IDS, readings, math.nan), BEACONS, model=MODEL)
    assert fix.status is FixStatus.OK and fix.rejected_ids == ("L2",) and "L2" not in fix.used_ids
    assert np.linalg.norm(fix.position_m - TRUTH) < 5 * math.sqrt(np.trace(fix.covariance_m2))
    kept = rss(RssEpoch(IDS, readings, math.nan), BEACONS, model=MODEL, reject_blunders=False)
    assert kept.status is FixStatus.INCONSISTENT and kept.rejected_ids == ()


def test_readings_that_are_not_used():
    readings = _readings()
    readings[0], readings[1] = 0.0, 99.0  # dark, and clipped by the front end
    epoch = RssEpoch((*IDS, "X"), [*readings, 1.0], math.nan)
    model = RssModel(gains=MODEL.gains, orders=MODEL.orders, saturation=50.0)
    fix = rss(epoch, BEACONS, model=model)
    assert fix.status is FixStatus.OK and fix.used_ids == IDS[2:] and fix.unknown_ids == ("X",)
    assert np.linalg.norm(fix.position_m - TRUTH) < 1e-8
    few = rss(RssEpoch(IDS[:2], readings[:2] + 1.0, math.nan), BEACONS, model=MODEL)
    assert few.status is FixStatus.TOO_FEW_BEACONS


def test_outside_the_bounds():
    epoch = RssEpoch(IDS, _readings(), math.nan)
    fix = rss(epoch, BEACONS, model=MODEL, bounds=(3.0, 0.0, 0.0, 6.0, 4.0, 2.0))
    assert fix.status is FixStatus.OUT_OF_BOUNDS and np.linalg.norm(fix.position_m - TRUTH) < 1e-8


def test_batch_is_the_single_form():
    epochs = simulate_rss(BEACONS, [[2.2, 1.7, 0.9], [4.0, 3.0, 0.2]], MODEL, rng=1)
    batch = rss_batch(LEDS, np.array([e.rss for e in epochs]), ids=IDS, model=MODEL, times_s=[0.0, 0.5])
    for k, epoch in enumerate(epochs):
        single = rss(epoch, BEACONS, model=MODEL)
        assert batch.fix(k).position_m.tolist() == single.position_m.tolist()
        assert batch.fix(k).status is single.status and batch.times_s[k] == [0.0, 0.5][k]


def test_bad_input():
    epoch = RssEpoch(IDS, _readings(), math.nan, normal=[0.0, 0.0, -1.0])
    with pytest.raises(InputError, match="must face the ceiling"):
        rss(epoch, BEACONS, model=MODEL)
    with pytest.raises(InputError, match="not below the LEDs"):
        rss(RssEpoch(IDS, _readings(), math.nan), BEACONS, model=MODEL, height_m=3.0)
    with pytest.raises(InputError, match="readings must be finite and >= 0"):
        RssEpoch(IDS, -_readings(), math.nan)
    with pytest.raises(InputError, match="alpha"):
        rss(RssEpoch(IDS, _readings(), math.nan), BEACONS, alpha=0.0)


def test_the_bound_is_the_solvers_covariance():
    from optiloc.rss import rss_crb

    epoch = RssEpoch(IDS, _readings(), math.nan)
    for height, known in ((None, False), (0.9, True)):
        fix = rss(epoch, BEACONS, model=MODEL, height_m=height)
        bound = rss_crb(LEDS, TRUTH, GAINS, ORDERS, MODEL.sigma(epoch.rss), known_height=known)
        np.testing.assert_allclose(bound, fix.covariance_m2, rtol=1e-9, atol=1e-18)
    line = rss_crb(LEDS[::2][:2], [[2.0, 1.0, 0.9]], GAINS[:2], ORDERS[:2], 0.01, known_height=True)
    assert np.isinf(line[0, 0, 0])  # under the line of two LEDs: no across-line information


def test_the_compiled_normal_equations_are_the_models():
    """The compiled loop's normal matrix and right-hand side are those of the model's own gradient
    (:func:`optiloc.rss.rss_log_gradient`), for every combination of free parameters."""
    from optiloc.rss import rss_log_gradient
    from optiloc.solve._rss_kernels import _evaluate

    readings = _readings() * 1.01
    sigma = np.full(len(IDS), 0.002)
    position, tilt = np.array([2.0, 1.5, 0.7]), np.array([0.1, -0.05])
    for free_height, free_tilt, free_scale in [(True, True, True), (False, False, False), (True, False, True)]:
        theta = [*position[:2], *([position[2]] if free_height else []), *(tilt if free_tilt else [])]
        theta += [0.3] if free_scale else []
        log_gains = np.full(len(IDS), 0.3) if free_scale else np.log(GAINS)
        log_value, by_position, by_tilt = rss_log_gradient(LEDS, position, ORDERS, 1.0, tilt)
        predicted = np.exp(log_value + log_gains)
        columns = [by_position[:, 0], by_position[:, 1]] + ([by_position[:, 2]] if free_height else [])
        columns += [by_tilt[:, 0], by_tilt[:, 1]] if free_tilt else []
        columns += [np.ones(len(IDS))] if free_scale else []
        jacobian = (predicted / sigma)[:, None] * np.column_stack(columns)
        residual = (readings - predicted) / sigma
        normal, rhs = np.empty((len(theta), len(theta))), np.empty(len(theta))
        cost = _evaluate(
            np.array(theta), LEDS.copy(), readings, 1.0 / sigma, np.array([math.nan]) if free_scale else log_gains,
            ORDERS.copy(), 1.0, math.nan if free_height else position[2],
            np.array([math.nan, math.nan]) if free_tilt else tilt, normal, rhs,
        )  # fmt: skip
        np.testing.assert_allclose(cost, residual @ residual, rtol=1e-12)
        np.testing.assert_allclose(normal, jacobian.T @ jacobian, rtol=1e-10)
        np.testing.assert_allclose(rhs, jacobian.T @ residual, rtol=1e-10, atol=1e-12 * np.abs(rhs).max())
