import pytest

from tests.cli._helpers import run, run_json


def test_tdoa_simulate(capsys, tmp_path):
    """``optiloc tdoa simulate``: paper 002's point, grid and room sweep, noise-free unless asked."""
    point = run_json(capsys, "tdoa", "simulate", "--point", "2.5,2", "--plot", str(tmp_path / "fig3.png"))
    assert point["estimate_m"] == pytest.approx([2.5, 2.0, 0.85], abs=1e-9) and point["status"] == "ok"
    assert (tmp_path / "fig3.png").stat().st_size > 0
    noisy = run_json(capsys, "tdoa", "simulate", "--noise", "distance:1e-3", "--trials", "50")
    assert 0.03 < noisy["rms_error_m"] < 0.3 and noisy["crb_rms_m"] == pytest.approx(0.116, abs=0.001)
    grid = run_json(capsys, "tdoa", "simulate", "--grid", "0.5", "--plot", str(tmp_path / "fig6.png"))
    assert grid["points"] == 100 and grid["max_error_nearest_m"] < 1e-6
    rooms = run_json(capsys, "tdoa", "simulate", "--rooms", "1,2", "--noise", "distance:1e-3")
    assert [row["size_m"] for row in rooms["rooms"]] == [1.0, 2.0]
    longer = run_json(capsys, "tdoa", "simulate", "--rooms", "1,2", "--noise", "distance:1e-3", "--length-m", "0.3")
    assert longer["rooms"][1]["median_dop"] < rooms["rooms"][1]["median_dop"] / 2  # a longer baseline helps
    code, out, _ = run(capsys, "tdoa", "simulate")
    assert code == 0 and "estimate (2.500000, 2.000000) m, status ok" in out
    aided = run_json(capsys, "tdoa", "simulate", "--point", "3.3,1.1", "--amplitudes")
    assert aided["status"] == "ok" and aided["estimate_m"][:2] == pytest.approx([3.3, 1.1], abs=1e-9)
    grid_aided = run_json(capsys, "tdoa", "simulate", "--grid", "0.5", "--amplitudes")
    assert grid_aided["amplitude_choices"]["wrong"] == 0 and grid_aided["amplitude_choices"]["right"] > 0
    for args, message in [
        (["--point", "7,2"], "outside the 5 x 5 m room"),
        (["--noise", "loud"], "KIND:SIGMA"),
        (["--point", "1,1", "--grid", "0.2"], "one of --point"),
        (["--length-m", "0"], "L must be > 0"),
        (["--detector", "pll"], "xcorr or iq"),
        (["--grid", "0"], "--grid must be a cell size"),
        (["--grid", "nan"], "--grid must be a cell size"),
        (["--noise", "signal:1e300"], "beyond any receiver"),
        (["--grid", "0.5", "--trials", "5"], "--trials is for --point"),
        (["--point", "0.02,2.5"], "through a wall"),
        (["--rooms", "1,2", "--amplitudes"], "--amplitudes is for --point and --grid"),
    ]:
        code, _, err = run(capsys, "tdoa", "simulate", *args)
        assert code == 2 and message in err and err.count("\n") == 1, (args, err)


def test_photodiode_commands(capsys, tmp_path):
    spectrum = run_json(capsys, "photodiode", "spectrum", "--plot", str(tmp_path / "fig2.png"))
    assert [row["frequency_hz"] for row in spectrum["beacons"]] == [1200.0, 1400.0]
    assert all(row["aoa_error_deg"] < 0.1 for row in spectrum["beacons"])
    for args, message in [
        (["spectrum", "--position", "1e200,0,0"], "below the beacons"),
        (["compare", "--tilt-deg", "-1"], "--tilt-deg"),
    ]:
        code, _, err = run(capsys, "photodiode", *args)
        assert code == 2 and message in err and err.count("\n") == 1, (args, err)
    deep = run_json(capsys, "photodiode", "spectrum", "--position", "0.25,0.75,-90")
    assert all(row["in_octant"] and not row["detected"] for row in deep["beacons"])
    rows = run_json(capsys, "photodiode", "compare", "--points", "40")
    cube, camera = rows
    assert cube["receiver"] == "corner cube" and camera["coverage"] == 1.0
    assert cube["mean_error_m"] > camera["mean_error_m"]
