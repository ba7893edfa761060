import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from optiloc.beacons import LAYOUTS, cell_layout
from optiloc.dop import dop, orientation_free_dop
from optiloc.errors import InputError
from optiloc.geometry import tangent_basis
from optiloc.montecarlo import PAPER_000_RESULTS_M, cell_monte_carlo, experiment_beacons, paper_experiment
from optiloc.plot import new_figure, plot_monte_carlo


@pytest.mark.parametrize("layout", LAYOUTS)
def test_default_solver_reaches_the_cramer_rao_bound(layout):
    """Issue 3: h = a = 1 m, sigma 1 deg; mean empirical RMSE within 5 % of the mean CRB."""
    result = cell_monte_carlo(layout, trials=300, method_name="aoa")
    assert result.failures.sum() == 0
    # 300 trials x >= 54 positions: the ratio's own standard error is below 0.5 %
    assert result.ratio == pytest.approx(1.0, abs=0.05)
    np.testing.assert_allclose(
        result.crb_m,
        math.radians(1.0) * dop(result.points_m, cell_layout(layout), convention="isotropic").dop,
    )


def test_orientation_free_solvers_against_their_own_bound():
    for name in ("pose", "adoa"):
        result = cell_monte_carlo("square", trials=60, step_m=0.25, method_name=name)
        assert result.ratio == pytest.approx(1.0, abs=0.1), name
    known = cell_monte_carlo("square", trials=60, step_m=0.25)
    assert result.mean_crb_m > 2 * known.mean_crb_m  # estimating the orientation costs accuracy


def _numerical_pose_bound(position, beacons, rotation):
    """Position block of the inverse 6-DoF Fisher information, by finite differences."""
    u = beacons - position
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    measured = rotation.inv().apply(u)
    e1, e2 = tangent_basis(measured)

    def residual(x):
        turned = rotation * Rotation.from_rotvec(x[3:])
        v = beacons - x[:3]
        v = turned.inv().apply(v / np.linalg.norm(v, axis=1, keepdims=True))
        return np.concatenate([np.sum(e1 * v, axis=1), np.sum(e2 * v, axis=1)])

    x0 = np.concatenate([position, np.zeros(3)])
    step = 1e-7
    jacobian = np.column_stack([(residual(x0 + step * e) - residual(x0 - step * e)) / (2 * step) for e in np.eye(6)])
    return math.sqrt(np.trace(np.linalg.inv(jacobian.T @ jacobian)[:3, :3]))


def test_orientation_free_dop_against_finite_differences():
    beacons = experiment_beacons().positions
    for position, rotation in [
        (np.array([0.3, 0.6, 0.1]), Rotation.identity()),
        (np.array([0.8, 0.2, 0.5]), Rotation.from_euler("xyz", [10, -20, 75], degrees=True)),
    ]:
        value = orientation_free_dop(position, beacons).dop
        assert value == pytest.approx(_numerical_pose_bound(position, beacons, rotation), rel=1e-6)
        assert value > dop(position, beacons, convention="isotropic").dop
    result = orientation_free_dop(np.zeros((2, 4, 3)), cell_layout("hexagon"))
    assert result.dop.shape == (2, 4) and result.available.all()
    assert not orientation_free_dop(
        [0.0, 0.0, 0.0], cell_layout("square").positions[:3] * [1, 1, 0] + [0, 0, 1]
    ).undefined
    with pytest.raises(InputError, match="at least 3 beacons"):
        orientation_free_dop([0.0, 0.0, 0.0], cell_layout("square").positions[:2])


def test_paper_experiment_in_simulation():
    points, rows = paper_experiment(repetitions=3, grid_step_m=0.05)
    assert points.shape == (12, 3)
    assert np.all((points >= 0.0) & (points <= 1.0))
    errors = {row.method: row for row in rows}
    assert set(errors) == {"aoa-gauss-newton", "aoa", "adoa-grid", "adoa", "pose"}
    assert errors["aoa"].paper_m == 0.014
    assert errors["pose"].paper_m == PAPER_000_RESULTS_M["adoa"] == 0.039
    for row in rows:
        assert row.failures == 0
        # 36 fixes per method: the RMS error is within about 25 % of the bound (the grid adds its step)
        assert 0.75 * row.rms_crb_m < row.rms_error_m < 1.3 * row.rms_crb_m, row.method
        assert row.mean_error_m < row.rms_error_m
    # knowing the orientation is worth a factor of about 2.5 here, as in the paper (1.4 vs 3.9 cm)
    assert errors["aoa"].mean_error_m < 0.6 * errors["adoa"].mean_error_m


def test_monte_carlo_plot_and_errors():
    result = cell_monte_carlo("triangle", trials=10, step_m=0.3)
    _, axes = new_figure(2)
    assert plot_monte_carlo([result, result], axes) == axes
    assert len(axes[1].collections) == 2
    with pytest.raises(InputError, match="trials"):
        cell_monte_carlo("triangle", trials=1)
    with pytest.raises(InputError, match="unknown method"):
        cell_monte_carlo("triangle", method_name="guess")
