import math

import numpy as np
from scipy.spatial.transform import Rotation

from optiloc.beacons import grid_layout
from optiloc.bench.baselines import (
    lines_of_position,
    lines_of_position_batch,
    opencv_pose,
    opencv_ransac_pose,
    scipy_aoa,
    scipy_pose,
    sqpnp_then_scipy,
)
from optiloc.simulate import body_directions

BEACONS = grid_layout(4, 3, 1.0, 2.8, center=(1.5, 1.0)).positions
POSITION = np.array([1.2, 0.7, 0.9])
TURN = Rotation.from_euler("xyz", [8.0, -5.0, 70.0], degrees=True)


def test_every_baseline_recovers_an_exact_pose():
    body = body_directions(POSITION, BEACONS, TURN)
    room = TURN.apply(body)
    np.testing.assert_allclose(lines_of_position(BEACONS, room), POSITION, atol=1e-9)
    np.testing.assert_allclose(scipy_aoa(BEACONS, room), POSITION, atol=1e-7)
    candidates = (opencv_pose(BEACONS, body), opencv_ransac_pose(BEACONS, body, math.radians(1.0)),
                  sqpnp_then_scipy(BEACONS, body))  # fmt: skip
    for found in candidates:
        assert found is not None
        np.testing.assert_allclose(found, POSITION, atol=1e-6)
    start = (POSITION + 0.05, TURN * Rotation.from_rotvec([0.02, 0.0, -0.03]))
    np.testing.assert_allclose(scipy_pose(BEACONS, body, start), POSITION, atol=1e-6)


def test_ransac_ignores_a_wrong_bearing_that_sqpnp_follows():
    body = body_directions(POSITION, BEACONS, TURN)
    body[4] = body_directions(POSITION, BEACONS[4] + [0.8, 0.0, 0.0], TURN)
    followed, robust = opencv_pose(BEACONS, body), opencv_ransac_pose(BEACONS, body, math.radians(1.0))
    assert followed is not None and robust is not None
    assert np.linalg.norm(followed - POSITION) > 0.01
    np.testing.assert_allclose(robust, POSITION, atol=1e-6)


def test_the_vectorised_closed_form_is_the_closed_form_per_epoch():
    rng = np.random.default_rng(2)
    points = rng.uniform([0, 0, 0], [3, 2, 1.2], (5, 3))
    directions = body_directions(points, BEACONS) + rng.normal(0, 0.01, (5, len(BEACONS), 3))
    directions /= np.linalg.norm(directions, axis=-1, keepdims=True)
    used = rng.uniform(size=(5, len(BEACONS))) < 0.8
    batch = lines_of_position_batch(BEACONS, directions, used)
    for t in range(5):
        np.testing.assert_allclose(batch[t], lines_of_position(BEACONS[used[t]], directions[t, used[t]]), atol=1e-12)
