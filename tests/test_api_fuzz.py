"""The Python API on hostile arguments: a result, a status, or an ``optiloc.errors`` exception; never a
numpy, scipy, OpenCV or Python error from deep inside.

Hypothesis draws arrays of odd shapes (empty, ragged, one axis too many) and odd values (NaN, infinity,
1e308, 1e-320, zero, negative, text) for the public functions that take arrays from users: the
solvers and their batch forms, beacon maps and bearings, DOP, the geometry helpers and the simulator.
"""

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from optiloc.beacons import BeaconMap, grid_layout
from optiloc.bearings import Bearings
from optiloc.dop import dop, orientation_free_dop
from optiloc.errors import OptilocError
from optiloc.geometry import azimuth_polar, direction_from_azimuth_polar, unit_vectors
from optiloc.simulate import simulate_bearings
from optiloc.solve import adoa, aoa, aoa_batch, pose, pose_batch

ODD = [math.nan, math.inf, -math.inf, 0.0, -1.0, 1e308, -1e308, 1e-320, 1e154]
GRID = grid_layout(3, 3, 0.5, 1.0, center=(0.5, 0.5))
EXAMPLES = 40


def odd_numbers() -> st.SearchStrategy[float]:
    return st.one_of(st.sampled_from(ODD), st.floats(-10.0, 10.0))


def _filled(shape: tuple[int, ...]) -> st.SearchStrategy[np.ndarray]:
    """Arrays of ``shape`` of odd numbers."""
    size = math.prod(shape)
    return st.lists(odd_numbers(), min_size=size, max_size=size).map(lambda v: np.array(v, dtype=float).reshape(shape))


def odd_arrays(shape: tuple[int, ...]) -> st.SearchStrategy[Any]:
    """Mostly arrays near ``shape`` (the right one, one axis more or less, an empty one), some with odd
    values; sometimes not an array at all."""
    near = st.sampled_from([shape, shape[:-1], (*shape, 1), (0, *shape[1:]), (2, *shape), (shape[0], 2)])
    arrays = near.flatmap(_filled)
    junk = st.sampled_from([None, "x", [[1.0, 2.0], [3.0]], {"a": 1}, [], 3.0, [math.nan] * 3])
    return st.one_of(arrays, arrays, arrays, junk)


def _calls(draw: Callable[[Any], Any]) -> list[Callable[[], Any]]:
    beacons, directions = draw(odd_arrays((4, 3))), draw(odd_arrays((4, 3)))
    sigma = draw(st.one_of(odd_numbers(), odd_arrays((4,))))
    batch = draw(odd_arrays((2, 4, 3)))
    point = draw(odd_arrays((3,)))
    good = simulate_bearings(np.array([0.3, 0.6, 0.1]), GRID, sigma_rad=0.01, rng=0)
    return [
        lambda: BeaconMap(["a", "b", "c", "d"], beacons),
        lambda: Bearings(["B1", "B2", "B3", "B4"], directions, sigma),
        lambda: aoa(Bearings(["B1", "B2", "B3", "B4"], directions, sigma), GRID),
        lambda: pose(Bearings(good.ids, good.directions, good.sigma_rad), GRID, bounds=point),
        lambda: adoa(Bearings(good.ids, good.directions, good.sigma_rad), GRID, prior_m=point),
        lambda: aoa_batch(beacons, batch, sigma),
        lambda: pose_batch(GRID.positions[:4], batch, sigma),
        lambda: dop(point, beacons),
        lambda: orientation_free_dop(point, beacons),
        lambda: unit_vectors(directions),
        lambda: azimuth_polar(directions),
        lambda: direction_from_azimuth_polar(point, sigma),
        lambda: simulate_bearings(point, GRID, sigma_rad=sigma),
    ]


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_public_functions_answer_or_refuse_in_optiloc_terms(data):
    for call in _calls(data.draw):
        try:
            call()
        except OptilocError:
            pass
        except Exception as error:
            pytest.fail(f"{type(error).__name__} escaped: {error}")
