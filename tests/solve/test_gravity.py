"""The pose with the tilt known from gravity: three bearings without the four-fold ambiguity."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from optiloc.beacons import BeaconMap
from optiloc.errors import InputError
from optiloc.simulate import simulate_bearings, tilted_orientations
from optiloc.solve import pose
from optiloc.solve.gravity import pose_with_gravity

SIGMA = math.radians(1.0)


def _three_beacon_epochs(count, seed, sigma_rad=SIGMA):
    """Three beacons 2.8 m up within 3 x 3 m, a receiver 1-1.3 m up below them, tilted up to 20 deg."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        beacons = BeaconMap(["A", "B", "C"], np.column_stack([rng.uniform(0, 3, (3, 2)), np.full(3, 2.8)]))
        position = np.array([rng.uniform(0.5, 2.5), rng.uniform(0.5, 2.5), rng.uniform(1.0, 1.3)])
        rotation = tilted_orientations(1, math.radians(20), rng)[0] * Rotation.from_euler("z", rng.uniform(0, 6.3))
        bearings = simulate_bearings(position, beacons, orientation=rotation, sigma_rad=sigma_rad, rng=rng)
        yield beacons, position, rotation, bearings, rng


def test_exact_bearings_and_gravity_give_the_pose_exactly():
    for beacons, position, rotation, bearings, _ in _three_beacon_epochs(5, seed=2, sigma_rad=0.0):
        fix = pose_with_gravity(bearings, beacons, rotation.inv().apply([0.0, 0.0, 9.8]))
        assert fix.method == "pose-gravity"
        np.testing.assert_allclose(fix.position_m, position, atol=1e-6)
        assert (fix.orientation * rotation.inv()).magnitude() < 1e-6


def test_gravity_resolves_most_three_beacon_ambiguities():
    free, aided, ambiguous = [], [], 0
    for beacons, position, rotation, bearings, rng in _three_beacon_epochs(60, seed=5):
        fix = pose(bearings, beacons)
        if not fix.status.has_position:
            continue
        ambiguous += fix.status.value == "ambiguous"
        up = rotation.inv().apply([0.0, 0.0, 1.0]) + rng.normal(0.0, 0.01, 3)  # an accelerometer's 0.6 deg
        free.append(np.linalg.norm(fix.position_m - position))
        aided.append(np.linalg.norm(pose_with_gravity(bearings, beacons, up).position_m - position))
    assert ambiguous > len(free) / 2  # the case: most three-beacon epochs are ambiguous without gravity
    # measured on 298 such epochs: median error 0.97 m without gravity, 0.13 m with; beyond 25 cm 84 % and 28 %
    assert np.median(aided) < 0.4 * np.median(free)
    assert np.mean(np.array(aided) > 0.25) < 0.6 * np.mean(np.array(free) > 0.25)


def test_a_bad_up_direction_is_refused():
    beacons, _, _, bearings, _ = next(_three_beacon_epochs(1, seed=1))
    for up in ([0.0, 0.0, 0.0], [np.nan, 0.0, 1.0], [1.0, 2.0]):
        with pytest.raises(InputError, match="up_body"):
            pose_with_gravity(bearings, beacons, up)
