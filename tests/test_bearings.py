import math

import numpy as np
import pytest

from optiloc.bearings import Bearings
from optiloc.errors import InputError


def test_bearings_are_normalised_and_read_only():
    bearings = Bearings(["A", "B"], [[0, 0, 2.0], [1.0, 0, 1.0]], [0.01, 0.02], time_s=1.5)
    np.testing.assert_allclose(np.linalg.norm(bearings.directions, axis=1), 1.0)
    assert not bearings.directions.flags.writeable
    assert len(bearings) == 2 and bearings.time_s == 1.5
    sub = bearings.subset([1])
    assert sub.ids == ("B",) and sub.sigma_rad[0] == 0.02


@pytest.mark.parametrize(
    ("ids", "directions", "sigma", "message"),
    [
        (["A", "A"], [[0, 0, 1], [0, 1, 1]], 0.01, "duplicate beacon ids A"),
        (["A"], [[np.nan, 0, 1]], 0.01, "NaN or infinite direction for A"),
        (["A"], [[0, 0, 0]], 0.01, "zero-length direction for A"),
        (["A", "B"], [[0, 0, 1]], 0.01, "2 ids but directions"),
        (["A"], [[0, 0, 1]], 0.0, r"angular sigma \[rad\] must be in"),
        (["A"], [[0, 0, 1]], 1e-320, r"angular sigma \[rad\] must be in"),
        (["A"], [[0, 0, 1]], math.inf, "angular sigma must be finite"),
    ],
)
def test_bad_bearings(ids, directions, sigma, message):
    with pytest.raises(InputError, match=message):
        Bearings(ids, directions, sigma)
