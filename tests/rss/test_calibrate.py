"""Calibration from reference points, and the fingerprint baseline."""

import math

import numpy as np
import pytest

from optiloc.beacons import BeaconMap
from optiloc.errors import InputError
from optiloc.rss import (
    RssEpoch,
    RssModel,
    calibrate_model,
    fingerprint_locate,
    fingerprints_from_survey,
    simulate_rss,
)
from optiloc.solve import FixStatus, rss

LEDS = np.array([[x, y, 2.8] for x in (1.0, 3.0, 5.0) for y in (1.0, 3.0)])
IDS = tuple(f"L{k}" for k in range(len(LEDS)))
BEACONS = BeaconMap(IDS, LEDS)
rng = np.random.default_rng(11)
TRUE = RssModel(
    gains=dict(zip(IDS, rng.uniform(0.5, 2.0, 6), strict=True)),
    orders=dict(zip(IDS, rng.uniform(0.8, 2.0, 6), strict=True)),
    detector_order=1.3,
    relative_sigma=0.01,
)


def _reference(count, tilt_sigma, seed):
    generator = np.random.default_rng(seed)
    points = generator.uniform([0.0, 0.0, 0.0], [6.0, 4.0, 1.2], (count, 3))
    normals = np.column_stack([generator.normal(0.0, tilt_sigma, (count, 2)), np.ones(count)])
    return simulate_rss(BEACONS, points, TRUE, normals=normals, rng=generator)


def test_calibration_recovers_the_model_within_its_stated_errors():
    """40 tilted reference points, 1 % noise: each parameter within 4 of its standard errors."""
    reference = _reference(40, 0.2, 1)
    result = calibrate_model(reference, BEACONS, fit=("gain", "order", "detector_order"))
    model = result.model
    assert model.gains is not None and TRUE.gains is not None
    for led in IDS:
        assert abs(model.gains[led] - TRUE.gains[led]) < 4 * model.gain_sigmas[led]
        assert abs(model.orders[led] - TRUE.orders[led]) < 4 * model.order_sigmas[led]
        assert model.gain_sigmas[led] < 0.01 * model.gains[led]
    assert abs(model.detector_order - 1.3) < 4 * model.detector_order_sigma
    # measured 0.0090 here (0.0099-0.0101 with 2,400 readings): the fit's scatter is the noise
    assert model.relative_sigma == pytest.approx(0.01, rel=0.15)
    assert result.readings == sum(int(np.sum(e.rss > 0)) for e in reference) > 230  # dark readings left out
    # positioning with the calibrated model: at the bound of a fresh set
    fresh = _reference(30, 0.0, 2)
    fixes = [rss(epoch, BEACONS, model=model) for epoch in fresh]
    # the calibration's own error adds to the noise: measured 1.02 of the bound
    errors = [np.linalg.norm(f.position_m - e.truth_m) ** 2 for f, e in zip(fixes, fresh, strict=True)]
    bounds = [np.trace(f.covariance_m2) for f in fixes]
    assert math.sqrt(np.mean(errors) / np.mean(bounds)) < 1.3


def test_level_references_cannot_separate_the_orders():
    with pytest.raises(InputError, match="orders only as sums") as error:
        calibrate_model(_reference(40, 0.0, 3), BEACONS, fit=("gain", "order", "detector_order"))
    assert "the orders of 6 LEDs and the detector order" in str(error.value)
    # fitting the LEDs' orders alone absorbs the detector's (level points: cos psi = cos phi)
    level = calibrate_model(_reference(40, 0.0, 3), BEACONS)
    assert level.residual_rms < 0.015


def test_calibration_refusals():
    epochs = _reference(5, 0.2, 4)
    with pytest.raises(InputError, match="has no truth"):
        calibrate_model([RssEpoch(IDS, epochs[0].rss, math.nan)], BEACONS)
    with pytest.raises(InputError, match="not in the beacon map"):
        calibrate_model([RssEpoch(("Z",), [1.0], math.nan, truth_m=[0, 0, 0])], BEACONS)
    with pytest.raises(InputError, match=r"LED L\d(, L\d)*: 2 or more readings needed to fit gain, order"):
        calibrate_model([RssEpoch(IDS, epochs[0].rss, math.nan, truth_m=epochs[0].truth_m)], BEACONS)
    partial = calibrate_model([RssEpoch(IDS[:3], e.rss[:3], math.nan, truth_m=e.truth_m) for e in epochs], BEACONS)
    assert partial.ids == IDS[:3] and partial.uncalibrated == IDS[3:]
    with pytest.raises(InputError, match="no usable reference readings"):
        calibrate_model([RssEpoch(IDS, np.zeros(6), math.nan, truth_m=[1, 1, 1])], BEACONS)
    with pytest.raises(InputError, match="expected gain plus"):
        calibrate_model(epochs, BEACONS, fit=("order",))


def test_fingerprints_are_as_good_as_the_survey_spacing():
    """A 0.25 m survey grid: fixes within the grid's spacing; the model-based solver far better."""
    xs, ys = np.meshgrid(np.arange(0.0, 6.01, 0.25), np.arange(0.0, 4.01, 0.25))
    survey_points = np.column_stack([xs.ravel(), ys.ravel(), np.full(xs.size, 0.8)])
    table = fingerprints_from_survey(simulate_rss(BEACONS, survey_points, TRUE, rng=5))
    points = np.random.default_rng(6).uniform([0.5, 0.5, 0.8], [5.5, 3.5, 0.8], (30, 3))
    epochs = simulate_rss(BEACONS, points, TRUE, rng=7)
    fixes = [fingerprint_locate(table, epoch, k=4) for epoch in epochs]
    errors = np.linalg.norm([f.position_m - p for f, p in zip(fixes, points, strict=True)], axis=1)
    assert all(f.status is FixStatus.OK and f.method == "fingerprint" for f in fixes)
    assert np.median(errors) < 0.25
    model_errors = [
        np.linalg.norm(rss(e, BEACONS, model=TRUE).position_m - p) for e, p in zip(epochs, points, strict=True)
    ]
    assert np.median(model_errors) < np.median(errors) / 3
    with pytest.raises(InputError, match="has no truth"):
        fingerprints_from_survey([RssEpoch(IDS, epochs[0].rss, math.nan)])
    alien = fingerprint_locate(table, RssEpoch(("Z",), [1.0], math.nan))
    assert alien.status is FixStatus.TOO_FEW_BEACONS and alien.unknown_ids == ("Z",)
