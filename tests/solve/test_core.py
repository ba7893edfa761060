import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from optiloc.beacons import BeaconMap, grid_layout
from optiloc.bearings import Bearings
from optiloc.errors import InputError
from optiloc.simulate import body_directions, perturb_directions, simulate_bearings
from optiloc.solve import (
    METHODS,
    Fix,
    FixBatch,
    FixStatus,
    adoa,
    adoa_batch,
    adoa_grid,
    adoa_grid_batch,
    aoa,
    aoa_batch,
    aoa_gauss_newton,
    aoa_gauss_newton_batch,
    method,
    pose,
    pose_batch,
)
from tests.solve._helpers import BOX, GRID, SIGMA, TILT, exact

POSITIONS = [np.array([0.3, 0.6, 0.1]), np.array([0.9, 0.1, 0.5]), np.array([0.05, 0.95, 0.0])]


@pytest.mark.parametrize("position", POSITIONS, ids=lambda p: str(p.tolist()))
def test_every_method_recovers_an_exact_pose(position):
    level = exact(position)
    tilted = exact(position, TILT)
    cases: list[tuple[Callable[..., Fix], Bearings, dict[str, Any]]] = [
        (aoa, tilted, {"orientation": TILT}),
        (aoa, level, {}),
        (aoa_gauss_newton, level, {}),
        (aoa_gauss_newton, tilted, {"orientation": TILT}),
        (adoa, tilted, {}),
        (pose, tilted, {}),
    ]
    for solver, bearings, options in cases:
        fix = solver(bearings, GRID, **options)
        assert fix.status is FixStatus.OK, solver.__name__
        np.testing.assert_allclose(fix.position_m, position, atol=1e-7, err_msg=solver.__name__)
        assert fix.used_ids == GRID.ids and fix.rejected_ids == ()
        assert fix.residual_rms_rad < 1e-6
    estimated = pose(tilted, GRID).orientation
    assert estimated is not None
    assert (estimated.inv() * TILT).magnitude() < 1e-9
    grid_fix = adoa_grid(tilted, GRID, bounds=BOX, step_m=0.05)
    assert np.max(np.abs(grid_fix.position_m - position)) <= 0.025 + 1e-9


def test_covariance_is_the_cramer_rao_bound_and_solvers_reach_it():
    rng = np.random.default_rng(5)
    position = np.array([0.3, 0.6, 0.1])
    trials = 4000
    clean = body_directions(position, GRID.positions, TILT)
    noisy = perturb_directions(np.broadcast_to(clean, (trials, 9, 3)), SIGMA, rng)
    known = aoa_batch(GRID.positions, noisy, SIGMA, orientation=TILT)
    free = pose_batch(GRID.positions, noisy, SIGMA)
    for batch, tolerance in ((known, 0.06), (free, 0.08)):
        errors = batch.positions_m - position
        empirical = np.sqrt(np.mean(np.sum(errors**2, axis=1)))
        bound = math.sqrt(np.trace(batch.covariance_m2[0]))
        assert empirical == pytest.approx(bound, rel=tolerance), batch.method
        assert batch.dop[0] == pytest.approx(bound / SIGMA, rel=0.02)
    # without the orientation the bound is larger: the orientation must be estimated too
    assert np.trace(free.covariance_m2[0]) > np.trace(known.covariance_m2[0])


def test_chi_square_false_alarm_rate():
    rng = np.random.default_rng(6)
    clean = body_directions(np.array([0.4, 0.3, 0.2]), GRID.positions)
    noisy = perturb_directions(np.broadcast_to(clean, (20000, 9, 3)), SIGMA, rng)
    batch = aoa_batch(GRID.positions, noisy, SIGMA)
    inconsistent = np.mean([status is FixStatus.INCONSISTENT for status in batch.status])
    assert 0.0003 < inconsistent < 0.003  # alpha = 1e-3


def test_batches_match_single_epochs():
    rng = np.random.default_rng(7)
    clean = body_directions(np.array([0.6, 0.4, 0.3]), GRID.positions, TILT)
    noisy = perturb_directions(np.broadcast_to(clean, (5, 9, 3)), SIGMA, rng)
    cases: list[tuple[Callable[..., FixBatch], Callable[..., Fix], dict[str, Any]]] = [
        (aoa_batch, aoa, {"orientation": TILT}),
        (aoa_gauss_newton_batch, aoa_gauss_newton, {"orientation": TILT}),
        (pose_batch, pose, {}),
        (adoa_batch, adoa, {}),
    ]
    for batch_solver, single, options in cases:
        batch = batch_solver(GRID.positions, noisy, SIGMA, ids=GRID.ids, **options)
        for k in range(5):
            one = single(Bearings(GRID.ids, noisy[k], SIGMA), GRID, reject_blunders=False, **options)
            np.testing.assert_allclose(batch.fix(k).position_m, one.position_m, atol=1e-9)
            assert batch.fix(k).status is one.status
    grid = adoa_grid_batch(GRID.positions, noisy[:2], SIGMA, bounds=BOX, step_m=0.05)
    np.testing.assert_array_equal(
        grid.fix(1).position_m,
        adoa_grid(Bearings(GRID.ids, noisy[1], SIGMA), GRID, bounds=BOX, step_m=0.05).position_m,
    )


@pytest.mark.parametrize("solver", [aoa, aoa_gauss_newton, adoa, pose])
def test_a_misidentified_beacon_is_rejected(solver):
    position = np.array([0.3, 0.6, 0.1])
    bearings = simulate_bearings(position, GRID, orientation=TILT, rng=11)
    directions = bearings.directions.copy()
    directions[2] = directions[6]  # B3 reported where B7 is: right direction, wrong id
    swapped = Bearings(bearings.ids, directions, SIGMA)
    options = {"orientation": TILT} if METHODS[solver.__name__.replace("_", "-")].needs_orientation else {}
    blunt = solver(swapped, GRID, reject_blunders=False, **options)
    assert blunt.status is FixStatus.INCONSISTENT
    fix = solver(swapped, GRID, **options)
    assert fix.ok
    assert fix.rejected_ids == ("B3",)
    assert "B3" not in fix.used_ids
    assert np.linalg.norm(fix.position_m - position) < 5 * math.sqrt(np.trace(fix.covariance_m2))


def test_too_few_beacons_degenerate_geometry_and_unknown_ids():
    one = Bearings(["B1"], [[0.0, 0.0, 1.0]])
    assert aoa(one, GRID).status is FixStatus.TOO_FEW_BEACONS
    assert np.all(np.isnan(aoa(one, GRID).position_m))
    two = exact(np.array([0.3, 0.6, 0.1])).subset([0, 1])
    assert pose(two, GRID).status is FixStatus.TOO_FEW_BEACONS
    # two bearings fix a point, but one redundant angle cannot show every blunder
    assert aoa(two, GRID).status is FixStatus.UNVERIFIED
    assert aoa(two, GRID).protection_level_m == math.inf
    stacked = BeaconMap(["low", "high"], [[0.0, 0.0, 1.0], [0.0, 0.0, 2.0]])  # in one direction
    fix = aoa(Bearings(["low", "high"], [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]), stacked)
    assert fix.status is FixStatus.DEGENERATE_GEOMETRY
    assert np.all(np.isnan(fix.position_m))
    strangers = Bearings([*GRID.ids, "X9"], [*exact(np.array([0.3, 0.6, 0.1])).directions, [0.0, 0.0, 1.0]])
    fix = aoa(strangers, GRID)
    assert fix.ok and fix.unknown_ids == ("X9",) and fix.rejected_ids == ()


def test_registry_and_bad_batch_input():
    assert set(METHODS) == {"aoa", "aoa-gauss-newton", "adoa", "adoa-grid", "pose", "rss"}
    assert method("pose").min_beacons == 3 and method("aoa").needs_orientation
    with pytest.raises(InputError, match="unknown method 'nope'"):
        method("nope")
    with pytest.raises(InputError, match=r"expected shape \(T, 9, 3\)"):
        aoa_batch(GRID.positions, np.zeros((2, 8, 3)))
    with pytest.raises(InputError, match="zero-length"):
        aoa_batch(GRID.positions, np.zeros((2, 9, 3)))
    with pytest.raises(InputError, match="bounds must be"):
        pose(exact(np.array([0.3, 0.6, 0.1])), GRID, bounds=(1, 0, 0, 0, 1, 1))
    with pytest.raises(InputError, match="search grid has"):
        adoa_grid(exact(np.array([0.3, 0.6, 0.1])), GRID, bounds=(0, 0, 0, 10, 10, 10), step_m=0.001)


def test_fix_as_dict():
    fix = pose(exact(np.array([0.3, 0.6, 0.1]), TILT), GRID)
    document = fix.as_dict()
    for key in (
        "position_m",
        "status",
        "dop",
        "covariance_m2",
        "residual_rms_rad",
        "rejected_ids",
        "rotation_quat",
    ):
        assert key in document
    assert document["status"] == "ok"
    assert len(document["rotation_quat"]) == 4


def test_the_blunder_search_stops_when_a_better_consensus_is_unlikely():
    from optiloc.solve.core import required_hypotheses

    assert required_hypotheses(10, 10, 4) == 1.0  # every subset is clean
    assert required_hypotheses(3, 10, 4) == math.inf  # no subset of four is
    # 9 of 10 inliers, pairs: a clean pair with probability 9/10 * 8/9 = 0.8, so log(0.001) / log(0.2)
    assert required_hypotheses(9, 10, 2) == pytest.approx(math.log(1e-3) / math.log(0.2))
    assert required_hypotheses(15, 16, 4) < 6 < required_hypotheses(10, 16, 4)


@pytest.mark.parametrize("solver", [adoa, pose])
def test_a_ghost_among_many_bearings_is_rejected_without_the_second_round(solver, monkeypatch):
    from optiloc.solve import multistart

    beacons = grid_layout(5, 4, 1.0, 2.8, center=(2.0, 1.5))
    position = np.array([1.7, 1.2, 0.8])
    bearings = simulate_bearings(position, beacons, orientation=TILT, rng=4)
    directions = bearings.directions.copy()
    directions[7] = body_directions(position, beacons.positions[7] + [0.7, 0.3, 0.0], TILT)
    ghosted = Bearings(bearings.ids, directions, SIGMA)

    def no_second_round(*args, **kwargs):
        raise AssertionError("the second round of starts ran")

    monkeypatch.setattr(multistart, "_more_starts", no_second_round)
    fix = solver(ghosted, beacons)
    assert fix.ok and fix.rejected_ids == (bearings.ids[7],)
    assert np.linalg.norm(fix.position_m - position) < 5 * math.sqrt(np.trace(fix.covariance_m2))


def test_a_kernel_gets_one_array_type_whatever_it_was_handed():
    """Read-only, strided and integer inputs become writeable C-contiguous float arrays (numba would
    compile each kind once more); a suitable array is handed over as it is, not copied."""
    from optiloc._validate import kernel_array

    frozen = np.arange(6.0).reshape(2, 3)
    frozen.flags.writeable = False
    strided = np.arange(12.0).reshape(2, 6)[:, ::2]
    for given in (frozen, strided, [[0, 1, 2], [3, 4, 5]]):
        array = kernel_array(given)
        assert array.dtype == np.float64 and array.flags.c_contiguous and array.flags.writeable
        np.testing.assert_array_equal(array, np.asarray(given, dtype=float))
    ready = np.zeros((2, 3))
    assert kernel_array(ready) is ready
    spread = kernel_array(np.eye(3), (4, 3, 3))
    assert spread.shape == (4, 3, 3) and spread.flags.writeable
    spread[0, 0, 0] = 5.0  # a copy of the broadcast, not one matrix seen four times
    assert spread[1, 0, 0] == 1.0
