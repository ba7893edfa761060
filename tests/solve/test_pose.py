import numpy as np

from optiloc.beacons import BeaconMap
from optiloc.simulate import body_directions, perturb_directions, simulate_bearings
from optiloc.solve import FixStatus, adoa, pose, pose_batch
from tests.solve._helpers import GRID, SIGMA, TILT, exact


def test_three_beacons_without_orientation_are_ambiguous():
    three = GRID.subset(["B1", "B3", "B8"])
    truth = np.array([0.3, 0.6, 0.1])
    bearings = simulate_bearings(truth, three, orientation=TILT, sigma_rad=0.0)
    fix = pose(bearings, three)
    assert fix.status is FixStatus.AMBIGUOUS
    candidates = [fix.position_m, *fix.alternatives]
    assert min(np.linalg.norm(c - truth) for c in candidates) < 1e-7
    near = pose(bearings, three, prior_m=truth + 0.05)
    np.testing.assert_allclose(near.position_m, truth, atol=1e-7)
    boxed = pose(bearings, three, bounds=(0.2, 0.5, 0.0, 0.4, 0.7, 0.2))
    # one pose in the box, but three bearings for six unknowns leave nothing to check a blunder with
    assert boxed.status is FixStatus.UNVERIFIED
    np.testing.assert_allclose(boxed.position_m, truth, atol=1e-7)


def test_bounds_apply_with_many_beacons():
    truth = np.array([0.3, 0.6, 0.1])
    bearings = exact(truth, TILT)
    inside = pose(bearings, GRID, bounds=(0.0, 0.0, 0.0, 1.0, 1.0, 0.5))
    assert inside.ok
    elsewhere = pose(bearings, GRID, bounds=(2.0, 2.0, 0.0, 3.0, 3.0, 1.0))
    assert elsewhere.status is FixStatus.OUT_OF_BOUNDS
    np.testing.assert_allclose(elsewhere.position_m, truth, atol=1e-7)  # the only solution, flagged
    above = BeaconMap(GRID.ids, GRID.positions * [1, 1, -1])  # receiver above every beacon
    looking_down = simulate_bearings(truth, above, orientation=TILT, sigma_rad=0.0, fov=None)
    assert adoa(looking_down, above).status is FixStatus.OUT_OF_BOUNDS


def test_bearings_too_wide_for_a_pinhole_use_the_search_starts():
    # beacons all around the receiver: no virtual pinhole takes these bearings
    ring = BeaconMap(
        ["E", "N", "W", "S", "U"],
        np.array([[2, 0, 1], [0, 2, 1.2], [-2, 0, 0.9], [0, -2, 1.1], [0.3, 0.2, 3]], dtype=float),
    )
    truth = np.array([0.1, 0.2, 1.0])
    bearings = simulate_bearings(truth, ring, orientation=TILT, sigma_rad=0.0, fov=None)
    box = (-1.0, -1.0, 0.0, 1.0, 1.0, 2.0)
    for solver in (pose, adoa):
        fix = solver(bearings, ring, bounds=box)
        assert fix.ok, solver.__name__
        np.testing.assert_allclose(fix.position_m, truth, atol=1e-6)


def test_tiny_scenes_do_not_trip_opencv():
    scale = 1e-4
    small = BeaconMap(GRID.ids, GRID.positions * scale)
    truth = np.array([0.3, 0.6, 0.1]) * scale
    fix = pose(exact(truth, TILT, small), small)
    assert fix.ok
    np.testing.assert_allclose(fix.position_m, truth, atol=1e-7 * scale)


def test_orientation_free_false_alarm_rate():
    rng = np.random.default_rng(8)
    clean = body_directions(np.array([0.4, 0.3, 0.2]), GRID.positions, TILT)
    noisy = perturb_directions(np.broadcast_to(clean, (5000, 9, 3)), SIGMA, rng)
    batch = pose_batch(GRID.positions, noisy, SIGMA)
    inconsistent = np.mean([status is FixStatus.INCONSISTENT for status in batch.status])
    assert 0.0001 < inconsistent < 0.004  # alpha = 1e-3 with 2 n - 6 = 12 degrees of freedom
