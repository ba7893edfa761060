"""Protection levels, ``unverified`` and ``unavailable``, and the check of a blunder's exclusion."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from optiloc.bearings import Bearings
from optiloc.errors import InputError
from optiloc.simulate import simulate_bearings
from optiloc.solve import FixStatus, aoa, pose
from optiloc.solve.core import CONSISTENCY_ALPHA
from optiloc.solve.fix import apply_alert_limit
from optiloc.solve.protection import exclusion_alternatives, fault_noncentrality, integrity_table
from tests.solve._helpers import GRID, SIGMA, TILT, exact

TRUTH = np.array([0.3, 0.6, 0.1])


def _turned(directions, rows, angles_rad, rng):
    """``directions`` with the bearings ``rows`` turned by ``angles_rad`` about random perpendicular axes."""
    out = directions.copy()
    for row, angle in zip(rows, angles_rad, strict=True):
        axis = np.cross(out[row], rng.normal(size=3))
        out[row] = Rotation.from_rotvec(axis / np.linalg.norm(axis) * angle).apply(out[row])
    return out


@pytest.mark.parametrize("solver", ["aoa", "pose"])
def test_no_fault_on_one_or_two_bearings_moves_a_fix_further_than_its_protection_allows(solver):
    """Linear RAIM: a fault that raises the chi-square statistic by ``s`` moves the fix by at most
    ``slope sqrt(s)``, the slope being the protection level's bias part over ``sqrt(lambda)``."""
    rng = np.random.default_rng(4)
    bearings = exact(TRUTH, TILT)
    solve = (lambda b: aoa(b, GRID, orientation=TILT, reject_blunders=False)) if solver == "aoa" else (
        lambda b: pose(b, GRID, reject_blunders=False)
    )  # fmt: skip
    clean = solve(Bearings(bearings.ids, bearings.directions, SIGMA))
    assert clean.ok and math.isfinite(clean.protection_level_m)
    table = integrity_table(2 * len(GRID), CONSISTENCY_ALPHA)
    dof = 2 * len(GRID) - (3 if solver == "aoa" else 6)
    spread = math.sqrt(np.linalg.eigvalsh(clean.covariance_m2)[-1])
    slope = (clean.protection_level_m - table[2, 0] * spread) / table[1, dof]
    assert slope > 0.0
    ratios = []
    for _ in range(60):
        rows = rng.choice(len(GRID), int(rng.integers(1, 3)), replace=False)
        faulty = _turned(bearings.directions, rows, rng.uniform(0.05, 0.5, len(rows)) * SIGMA, rng)
        fix = solve(Bearings(bearings.ids, faulty, SIGMA))
        statistic = len(GRID) * (fix.residual_rms_rad / SIGMA) ** 2
        ratios.append(np.linalg.norm(fix.position_m - TRUTH) / math.sqrt(statistic))
    assert max(ratios) <= slope * 1.02
    assert max(ratios) > 0.2 * slope  # the bound is not vacuous


def test_too_little_redundancy_leaves_a_fix_unverified():
    three = exact(TRUTH, TILT).subset([0, 2, 7])
    boxed = pose(three, GRID, bounds=(0.2, 0.5, 0.0, 0.4, 0.7, 0.2))
    assert boxed.status is FixStatus.UNVERIFIED and boxed.protection_level_m == math.inf
    assert boxed.as_dict()["protection_level_m"] is None  # JSON has no infinity
    # AOA: three bearings detect one blunder but not two; four check both
    assert aoa(exact(TRUTH).subset([0, 2, 7]), GRID).status is FixStatus.UNVERIFIED
    four = aoa(exact(TRUTH).subset([0, 2, 6, 8]), GRID)
    assert four.ok and math.isfinite(four.protection_level_m)
    assert aoa(exact(TRUTH), GRID).protection_level_m < four.protection_level_m


def test_noncentrality_meets_the_missed_detection_probability():
    from scipy.stats import chi2, ncx2

    for dof in (1, 4, 30):
        limit = chi2.isf(CONSISTENCY_ALPHA, dof)
        missed = ncx2.cdf(limit, dof, fault_noncentrality(dof, CONSISTENCY_ALPHA, 1e-3))
        assert missed == pytest.approx(1e-3, rel=1e-6)
    assert fault_noncentrality(0, CONSISTENCY_ALPHA, 1e-3) == math.inf


def test_an_alert_limit_makes_a_fix_unavailable():
    fix = aoa(Bearings(GRID.ids, exact(TRUTH).directions, SIGMA), GRID)
    assert fix.ok
    assert apply_alert_limit(fix, None) is fix
    assert apply_alert_limit(fix, 2 * fix.protection_level_m).ok
    assert apply_alert_limit(fix, 0.5 * fix.protection_level_m).status is FixStatus.UNAVAILABLE
    with pytest.raises(InputError, match="alert limit"):
        apply_alert_limit(fix, -1.0)


def test_an_exclusion_is_checked_against_every_other_one():
    rng = np.random.default_rng(2)
    bearings = simulate_bearings(TRUTH, GRID, orientation=TILT, sigma_rad=SIGMA, rng=rng)
    weights = bearings.weights
    rejected = np.zeros(len(GRID), dtype=bool)
    rejected[0] = True
    kept = Bearings(bearings.ids[1:], bearings.directions[1:], SIGMA)
    fix = pose(kept, GRID, reject_blunders=False)
    assert fix.orientation is not None
    rotation = fix.orientation.as_matrix()

    def rivals_of(directions):
        return exclusion_alternatives(
            GRID.positions, directions, weights, rejected, fix.position_m, rotation, known=False,
            false_alarm=CONSISTENCY_ALPHA,
        )  # fmt: skip

    # no blunder at all: leaving out any other bearing explains the epoch as well
    assert rivals_of(bearings.directions) >= len(GRID) - 3
    # a 15 deg blunder on bearing 0: only its own exclusion explains the epoch
    faulty = _turned(bearings.directions, [0], [math.radians(15.0)], rng)
    assert rivals_of(faulty) == 0


def test_the_scorer_scores_the_consistent_statuses():
    from optiloc import evaluate
    from optiloc.solve.fix import CONSISTENT_STATUSES

    # spelled out in optiloc.evaluate, which must not load the solvers
    assert evaluate._CONSISTENT == set(CONSISTENT_STATUSES) == {"ok", "unverified", "unavailable"}


@pytest.mark.parametrize("solver", ["aoa", "pose"])
def test_a_blunder_at_its_minimal_detectable_bias_is_detected_as_often_as_stated(solver):
    """``fault_detectable``'s boundary and the verdict's tests agree: a fault just above the minimal
    detectable bias is flagged ``inconsistent`` in at least ``1 - p_md`` of noisy epochs (up to the
    Monte Carlo's spread), one of half that size far less often."""
    from optiloc.simulate import perturb_directions
    from optiloc.solve.protection import MISSED_DETECTION, fault_detectable

    rng = np.random.default_rng(11)
    clean = exact(TRUTH, TILT).directions
    known = solver == "aoa"
    weights = np.full(len(GRID), SIGMA**-2)

    def faulty(size_sigmas):
        return _turned(clean, [4], [size_sigmas * SIGMA], np.random.default_rng(2))  # one fixed direction

    def detectable(size_sigmas):
        return fault_detectable(GRID.positions, faulty(size_sigmas), weights, TRUTH, TILT.as_matrix(), known=known,
                                false_alarm=CONSISTENCY_ALPHA)  # fmt: skip

    low, high = 1.0, 100.0
    assert not detectable(low) and detectable(high)
    for _ in range(30):
        low, high = (low, (low + high) / 2) if detectable((low + high) / 2) else ((low + high) / 2, high)

    def flagged(size_sigmas, epochs=200):
        count = 0
        for _ in range(epochs):
            noisy = Bearings(GRID.ids, perturb_directions(faulty(size_sigmas), SIGMA, rng), SIGMA)
            fix = (aoa(noisy, GRID, orientation=TILT, reject_blunders=False) if known
                   else pose(noisy, GRID, reject_blunders=False))  # fmt: skip
            count += fix.status is FixStatus.INCONSISTENT
        return count / epochs

    at_bias, at_half = flagged(high), flagged(0.5 * high)
    assert at_bias >= 1.0 - MISSED_DETECTION - 0.009  # 0.9 %: four binomial sigmas at 200 epochs
    assert at_half < 0.9


def test_a_blunder_that_cannot_be_pinned_down_is_not_rejected():
    """Three AOA bearings, one of them 10 deg off: every pair fits, so any of the three could be the
    blunder; the fix stays ``inconsistent`` with nothing rejected. A fourth bearing pins it down."""
    rng = np.random.default_rng(5)
    bearings = exact(TRUTH, TILT)
    faulty = _turned(bearings.directions, [2], [math.radians(10.0)], rng)
    three = Bearings([bearings.ids[k] for k in (0, 2, 7)], faulty[[0, 2, 7]], SIGMA)
    fix = aoa(three, GRID, orientation=TILT)
    assert fix.status is FixStatus.INCONSISTENT and fix.rejected_ids == ()
    four = Bearings([bearings.ids[k] for k in (0, 2, 6, 7)], faulty[[0, 2, 6, 7]], SIGMA)
    fix = aoa(four, GRID, orientation=TILT)
    assert fix.rejected_ids == (bearings.ids[2],) and fix.status.consistent
