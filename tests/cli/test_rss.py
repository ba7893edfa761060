"""``optiloc rss``: simulate, calibrate, locate, as a user runs them."""

import json

import pytest

from optiloc.beacons import BeaconMap, save_beacons
from tests.cli._helpers import run, run_json

MODEL = """\
detector_order: 1.0
relative_sigma: 0.01
leds:
  - {id: B1, gain: 1.0, order: 1.2}
  - {id: B2, gain: 1.1, order: 1.0}
  - {id: B3, gain: 0.9, order: 1.1}
  - {id: B4, gain: 1.2, order: 0.9}
"""


@pytest.fixture
def room(tmp_path):
    beacons = save_beacons(
        BeaconMap(["B1", "B2", "B3", "B4"], [[1, 1, 2.8], [4, 1, 2.8], [1, 3, 2.8], [4, 3, 2.6]]), tmp_path / "leds.csv"
    )
    model = tmp_path / "true.yaml"
    model.write_text(MODEL)
    return tmp_path, str(beacons), str(model)


def test_simulate_calibrate_locate(capsys, room):
    folder, beacons, model = room
    reference, test = str(folder / "reference.csv"), str(folder / "test.csv")
    written = run_json(capsys, "rss", "simulate", "--beacons", beacons, "--model", model, "--points", "30",
                       "--tilt-deg", "20", "-o", reference)  # fmt: skip
    assert written["epochs"] == 30 and written["form"] == "long"
    run_json(capsys, "rss", "simulate", "--beacons", beacons, "--model", model, "--points", "20", "--form", "wide",
             "--seed", "3", "-o", test)  # fmt: skip
    fitted = str(folder / "fitted.yaml")
    calibration = run_json(capsys, "rss", "calibrate", "--beacons", beacons, "--measurements", reference,
                           "-o", fitted, "--fit", "gain,order,detector_order")  # fmt: skip
    assert [led["id"] for led in calibration["leds"]] == ["B1", "B2", "B3", "B4"]
    assert calibration["leds"][0]["order"] == pytest.approx(1.2, abs=0.05)
    assert calibration["detector_order"] == pytest.approx(1.0, abs=0.05)
    located = run_json(capsys, "rss", "locate", "--beacons", beacons, "--measurements", test, "--model", fitted)
    assert located["method"] == "rss" and len(located["fixes"]) == 20
    first = located["fixes"][0]
    assert {"position_m", "status", "covariance_m2", "error_m", "residual_rms_sigma"} <= set(first)
    summary = located["summary"]
    assert summary["statuses"].get("ok", 0) >= 18 and summary["errors"]["median_m"] < 0.05
    # without a model, one common gain is a fourth unknown: four LEDs at (nearly) a rectangle's corners
    # then leave it (nearly) unobservable (|f|^2 is affine in f there), and the solver says so
    common = run_json(capsys, "rss", "locate", "--beacons", beacons, "--measurements", test)
    assert common["summary"]["statuses"].get("ok", 0) <= 2
    assert set(common["summary"]["statuses"]) <= {"ok", "ambiguous", "degenerate_geometry", "inconsistent"}
    fingerprint = run_json(capsys, "rss", "locate", "--beacons", beacons, "--measurements", test,
                           "--fingerprints", reference)  # fmt: skip
    assert fingerprint["method"] == "fingerprint" and fingerprint["summary"]["errors"]["count"] == 20
    code, out, _ = run(capsys, "rss", "locate", "--beacons", beacons, "--measurements", test, "--model", fitted)
    assert code == 0 and "fixes by rss" in out and "95 %" in out


def test_bad_input_is_one_line(capsys, room):
    folder, beacons, model = room
    negative = folder / "negative.csv"
    negative.write_text("t_s,id,rss\n0,B1,-0.5\n")
    stranger = folder / "stranger.csv"
    stranger.write_text("t_s,id,rss\n0,B1,0.1\n0,B2,0.1\n0,B3,0.1\n0,B4,0.1\n0,Q,0.1\n")
    level = folder / "level.csv"
    run_json(capsys, "rss", "simulate", "--beacons", beacons, "--model", model, "--points", "30", "-o", str(level))
    for args, message in [
        (["locate", "--beacons", beacons, "--measurements", str(negative)], "line 2: rss: a reading must be >= 0"),
        (["locate", "--beacons", beacons, "--measurements", str(folder / "none.csv")], "no such file"),
        (["calibrate", "--beacons", beacons, "--measurements", str(level), "-o", str(folder / "m.yaml"),
          "--fit", "gain,order,detector_order"], "orders only as sums"),
        (["calibrate", "--beacons", beacons, "--measurements", str(stranger), "-o", str(folder / "m.yaml")],
         "has no truth"),
        (["simulate", "--beacons", beacons, "--heights", "0,3", "-o", str(folder / "x.csv")], "below the lowest LED"),
        (["locate", "--beacons", beacons, "--measurements", str(level), "--height", "2.9"], "not below the LEDs"),
    ]:  # fmt: skip
        code, _, err = run(capsys, "rss", *args)
        assert code == 2 and message in err and err.count("\n") == 1, (args, err)
    # an LED not in the map is left out and named, not an error; so are clipped readings
    located = run_json(capsys, "rss", "locate", "--beacons", beacons, "--measurements", str(stranger))
    assert located["fixes"][0]["unknown_ids"] == ["Q"]
    clipped = run_json(capsys, "rss", "locate", "--beacons", beacons, "--measurements", str(stranger),
                       "--saturation", "0.1")  # fmt: skip
    assert clipped["fixes"][0]["status"] == "too_few_beacons" and clipped["fixes"][0]["used_ids"] == []
    code, _, err = run(capsys, "rss", "locate", "--beacons", beacons, "--measurements", str(stranger),
                       "--saturation", "-1")  # fmt: skip
    assert code == 2 and "saturation must be > 0" in err


def test_fixes_computed_before_an_error_are_printed(capsys, room):
    folder, beacons, _ = room
    mixed = folder / "mixed.csv"
    mixed.write_text("t_s,id,rss,nx,ny,nz\n0,B1,0.05,0,0,1\n0,B2,0.03,0,0,1\n1,B1,0.05,0,0,-1\n1,B3,0.04,0,0,-1\n")
    code, out, err = run(capsys, "rss", "locate", "--beacons", beacons, "--measurements", str(mixed), "--json")
    assert code == 2 and "mixed.csv: t = 1 s: RSS: the receiver's normal" in err and err.count("\n") == 1
    kept = json.loads(out)  # the first epoch's fix (two readings: too few), then the error
    assert [fix["status"] for fix in kept["fixes"]] == ["too_few_beacons"]
    broken = folder / "model.yaml"
    broken.write_text("leds: [{id: B1, gain: 1.0}, {id: B2, gain: 1.0}]\n")  # no gain for B3
    code, _, err = run(capsys, "rss", "locate", "--beacons", beacons, "--measurements", str(mixed),
                       "--model", str(broken))  # fmt: skip
    assert code == 2 and "model.yaml: leds: no gain for LED B3" in err
