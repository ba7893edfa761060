import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from optiloc.errors import InputError
from optiloc.geometry import (
    FieldOfView,
    as_vectors,
    azimuth_is_defined,
    azimuth_polar,
    body_to_global,
    direction_from_azimuth_polar,
    directions_and_ranges,
    global_to_body,
    unit_vectors,
)


@pytest.mark.parametrize(
    ("direction", "azimuth", "polar"),
    [
        ((1.0, 0.0, 0.0), 0.0, math.pi / 2),
        ((0.0, 1.0, 1.0), math.pi / 2, math.pi / 4),
        ((-1.0, 0.0, 0.0), math.pi, math.pi / 2),
        ((-1.0, -0.0, 0.0), math.pi, math.pi / 2),
        ((1.0, -1.0, -math.sqrt(2.0)), -math.pi / 4, 3 * math.pi / 4),
        ((0.0, 0.0, 5.0), 0.0, 0.0),
        ((-0.0, -0.0, 1.0), 0.0, 0.0),
        ((0.0, 0.0, -2.0), 0.0, math.pi),
    ],
)
def test_azimuth_polar_known_directions(direction, azimuth, polar):
    phi, theta = azimuth_polar(direction)
    assert phi == pytest.approx(azimuth, abs=1e-15)
    assert theta == pytest.approx(polar, abs=1e-15)


def test_azimuth_rule_at_zenith_and_nadir_is_zero_and_flagged():
    directions = np.array([[0.0, 0.0, 1.0], [-0.0, -0.0, -1.0], [1e-14, -1e-14, 1.0], [1e-3, 0.0, 1.0]])
    phi, _ = azimuth_polar(directions)
    assert np.all(np.isfinite(phi))
    np.testing.assert_array_equal(phi[:3], 0.0)
    np.testing.assert_array_equal(azimuth_is_defined(directions), [False, False, False, True])


@pytest.mark.parametrize("bad", [[np.nan, 0.0, 1.0], [np.inf, 0.0, 1.0], [0.0, 0.0, 0.0]])
def test_bad_directions_raise(bad):
    with pytest.raises(InputError):
        azimuth_polar(bad)


def test_wrong_shape_is_a_value_error_naming_the_shape():
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\).*\(4, 2\)"):
        as_vectors(np.zeros((4, 2)))


@given(
    st.floats(-math.pi + 1e-6, math.pi),
    st.floats(1e-6, math.pi - 1e-6),
)
def test_angles_direction_round_trip(azimuth, polar):
    direction = direction_from_azimuth_polar(azimuth, polar)
    assert np.linalg.norm(direction) == pytest.approx(1.0)
    phi, theta = azimuth_polar(direction)
    assert theta == pytest.approx(polar, abs=1e-12)
    assert math.remainder(float(phi) - azimuth, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


@given(st.lists(st.floats(-10, 10), min_size=3, max_size=3).filter(lambda v: np.linalg.norm(v) > 1e-3))
def test_direction_angles_round_trip(vector):
    u = unit_vectors(vector)
    np.testing.assert_allclose(direction_from_azimuth_polar(*azimuth_polar(u)), u, atol=1e-12)


def test_direction_from_angles_broadcasts():
    out = direction_from_azimuth_polar(np.zeros((4, 1)), np.linspace(0.1, 1.0, 5))
    assert out.shape == (4, 5, 3)


def test_body_global_round_trip_single_and_batch():
    rng = np.random.default_rng(1)
    vectors = rng.normal(size=(6, 4, 3))
    single = Rotation.from_euler("xyz", [10, -20, 30], degrees=True)
    np.testing.assert_allclose(global_to_body(single, body_to_global(single, vectors)), vectors)
    np.testing.assert_allclose(body_to_global(single, vectors[0, 0]), single.apply(vectors[0, 0]))
    batch = Rotation.random(6, random_state=2)
    rotated = body_to_global(batch, vectors)
    np.testing.assert_allclose(rotated[3], batch[3].apply(vectors[3]))
    np.testing.assert_allclose(global_to_body(batch, rotated), vectors)
    with pytest.raises(InputError, match="batch of 6 rotations"):
        body_to_global(batch, vectors[:2])


def test_directions_and_ranges():
    directions, ranges = directions_and_ranges([[0.0, 0.0, 0.0], [1.0, 1.0, 0.0]], [[0, 0, 2.0], [3.0, 4.0, 0]])
    assert directions.shape == (2, 2, 3)
    np.testing.assert_allclose(ranges, [[2.0, 5.0], [math.sqrt(6.0), math.sqrt(13.0)]])
    np.testing.assert_allclose(np.linalg.norm(directions, axis=-1), 1.0)
    with pytest.raises(InputError, match="coincides"):
        directions_and_ranges([0.0, 0.0, 2.0], [[0, 0, 2.0]])


def test_field_of_view():
    fov = FieldOfView.from_degrees(120.0, 3.0)
    assert fov.max_polar_rad == pytest.approx(math.radians(60))
    assert fov.full_angle_rad == pytest.approx(math.radians(120))
    inside = fov.contains(direction_from_azimuth_polar(0.3, np.radians([0.0, 2.9, 3.0, 45.0, 60.0, 60.1, 170])))
    np.testing.assert_array_equal(inside, [False, False, True, True, True, False, False])


@pytest.mark.parametrize(
    ("fov_deg", "min_deg"), [(0.0, 0.0), (-10.0, 0.0), (400.0, 0.0), (math.nan, 0.0), (60, 30), (60, -1)]
)
def test_impossible_field_of_view(fov_deg, min_deg):
    with pytest.raises(InputError, match="field of view"):
        FieldOfView.from_degrees(fov_deg, min_deg)
