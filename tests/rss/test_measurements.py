"""RSS measurement files: long and wide, round trips and refusals that name the line and column."""

import math

import numpy as np
import pytest

from optiloc.errors import FileFormatError
from optiloc.rss import RssEpoch, load_rss, save_rss


def _epochs():
    return [
        RssEpoch(("A", "B", "C"), [0.5, 0.0, 0.25], [math.nan, 0.01, math.nan], 0.0, [0.1, 0.0, 1.0], [1.0, 2.0, 0.8]),
        RssEpoch(("B", "C"), [0.125, 1.5], math.nan, 0.5, [0.0, 0.0, 1.0], [1.5, 2.0, 0.8]),
    ]


@pytest.mark.parametrize("form", ["long", "wide"])
def test_round_trip(tmp_path, form):
    epochs = _epochs()
    back = load_rss(save_rss(epochs, tmp_path / f"{form}.csv", form))
    assert len(back) == 2
    for got, want in zip(back, epochs, strict=True):
        assert got.ids == want.ids and got.time_s == want.time_s
        np.testing.assert_array_equal(got.rss, want.rss)
        np.testing.assert_array_equal(got.sigma, want.sigma)
        assert got.normal is not None and want.normal is not None
        np.testing.assert_allclose(got.normal, want.normal, rtol=1e-15)
        np.testing.assert_array_equal(got.truth_m, want.truth_m)


def test_minimal_files(tmp_path):
    long = tmp_path / "long.csv"
    long.write_text("# readings\nt_s,id,rss\n0,A,1.5\n0,B,2\n1,A,3\n")
    epochs = load_rss(long)
    assert [e.ids for e in epochs] == [("A", "B"), ("A",)] and epochs[0].truth_m is None and epochs[0].normal is None
    assert np.isnan(epochs[0].sigma).all()
    wide = tmp_path / "wide.csv"
    wide.write_text("t_s,rss_A,rss_B\n0,1.5,\n1,,0\n")
    assert [(e.ids, e.rss.tolist()) for e in load_rss(wide)] == [(("A",), [1.5]), (("B",), [0.0])]


@pytest.mark.parametrize(
    ("text", "where", "message"),
    [
        ("", "", "the file is empty"),
        ("t_s,id,rss\n0,A,-1\n", "line 2", "rss: a reading must be >= 0"),
        ("t_s,id,rss\n0,A,nan\n", "line 2", "expected a finite number"),
        ("t_s,id,rss\n0,A,1\n0,A,2\n", "line 3", "appears twice"),
        ("t_s,id,rss,x_m\n0,A,1,2\n", "line 1", "give all of x_m,y_m,z_m"),
        ("t_s,id,rss,colour\n0,A,1,red\n", "line 1", "unknown column 'colour'"),
        ("t_s,id\n0,A\n", "line 1", "the long form needs"),
        ("t_s,a,b\n0,1,2\n", "line 1", "rss_<id> columns"),
        ("id,rss\nA,1\n", "line 1", "expected a t_s column"),
        ("t_s,id,rss,sigma\n0,A,1,0\n", "line 2", "standard deviation must be > 0"),
        ("t_s,id,rss,x_m,y_m,z_m\n0,A,1,0,0,0\n0,B,1,0,0,1\n", "line 3", "differ from line 2"),
        ("t_s,rss_A\n0,1\n0,2\n", "line 3", "appears twice"),
        ("t_s,rss_A,rss_B\n0,1\n", "line 2", "expected 3 values"),
        ("t_s,id,rss,nx,ny,nz\n0,A,1,0,0,0\n", "line 2", "non-zero vector"),
        ("t_s,id,rss\n", "", "holds no readings"),
    ],
)
def test_refusals_name_the_line(tmp_path, text, where, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(FileFormatError, match=message) as error:
        load_rss(path)
    assert error.value.where == where and str(path) in str(error.value)
