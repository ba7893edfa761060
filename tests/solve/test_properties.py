"""Invariants of the position solvers (hypothesis): what must not change when nothing physical changes.

* Relabelling the beacons (new ids, bearings and map rows in other orders) gives the same fix.
* Moving the whole scene rigidly (beacons and receiver; the receiver's body-frame bearings stay the same
  numbers, noise included) moves the fix with it: position ``R p + t``, covariance ``R C R^T``,
  orientation ``R R_est``, the same status, DOP and residuals. Every solver for rotations about the
  vertical; the orientation-free ones and ``aoa`` for any rotation (paper 000's ``aoa-gauss-newton`` works
  in azimuth and polar angles about the vertical, so a tilt of the scene changes its answer, and
  ``pose`` and ``adoa`` by default look for the receiver below the beacons; with a tilt they get a box).
* One more beacon never raises the Cramer-Rao bound: at the true position (noise-free bearings) the
  covariance with the extra beacon is below the one without, in the matrix order, so its trace too.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from optiloc.beacons import BeaconMap, grid_layout
from optiloc.bearings import Bearings
from optiloc.simulate import body_directions, perturb_directions
from optiloc.solve import FixStatus, adoa, aoa, aoa_batch, aoa_gauss_newton, pose, pose_batch
from optiloc.solve.fix import Fix, FixBatch

GRID = grid_layout(3, 3, 0.5, 1.0, center=(0.5, 0.5))  # paper 000's 9 beacons over 1 m^3
FloatArray = NDArray[np.float64]

SINGLE: dict[str, Callable[..., Fix]] = {
    "aoa": aoa,
    "aoa-gauss-newton": aoa_gauss_newton,
    "adoa": adoa,
    "pose": pose,
}
BATCH: dict[str, Callable[..., FixBatch]] = {"aoa": aoa_batch, "pose": pose_batch}
KNOWN_ORIENTATION = {"aoa", "aoa-gauss-newton"}
FEWEST = {"aoa": 3, "aoa-gauss-newton": 3, "adoa": 5, "pose": 5}
"""Fewest beacons drawn. Without the orientation 5, not 4: four beacons of the grid, three of them in a
line, can have two poses that fit exactly, and the solvers then pick one of them depending on the frame
(:func:`test_four_beacons_three_in_a_line_have_two_poses`)."""
GN_MIN_POLAR_DEG = 5.0
"""``aoa-gauss-newton`` only for scenes with every beacon this far from the receiver's zenith: closer,
its azimuth residual's ``1 / r`` amplifies rounding so much that it converges or not depending on the
frame (paper 001 finds the azimuth unusable below 3 deg)."""
EXAMPLES = 30
"""Examples per test and solver: each takes a few milliseconds."""
EVERYWHERE_M = 1000.0
"""Half-width of the box the orientation-free solvers get when the scene is tilted [m]."""

POSITION_TOLERANCE_M = 1e-7
POSITION_TOLERANCE_GN_M = 2e-5
"""``aoa-gauss-newton`` stops at steps below 1e-6 m."""
GN_START_OFFSET_M = np.array([0.06, -0.04, 0.05])
"""``aoa-gauss-newton`` starts here from the truth, a start that moves with the scene (its default start,
from the beacons' spread along x and y, does not turn with them, and a Gauss-Newton iteration from afar
may run away)."""


@dataclass(frozen=True)
class Scene:
    """Beacons, a receiver pose and what it measured (body-frame bearings, one sigma per beacon)."""

    beacons: BeaconMap
    position: FloatArray
    orientation: Rotation
    bearings: Bearings

    @property
    def start(self) -> FloatArray:
        """Where an iterative solver that needs one starts [m]."""
        return np.asarray(self.position + GN_START_OFFSET_M)


def _rotation(angles_deg: tuple[float, float, float]) -> Rotation:
    return Rotation.from_euler("zyx", angles_deg, degrees=True)


any_rotation = st.tuples(st.floats(-180.0, 180.0), st.floats(-90.0, 90.0), st.floats(-180.0, 180.0)).map(_rotation)
vertical_rotation = st.floats(-180.0, 180.0).map(lambda yaw: _rotation((yaw, 0.0, 0.0)))
translation = st.lists(st.floats(-20.0, 20.0), min_size=3, max_size=3).map(np.array)


@st.composite
def scenes(draw: st.DrawFn, fewest: int, noisy: bool = True) -> Scene:
    """A subset of paper 000's grid, flat or with beacons up to 0.25 m off the ceiling, a receiver below
    it tilted up to 15 deg and turned any way, bearings with 0.05-0.5 deg noise (or exact)."""
    count = draw(st.integers(fewest, len(GRID)))
    rows = draw(st.permutations(range(len(GRID))))[:count]
    flat = draw(st.booleans())
    offsets = [0.0] * len(GRID) if flat else draw(st.lists(st.floats(-0.25, 0.25), min_size=9, max_size=9))
    positions = GRID.positions[rows] + np.array([[0.0, 0.0, offsets[k]] for k in rows])
    beacons = BeaconMap([GRID.ids[k] for k in rows], positions)
    position = np.array([draw(st.floats(0.0, 1.0)), draw(st.floats(0.0, 1.0)), draw(st.floats(0.0, 0.45))])
    orientation = _rotation(
        (draw(st.floats(-180.0, 180.0)), draw(st.floats(-15.0, 15.0)), draw(st.floats(-15.0, 15.0)))
    )
    sigma = np.radians(draw(st.lists(st.floats(0.05, 0.5), min_size=count, max_size=count)))
    exact = body_directions(position, beacons.positions, orientation)
    measured = perturb_directions(exact, sigma, draw(st.integers(0, 2**32 - 1))) if noisy else exact
    return Scene(beacons, position, orientation, Bearings(beacons.ids, measured, sigma))


def _solve(name: str, scene: Scene, **options: Any) -> Fix:
    """``name``'s fix of the scene's bearings; given the orientation if it needs it (and, for
    ``aoa-gauss-newton``, the scene's start)."""
    if name in KNOWN_ORIENTATION:
        options["orientation"] = scene.orientation
    if name == "aoa-gauss-newton":
        options["initial_m"] = scene.start
    return SINGLE[name](scene.bearings, scene.beacons, **options)


def _tolerance(name: str) -> float:
    return POSITION_TOLERANCE_GN_M if name == "aoa-gauss-newton" else POSITION_TOLERANCE_M


def _assert_covariance_close(actual: FloatArray, expected: FloatArray, name: str) -> None:
    """Close relative to the largest entry (``aoa-gauss-newton``'s fixes differ by up to its 1e-6 m step,
    and so do the covariances at them)."""
    scale = float(np.max(np.abs(expected)))
    relative = 1e-4 if name == "aoa-gauss-newton" else 1e-6
    np.testing.assert_allclose(actual, expected, rtol=0.0, atol=relative * scale, err_msg=name)


def _draw_scene(data: st.DataObject, name: str) -> Scene:
    scene = data.draw(scenes(FEWEST[name]), label="scene")
    if name == "aoa-gauss-newton":
        offsets = scene.beacons.positions - scene.position
        polar = np.degrees(np.arctan2(np.hypot(offsets[:, 0], offsets[:, 1]), offsets[:, 2]))
        assume(polar.min() > GN_MIN_POLAR_DEG)
    return scene


def _moved(scene: Scene, rotation: Rotation, shift: FloatArray) -> Scene:
    """The scene after the rigid motion ``x -> R x + t``; the body-frame bearings stay as they are."""
    matrix = rotation.as_matrix()
    beacons = BeaconMap(scene.beacons.ids, scene.beacons.positions @ matrix.T + shift)
    return Scene(beacons, matrix @ scene.position + shift, rotation * scene.orientation, scene.bearings)


def _assert_moved_with_the_scene(fix: Fix, moved: Fix, rotation: Rotation, shift: FloatArray, name: str) -> None:
    """``moved`` is ``fix`` after the rigid motion ``x -> R x + t`` of the whole scene."""
    assert moved.status is fix.status, name
    assert fix.status.has_position, name
    matrix = rotation.as_matrix()
    np.testing.assert_allclose(
        moved.position_m, matrix @ fix.position_m + shift, rtol=0.0, atol=_tolerance(name), err_msg=name
    )
    _assert_covariance_close(moved.covariance_m2, matrix @ fix.covariance_m2 @ matrix.T, name)
    assert moved.dop == pytest.approx(fix.dop, rel=1e-6), name
    assert moved.residual_rms_rad == pytest.approx(fix.residual_rms_rad, rel=1e-4, abs=1e-9), name
    assert (moved.used_ids, moved.rejected_ids) == (fix.used_ids, fix.rejected_ids), name
    assert fix.orientation is not None and moved.orientation is not None, name
    assert (moved.orientation.inv() * rotation * fix.orientation).magnitude() < 1e-6, name
    assert len(moved.alternatives) == len(fix.alternatives), name
    for other in fix.alternatives:
        moved_other = matrix @ other + shift
        assert min(np.linalg.norm(moved_other - candidate) for candidate in moved.alternatives) < 1e-6, name


def _relabelled(scene: Scene, map_order: list[int], bearing_order: list[int]) -> tuple[Scene, dict[str, str]]:
    """The same scene with new ids, the map's rows and the bearings each in another order."""
    names = {old: f"L{k}" for k, old in enumerate(reversed(scene.beacons.ids))}
    beacons = BeaconMap([names[scene.beacons.ids[k]] for k in map_order], scene.beacons.positions[map_order])
    bearings = Bearings(
        [names[scene.bearings.ids[k]] for k in bearing_order],
        scene.bearings.directions[bearing_order],
        scene.bearings.sigma_rad[bearing_order],
    )
    return Scene(beacons, scene.position, scene.orientation, bearings), names


def _box(centre: FloatArray) -> tuple[float, float, float, float, float, float]:
    low, high = centre - EVERYWHERE_M, centre + EVERYWHERE_M
    return (low[0], low[1], low[2], high[0], high[1], high[2])


def _epochs(scene: Scene, seed: int, count: int = 3) -> FloatArray:
    """``count`` noisy epochs ``(count, n, 3)`` of the scene's exact bearings."""
    exact = body_directions(scene.position, scene.beacons.positions, scene.orientation)
    return perturb_directions(np.broadcast_to(exact, (count, *exact.shape)), scene.bearings.sigma_rad, seed)


def _batch(
    name: str, scene: Scene, directions: FloatArray, columns: list[int] | None = None, **options: Any
) -> FixBatch:
    rows = list(range(len(scene.beacons))) if columns is None else columns
    if name in KNOWN_ORIENTATION:
        options["orientation"] = scene.orientation
    return BATCH[name](scene.beacons.positions[rows], directions[:, rows], scene.bearings.sigma_rad[rows], **options)


@pytest.mark.parametrize("name", SINGLE)
@settings(max_examples=EXAMPLES)
@given(data=st.data())
def test_relabelling_the_beacons_changes_nothing(name, data):
    scene = _draw_scene(data, name)
    count = len(scene.beacons)
    map_order = data.draw(st.permutations(range(count)), label="map rows")
    bearing_order = data.draw(st.permutations(range(count)), label="bearing rows")
    relabelled, names = _relabelled(scene, map_order, bearing_order)
    fix, again = _solve(name, scene), _solve(name, relabelled)
    assert again.status is fix.status
    assert fix.status.has_position
    np.testing.assert_allclose(again.position_m, fix.position_m, rtol=0.0, atol=_tolerance(name))
    _assert_covariance_close(again.covariance_m2, fix.covariance_m2, name)
    assert again.dop == pytest.approx(fix.dop, rel=1e-6)
    assert again.residual_rms_rad == pytest.approx(fix.residual_rms_rad, rel=1e-4, abs=1e-9)
    assert sorted(again.used_ids) == sorted(names[i] for i in fix.used_ids)
    assert sorted(again.rejected_ids) == sorted(names[i] for i in fix.rejected_ids)


@pytest.mark.parametrize("name", BATCH)
@settings(max_examples=EXAMPLES)
@given(scene=scenes(5), data=st.data(), seed=st.integers(0, 2**32 - 1))
def test_relabelling_the_columns_of_a_batch_changes_nothing(name, scene, data, seed):
    columns = data.draw(st.permutations(range(len(scene.beacons))), label="columns")
    directions = _epochs(scene, seed)
    batch, again = _batch(name, scene, directions), _batch(name, scene, directions, columns)
    assert list(again.status) == list(batch.status)
    np.testing.assert_allclose(again.positions_m, batch.positions_m, rtol=0.0, atol=POSITION_TOLERANCE_M)
    for k in range(len(directions)):
        _assert_covariance_close(again.covariance_m2[k], batch.covariance_m2[k], name)
    np.testing.assert_array_equal(again.used, batch.used[:, columns])


@pytest.mark.parametrize("name", SINGLE)
@settings(max_examples=EXAMPLES)
@given(data=st.data(), rotation=vertical_rotation, shift=translation)
def test_turning_about_the_vertical_and_moving_the_scene_moves_the_fix(name, data, rotation, shift):
    scene = _draw_scene(data, name)
    fix, moved = _solve(name, scene), _solve(name, _moved(scene, rotation, shift))
    _assert_moved_with_the_scene(fix, moved, rotation, shift, name)


@pytest.mark.parametrize("name", ["aoa", "adoa", "pose"])
@settings(max_examples=EXAMPLES)
@given(data=st.data(), rotation=any_rotation, shift=translation)
def test_any_rotation_of_the_scene_moves_the_fix_with_it(name, data, rotation, shift):
    scene = _draw_scene(data, name)
    moved_scene = _moved(scene, rotation, shift)
    if name in KNOWN_ORIENTATION:
        fix, moved = _solve(name, scene), _solve(name, moved_scene)
    else:  # every candidate inside the box in both frames
        fix = _solve(name, scene, bounds=_box(scene.position))
        moved = _solve(name, moved_scene, bounds=_box(moved_scene.position))
    _assert_moved_with_the_scene(fix, moved, rotation, shift, name)


@pytest.mark.parametrize("name", BATCH)
@settings(max_examples=EXAMPLES)
@given(scene=scenes(5), rotation=any_rotation, shift=translation, seed=st.integers(0, 2**32 - 1))
def test_any_rotation_moves_the_batch_fixes_with_the_scene(name, scene, rotation, shift, seed):
    directions = _epochs(scene, seed)  # body frame: the same numbers in the moved scene
    moved_scene = _moved(scene, rotation, shift)
    if name in KNOWN_ORIENTATION:
        batch, moved = _batch(name, scene, directions), _batch(name, moved_scene, directions)
    else:
        batch = _batch(name, scene, directions, bounds=_box(scene.position))
        moved = _batch(name, moved_scene, directions, bounds=_box(moved_scene.position))
    matrix = rotation.as_matrix()
    assert list(moved.status) == list(batch.status)
    np.testing.assert_allclose(
        moved.positions_m, batch.positions_m @ matrix.T + shift, rtol=0.0, atol=POSITION_TOLERANCE_M
    )
    for k in range(len(directions)):
        _assert_covariance_close(moved.covariance_m2[k], matrix @ batch.covariance_m2[k] @ matrix.T, name)
    np.testing.assert_allclose(moved.dop, batch.dop, rtol=1e-6)


def _covariance_at_the_truth(name: str, scene: Scene) -> FloatArray:
    fix = _solve(name, scene)
    assert fix.status.consistent, name  # five beacons without the orientation: often unverified
    np.testing.assert_allclose(fix.position_m, scene.position, rtol=0.0, atol=1e-6, err_msg=name)
    return fix.covariance_m2


@pytest.mark.parametrize("name", ["aoa", "adoa", "pose"])
@settings(max_examples=EXAMPLES)
@given(
    scene=scenes(5, noisy=False),
    extra=st.tuples(st.floats(-1.0, 2.0), st.floats(-1.0, 2.0), st.floats(0.6, 2.0)),
    extra_sigma_deg=st.floats(0.01, 10.0),
)
def test_one_more_beacon_never_raises_the_cramer_rao_bound(name, scene, extra, extra_sigma_deg):
    """At the truth, ``C(n + 1) <= C(n)`` in the matrix order: the extra beacon adds information
    ``(I - u u^T) / (sigma^2 R^2)`` (with the orientation unknown, to the 6-DoF bound), however poor it is."""
    beacon = np.array(extra)
    assume(np.linalg.norm(scene.beacons.positions - beacon, axis=1).min() > 1e-6)  # a map holds no shared positions
    beacons = BeaconMap([*scene.beacons.ids, "extra"], [*scene.beacons.positions, beacon])
    direction = body_directions(scene.position, beacon[None], scene.orientation)[0]
    bearings = Bearings(
        beacons.ids,
        [*scene.bearings.directions, direction],
        [*scene.bearings.sigma_rad, math.radians(extra_sigma_deg)],
    )
    fewer = _covariance_at_the_truth(name, scene)
    more = _covariance_at_the_truth(name, Scene(beacons, scene.position, scene.orientation, bearings))
    scale = float(np.trace(fewer))
    assert np.trace(more) <= scale * (1.0 + 1e-9)
    assert np.linalg.eigvalsh(fewer - more).min() >= -1e-9 * scale


@pytest.mark.parametrize("solver", [pose, adoa])
def test_four_beacons_three_in_a_line_have_two_poses(solver):
    """Under a corner of paper 000's grid, the bearings to B1, B2, B3 (in a line) and B4 fit two poses
    exactly: the truth and one 0.89 m away. The fix says ``ambiguous`` and holds both (it once said
    ``ok`` and held the other one only: SQPnP's one start cannot reach both; every triple's AP3P
    solutions do)."""
    beacons = GRID.subset(["B1", "B2", "B3", "B4"])
    truth = np.array([0.0, 0.0, 0.0])
    other = np.array([0.0, 0.8, 0.4])
    bearings = Bearings(beacons.ids, body_directions(truth, beacons.positions), math.radians(0.5))
    twin = Rotation.from_euler("x", math.atan2(0.8, 0.6))  # the other pose's orientation
    np.testing.assert_allclose(body_directions(other, beacons.positions, twin), bearings.directions, atol=1e-12)
    fix = solver(bearings, beacons)
    candidates = [fix.position_m, *fix.alternatives]
    assert fix.status is FixStatus.AMBIGUOUS
    assert min(np.linalg.norm(c - truth) for c in candidates) < 1e-6
