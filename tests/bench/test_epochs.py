import math

import numpy as np
import pytest

from optiloc.bench.epochs import DISTRIBUTIONS, draw_epochs
from optiloc.geometry import FieldOfView
from optiloc.simulate import body_directions


@pytest.mark.parametrize("name", list(DISTRIBUTIONS))
def test_epochs_are_drawn_as_their_room_says(name):
    room = DISTRIBUTIONS[name]
    epochs = draw_epochs(name, 60, seed=3)
    assert len(epochs) == 60 and np.all(epochs.ghost == -1) and not epochs.haunted.any()
    assert np.all((epochs.in_view >= room.in_view[0]) & (epochs.in_view <= room.in_view[1]))
    assert np.all((epochs.positions_m >= room.low_m) & (epochs.positions_m <= room.high_m))
    optical_axes = epochs.orientations.apply([0.0, 0.0, 1.0])
    tilts = np.degrees(np.arccos(optical_axes[:, 2]))
    assert tilts.max() <= room.max_tilt_deg + 1e-9
    fov = FieldOfView.from_degrees(room.fov_deg)
    for t in range(len(epochs)):
        # exactly the beacons inside the field of view, each within a few sigma of its exact bearing
        exact = body_directions(epochs.positions_m[t], room.beacons.positions, epochs.orientations[t])
        seen = np.flatnonzero(fov.contains(exact))
        np.testing.assert_array_equal(epochs.rows(t), seen)
        off = np.degrees(np.arccos(np.clip(np.sum(exact[seen] * epochs.bearings[t].directions, axis=1), -1, 1)))
        assert off.max() < 6 * room.sigma_deg


def test_the_room_sees_what_the_issue_measured():
    # issue 16: "a median of 19 beacons in view"; this room's draw gives 18
    assert 16 <= np.median(draw_epochs("room", 300).in_view) <= 20


@pytest.mark.parametrize("ghosts", [1, 2])
def test_ghosts_replace_bearings_by_points_half_a_metre_to_a_metre_away(ghosts):
    epochs = draw_epochs("room", 400, blunder_share=0.2, ghosts=ghosts, seed=5)
    haunted = np.flatnonzero(epochs.haunted)
    assert 0.15 < len(haunted) / len(epochs) < 0.25 and epochs.ghost.shape == (400, ghosts)
    assert np.all(epochs.ghost[~epochs.haunted] == -1) and np.all(epochs.ghost[haunted] >= 0)
    beacons = epochs.room.beacons
    for t in haunted[:30]:
        assert len(set(epochs.ghost[t])) == ghosts
        for ghost in epochs.ghost[t]:
            row = epochs.rows(t)[ghost]
            true = body_directions(epochs.positions_m[t], beacons.positions[row], epochs.orientations[t]).reshape(3)
            measured = epochs.bearings[t].directions[ghost]
            distance = np.linalg.norm(beacons.positions[row] - epochs.positions_m[t])
            off = math.degrees(math.acos(min(1.0, float(true @ measured))))
            # 0.5-1 m at the beacon's range (less where it is foreshortened), plus the noise
            assert off < math.degrees(1.0 / distance) + 5.0


def test_padded_epochs_leave_out_the_beacons_out_of_view():
    epochs = draw_epochs("sparse", 20, seed=1)
    directions, sigma = epochs.padded()
    assert directions.shape == (20, len(epochs.room.beacons), 3)
    np.testing.assert_array_equal(np.isfinite(sigma).sum(axis=1), epochs.in_view)
    for t in range(20):
        np.testing.assert_array_equal(directions[t, epochs.rows(t)], epochs.bearings[t].directions)
