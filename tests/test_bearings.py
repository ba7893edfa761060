import math

import numpy as np
import pytest

from optiloc.bearings import Bearings, load_bearings, save_bearings
from optiloc.errors import FileFormatError, InputError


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
        (["A"], [[0, 0, 1]], 0.0, "sigma must be positive"),
    ],
)
def test_bad_bearings(ids, directions, sigma, message):
    with pytest.raises(InputError, match=message):
        Bearings(ids, directions, sigma)


def test_round_trip_and_epochs(tmp_path):
    epochs = [
        Bearings(["A", "B"], [[0.1, 0.2, 0.9], [-0.3, 0.1, 0.8]], 0.01, 0.0),
        Bearings(["B", "C"], [[0.0, 0.0, 1.0], [0.5, 0.5, 0.5]], 0.02, 0.25),
    ]
    loaded = load_bearings(save_bearings(epochs, tmp_path / "b.csv"))
    assert [e.ids for e in loaded] == [("A", "B"), ("B", "C")]
    assert [e.time_s for e in loaded] == [0.0, 0.25]
    for got, want in zip(loaded, epochs, strict=True):
        np.testing.assert_allclose(got.directions, want.directions, rtol=0, atol=3e-16)
        np.testing.assert_allclose(got.sigma_rad, want.sigma_rad, rtol=1e-15)


def test_angles_columns_and_sigma_override(tmp_path):
    path = tmp_path / "angles.csv"
    path.write_text("t_s,id,azimuth_deg,polar_deg\n0,A,90,30\n0,B,0,0\n")
    (epoch,) = load_bearings(path, sigma_rad=0.005)
    np.testing.assert_allclose(epoch.directions[0], [0.0, 0.5, math.sqrt(3) / 2], atol=1e-15)
    np.testing.assert_allclose(epoch.directions[1], [0.0, 0.0, 1.0])
    np.testing.assert_array_equal(epoch.sigma_rad, [0.005, 0.005])
    (default,) = load_bearings(path)
    assert default.sigma_rad[0] == pytest.approx(math.radians(1.0))


@pytest.mark.parametrize(
    ("text", "where", "message"),
    [
        ("t_s,id,x,y,z\n0,A,0,0,1\n", "line 1", "expected the columns"),
        ("t_s,id,ux,uy,uz\n0,A,0,0\n", "line 2", "expected 5 values"),
        ("t_s,id,ux,uy,uz\n0,A,0,zero,1\n", "line 2", "uy: expected a finite number"),
        ("t_s,id,ux,uy,uz\n0,A,0,0,0\n", "line 2", "is zero"),
        ("t_s,id,ux,uy,uz\n0,A,0,0,1\n0,A,0,1,1\n", "line 3", "appears twice"),
        ("t_s,id,ux,uy,uz,sigma_deg\n0,A,0,0,1,-1\n", "line 2", "sigma must be positive"),
        ("t_s,id,ux,uy,uz\n", "", "holds no bearings"),
        ("", "", "empty"),
    ],
)
def test_bad_bearing_files(tmp_path, text, where, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(FileFormatError) as caught:
        load_bearings(path)
    assert caught.value.where == where
    assert message in caught.value.message
