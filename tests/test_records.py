import math
import subprocess
import sys
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from optiloc.bearings import Bearings
from optiloc.errors import FileFormatError
from optiloc.locate import Located
from optiloc.records import (
    FIX_COLUMNS,
    FixesWriter,
    TruthWriter,
    fix_row,
    load_bearings,
    load_fixes,
    load_truth,
    save_bearings,
)
from optiloc.render import FrameTruth, Renderer
from optiloc.solve import Fix, FixStatus
from optiloc.solve.fix import no_fix
from tests.scenes import STATIC, small_scene

FIXES_HEADER = (
    "t_s,window_start_s,window_end_s,status,method,x_m,y_m,z_m,sigma_x_m,sigma_y_m,sigma_z_m,dop,residual_deg,"
    "protection_m,qx,qy,qz,qw,spots,identified,unidentified,identified_ids,used_ids,rejected_ids,unknown_ids,note"
)


def _windows():
    """A window with a fix (orientation, rejected and unknown ids, a note that needs quoting) and one without."""
    fix = Fix(
        position_m=np.array([0.942, 0.535, 0.815]), status=FixStatus.OK, method="pose",
        covariance_m2=np.diag([4e-8, 9e-8, 1.6e-7]), dop=0.5675725, residual_rms_rad=3.5e-5,
        used_ids=("B2", "B1", "B5"), rejected_ids=("B9",), unknown_ids=("X1",),
        orientation=Rotation.from_euler("z", 30, degrees=True), time_s=0.25,
    )  # fmt: skip
    located = Located(fix, 0.0, 0.5, 5, ("B1", "B2", "B5", "B9"), 1, 'one "quoted", with a comma')
    nothing = Located(no_fix(FixStatus.TOO_FEW_BEACONS, "aoa", (), 0.75), 0.5, 1.0, 0, (), 0, "no spots")
    return located, nothing


def test_fixes_header_and_rows_are_the_documented_text(tmp_path):
    located, nothing = _windows()
    assert ",".join(FIX_COLUMNS) == FIXES_HEADER
    assert tuple(fix_row(located)) == FIX_COLUMNS
    with FixesWriter(tmp_path / "fixes.csv") as writer:
        writer.write(located)
        writer.write(nothing)
    assert writer.count == 2
    # 9 significant digits, NaN as an empty cell (a fix built by hand states no protection level), ids
    # joined by spaces, csv quoting, CRLF line ends
    assert (tmp_path / "fixes.csv").read_bytes().decode().split("\r\n") == [
        FIXES_HEADER,
        "0.25,0,0.5,ok,pose,0.942,0.535,0.815,0.0002,0.0003,0.0004,0.5675725,0.00200535228,,0,0,0.258819045,"
        '0.965925826,5,4,1,B1 B2 B5 B9,B2 B1 B5,B9,X1,"one ""quoted"", with a comma"',
        "0.75,0.5,1,too_few_beacons,aoa,,,,,,,,,,,,,,0,0,0,,,,,no spots",
        "",
    ]


def test_protection_levels_round_trip(tmp_path):
    located, nothing = _windows()
    unbounded = replace(located, fix=replace(located.fix, status=FixStatus.UNVERIFIED, protection_level_m=math.inf))
    bounded = replace(located, fix=replace(located.fix, protection_level_m=0.125))
    with FixesWriter(tmp_path / "fixes.csv") as writer:
        for window in (nothing, unbounded, bounded):
            writer.write(window)
    fixes = load_fixes(tmp_path / "fixes.csv")
    np.testing.assert_array_equal(fixes.protection_m, [math.nan, math.inf, 0.125])
    assert fixes.status[1] == "unverified"


def test_fixes_round_trip(tmp_path):
    located, nothing = _windows()
    with FixesWriter(tmp_path / "fixes.csv") as writer:
        writer.write(located)
        writer.write(nothing)
    fixes = load_fixes(tmp_path / "fixes.csv")
    assert len(fixes) == 2
    np.testing.assert_array_equal(fixes.times_s, [0.25, 0.75])
    np.testing.assert_array_equal(fixes.window_start_s, [0.0, 0.5])
    np.testing.assert_array_equal(fixes.window_end_s, [0.5, 1.0])
    assert fixes.status == ("ok", "too_few_beacons") and fixes.method == ("pose", "aoa")
    np.testing.assert_allclose(fixes.positions_m[0], located.fix.position_m, rtol=5e-10)
    np.testing.assert_allclose(fixes.sigma_m[0], [2e-4, 3e-4, 4e-4], rtol=5e-10)
    assert fixes.dop[0] == pytest.approx(0.5675725, rel=5e-10)
    assert np.isnan(fixes.positions_m[1]).all() and np.isnan(fixes.sigma_m[1]).all() and np.isnan(fixes.dop[1])
    assert fixes.identified_ids == (("B1", "B2", "B5", "B9"), ())
    assert fixes.used_ids == (("B2", "B1", "B5"), ())


def test_fixes_without_the_optional_columns(tmp_path):
    path = tmp_path / "short.csv"
    path.write_text("t_s,status,x_m,y_m,z_m\n0.25,ok,1,2,3\n")
    fixes = load_fixes(path)
    np.testing.assert_array_equal(fixes.positions_m, [[1.0, 2.0, 3.0]])
    assert np.isnan(fixes.sigma_m).all() and np.isnan(fixes.window_start_s).all()
    assert fixes.method == ("",) and fixes.identified_ids == ((),)


def _refusal(load: Callable[[Path], object], tmp_path: Path, text: str) -> FileFormatError:
    """The error ``load`` raises on a file holding ``text``; it names that file."""
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(FileFormatError) as caught:
        load(path)
    assert caught.value.path == str(path)
    return caught.value


@pytest.mark.parametrize(
    ("text", "where", "message"),
    [
        ("t_s,x_m\n0.25,1\n", "line 1", "missing column(s) status, y_m, z_m; expected a fixes CSV"),
        ("t_s,status,x_m,y_m,z_m\n0.25,ok,1,2,3\n0.5,ok,1,two,3\n", "line 3", "y_m: expected a number, got 'two'"),
        ("t_s,status,x_m,y_m,z_m\n0.25,ok,1,2,3\n\n0.5,ok,1,2,3 m\n", "line 4", "z_m: expected a number"),
        ("t_s,status,x_m,y_m,z_m\n", "", "no fixes"),
    ],
)
def test_bad_fixes_files(tmp_path, text, where, message):
    error = _refusal(load_fixes, tmp_path, text)
    assert error.where == where and message in error.message


def test_a_truth_row_is_the_documented_text(tmp_path):
    truth = FrameTruth(
        index=3, time_s=0.0125, position_m=np.array([0.5, 0.25, 0.2]), rotation=Rotation.identity(), segment=1,
        moving=True, pixels_px=np.array([[10.5, 20.25], [np.nan, np.nan]]), visible=np.array([True, False]),
        signal_e=np.array([1234.5678, 0.0]), drawn=np.array([True, False]),
    )  # fmt: skip
    with TruthWriter(tmp_path / "truth.csv", ("A", "B")) as writer:
        writer.write(truth)
    assert (tmp_path / "truth.csv").read_bytes().decode().split("\r\n") == [
        "frame,t_s,x_m,y_m,z_m,qx,qy,qz,qw,segment,moving,"
        "A_u_px,A_v_px,A_visible,A_signal_e,B_u_px,B_v_px,B_visible,B_signal_e",
        "3,0.012500000,0.500000000,0.250000000,0.200000000,0.000000000000,0.000000000000,0.000000000000,"
        "1.000000000000,1,1,10.500000,20.250000,1,1234.568,,,0,0.000",
        "",
    ]
    read = load_truth(tmp_path / "truth.csv")
    assert read.ids == ("A", "B") and list(read.frames) == [3] and list(read.segment) == [1]
    assert read.moving.tolist() == [True] and read.visible.tolist() == [[True, False]]
    np.testing.assert_array_equal(read.pixels_px[0, 0], [10.5, 20.25])
    assert np.isnan(read.pixels_px[0, 1]).all()
    np.testing.assert_array_equal(read.signal_e, [[1234.568, 0.0]])


def test_truth_files_round_trip(tmp_path):
    scene = small_scene(trajectory=STATIC)
    renderer = Renderer(scene, noise=False)
    with TruthWriter(tmp_path / "truth.csv", scene.beacons.ids) as writer:
        for index in (0, 100, 200, 300):
            writer.write(renderer.truth(index))
    truth = load_truth(tmp_path / "truth.csv")
    assert truth.ids == scene.beacons.ids and list(truth.frames) == [0, 100, 200, 300]
    assert list(truth.segment) == [0, 0, 1, 1]
    expected = renderer.truth(200)
    assert np.allclose(truth.positions_m[2], expected.position_m)
    assert (truth.rotations[2] * expected.rotation.inv()).magnitude() < 1e-11
    assert np.array_equal(truth.visible[2], expected.visible)
    assert np.allclose(truth.pixels_px[2][expected.visible], expected.pixels_px[expected.visible], atol=1e-6)
    assert np.array_equal(np.isnan(truth.pixels_px[2, :, 0]), ~expected.drawn)
    assert np.allclose(truth.signal_e[2], expected.signal_e, atol=5e-4)
    assert np.allclose(truth.position_at(np.array([50 / 240])), [[0.463, 0.328, 0.22]])


_TRUTH_HEADER = "frame,t_s,x_m,y_m,z_m,qx,qy,qz,qw,segment,moving,A_u_px,A_v_px,A_visible,A_signal_e\n"
_TRUTH_ROW = "0,0,0,0,0,0,0,0,1,0,0,1,2,1,5\n"


@pytest.mark.parametrize(
    ("text", "where", "message"),
    [
        ("", "", "no frames; expected a header and a row per frame"),
        (_TRUTH_HEADER, "", "no frames"),
        ("frame,t_s,x,y,z\n0,0,0,0,0\n", "line 1", "expected the columns frame,t_s,x_m,y_m,z_m,qx"),
        (_TRUTH_HEADER[:-1] + ",A_v\n" + "0," * 15 + "0\n", "line 1", "expected the columns"),
        (_TRUTH_HEADER + _TRUTH_ROW + _TRUTH_ROW[:-3] + "\n", "line 3", "expected 15 values, got 14"),
        (_TRUTH_HEADER + _TRUTH_ROW.replace("0,0,0,0", "0,0,0,abc", 1), "line 2", "y_m: expected a number, got 'abc'"),
    ],
)  # fmt: skip
def test_bad_truth_files(tmp_path, text, where, message):
    error = _refusal(load_truth, tmp_path, text)
    assert error.where == where and message in error.message


def test_bearings_round_trip_and_epochs(tmp_path):
    epochs = [
        Bearings(["A", "B"], [[0.1, 0.2, 0.9], [-0.3, 0.1, 0.8]], 0.01, 0.0),
        Bearings(["B", "C"], [[0.0, 0.0, 1.0], [0.5, 0.5, 0.5]], 0.02, 0.25),
    ]
    path = save_bearings(epochs, tmp_path / "b.csv")
    assert path.read_text().splitlines()[0] == "t_s,id,ux,uy,uz,sigma_deg"
    loaded = load_bearings(path)
    assert [e.ids for e in loaded] == [("A", "B"), ("B", "C")]
    assert [e.time_s for e in loaded] == [0.0, 0.25]
    for got, want in zip(loaded, epochs, strict=True):
        np.testing.assert_allclose(got.directions, want.directions, rtol=0, atol=3e-16)
        np.testing.assert_allclose(got.sigma_rad, want.sigma_rad, rtol=1e-15)


def test_bearings_angle_columns_and_sigma_override(tmp_path):
    path = tmp_path / "angles.csv"
    path.write_text("t_s,id,azimuth_deg,polar_deg\n0,A,90,30\n0,B,0,0\n")
    (epoch,) = load_bearings(path, sigma_rad=0.005)
    np.testing.assert_allclose(epoch.directions[0], [0.0, 0.5, math.sqrt(3) / 2], atol=1e-15)
    np.testing.assert_allclose(epoch.directions[1], [0.0, 0.0, 1.0])
    np.testing.assert_array_equal(epoch.sigma_rad, [0.005, 0.005])
    (default,) = load_bearings(path)
    assert default.sigma_rad[0] == pytest.approx(math.radians(1.0))


def test_a_long_bearings_file_is_read_in_little_more_memory_than_its_size(tmp_path):
    """Streamed: the text is never held whole, and a row costs a few dozen bytes (it cost about ten
    times its text when the file was read at once)."""
    import tracemalloc

    rng = np.random.default_rng(0)
    directions = rng.normal(size=(2000, 10, 3))
    ids = [f"H{k:03d}" for k in range(10)]
    path = save_bearings((Bearings(ids, d, 0.01, t / 60) for t, d in enumerate(directions)), tmp_path / "long.csv")
    tracemalloc.start()
    try:
        epochs = load_bearings(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert len(epochs) == 2000 and epochs[-1].ids == tuple(ids)
    assert peak < 3 * path.stat().st_size  # the epochs read take about 1x of it


def test_a_file_that_is_not_utf8_is_refused_at_its_line(tmp_path):
    path = tmp_path / "latin.csv"
    path.write_bytes(b"t_s,id,ux,uy,uz\n0,A,0,0,1\n0,\xe9,0,0,1\n")
    with pytest.raises(FileFormatError, match="not UTF-8") as caught:
        load_bearings(path)
    assert caught.value.path == str(path) and caught.value.where == "line 3"


@pytest.mark.parametrize(
    ("text", "where", "message"),
    [
        ("t_s,id,x,y,z\n0,A,0,0,1\n", "line 1", "expected the columns"),
        ("t_s,id,ux,uy,uz\n0,A,0,0\n", "line 2", "expected 5 values"),
        ("t_s,id,ux,uy,uz\n0,A,0,zero,1\n", "line 2", "uy: expected a finite number"),
        ("t_s,id,ux,uy,uz\n0,A,0,0,0\n", "line 2", "is zero"),
        ("t_s,id,ux,uy,uz\n0,A,0,0,1\n0,A,0,1,1\n", "line 3", "appears twice"),
        ("t_s,id,ux,uy,uz,sigma_deg\n0,A,0,0,1,-1\n", "line 2", "sigma must be in"),
        ("t_s,id,ux,uy,uz,sigma_deg\n0,A,0,0,1,1e-320\n", "line 2", "sigma must be in"),
        ("t_s,id,ux,uy,uz\n", "", "holds no bearings"),
        ("", "", "empty"),
    ],
)
def test_bad_bearing_files(tmp_path, text, where, message):
    error = _refusal(load_bearings, tmp_path, text)
    assert error.where == where and message in error.message


@pytest.mark.parametrize("load", [load_fixes, load_truth, load_bearings])
def test_a_missing_file_is_named(tmp_path, load):
    with pytest.raises(FileFormatError, match="no such file") as caught:
        load(tmp_path / "absent.csv")
    assert caught.value.path == str(tmp_path / "absent.csv")


def test_reading_records_loads_neither_the_renderer_nor_the_runner():
    """Scoring a real recording's fixes needs neither the renderer nor the runner (nor their numba kernels)."""
    heavy = ("optiloc.render", "optiloc.locate", "optiloc.extract", "optiloc._noise", "optiloc._spots", "cv2", "numba")
    code = f"import sys, optiloc.records, optiloc.evaluate; print(sorted(set(sys.modules) & set({heavy!r})))"
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert loaded.strip() == "[]"
