import math

import numpy as np
import pytest

from optiloc.channel import Room
from optiloc.errors import InputError
from optiloc.photodiode import (
    TdoaLink,
    TdoaReceiver,
    measure_distance_differences,
    phase_difference,
    receiver_ends,
    receiver_misfit,
)
from optiloc.solve.tdoa import distance_differences

LEDS = np.array([[2.0, 4.0, 3.0], [4.0, 2.0, 3.0]])
RECEIVER = TdoaReceiver(0.127, math.radians(30.0), 0.85)


def test_the_photodiodes_sit_half_a_length_either_side_of_the_midpoint():
    """Paper 002 section 2: ``R1,2 = m -+ (L/2) (cos theta, sin theta)``, in the receiver's plane."""
    midpoints = np.array([[2.5, 2.0], [0.3, 4.1], [1.0, 1.0]])
    r1, r2 = receiver_ends(midpoints, RECEIVER)
    assert r1.shape == r2.shape == (3, 3)
    assert np.allclose((r1[:, :2] + r2[:, :2]) / 2.0, midpoints, atol=1e-15)
    assert np.allclose(r2[:, :2] - r1[:, :2], 0.127 * np.array([math.sqrt(3) / 2, 0.5]), atol=1e-15)
    assert np.all(r1[:, 2] == 0.85) and np.all(r2[:, 2] == 0.85)


def test_a_receiver_outside_the_room_or_through_a_wall_is_named():
    room = Room(5.0, 5.0, 3.0)
    assert receiver_misfit(np.array([2.5, 2.0]), RECEIVER, room) is None
    assert receiver_misfit(np.array([5.0 - 0.0635 * math.sqrt(3) / 2, 2.0]), RECEIVER, room) is None  # R2 on the wall
    outside = receiver_misfit(np.array([6.0, 1.0]), RECEIVER, room)
    assert outside is not None and "outside the 5 x 5 m room" in outside
    wall = receiver_misfit(np.array([0.02, 2.5]), RECEIVER, room)
    assert wall is not None and "through a wall" in wall and "L = 0.127 m" in wall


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


def test_bad_receivers_links_and_records_are_refused():
    with pytest.raises(InputError, match="L must be > 0"):
        TdoaReceiver(0.0, 0.0, 0.85)
    with pytest.raises(InputError, match="below half"):
        TdoaLink(LEDS, np.array([1e6, 2e6]), RECEIVER, sample_rate_hz=4e6)
    with pytest.raises(InputError, match="wrap their phase difference"):
        TdoaLink(LEDS, np.array([1e9, 1.3e9]), TdoaReceiver(0.5, 0.0, 0.85), sample_rate_hz=1e10, duration_s=1e-6)
    with pytest.raises(InputError, match="NaN"):
        phase_difference(np.array([1.0, math.nan] * 50), np.ones(100), 1e6, 1e5)


def test_tone_amplitudes_from_the_samples():
    """The amplitudes measured from the band-passed records are the channel's (to 1e-8), and their
    scatter under white noise is the stated sigma (measured 0.87-1.03 of it over 100 records)."""
    from optiloc.photodiode import paper_scenario
    from optiloc.photodiode.tdoa_link import measure_tone_amplitudes

    link = paper_scenario().link
    point = np.array([2.5, 2.0])
    exact = link.amplitudes_a(point)
    measured = measure_tone_amplitudes(link.signals(point), link.sample_rate_hz, link.frequencies_hz)
    np.testing.assert_allclose(measured, exact, rtol=1e-7)
    noise = link.noise_a(point)
    draws = np.array([
        measure_tone_amplitudes(link.signals(point, noise_a=noise, rng=k), link.sample_rate_hz, link.frequencies_hz)
        for k in range(100)
    ])  # fmt: skip
    ratio = draws.std(axis=0) / link.amplitude_sigma_a(noise)[:, None]
    assert np.all((ratio > 0.75) & (ratio < 1.25))
