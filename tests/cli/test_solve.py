import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from optiloc.beacons import grid_layout, save_beacons
from tests.cli._helpers import run, run_json


def _bearings_file(tmp_path):
    from scipy.spatial.transform import Rotation

    from optiloc.records import save_bearings
    from optiloc.simulate import simulate_bearings

    beacons = grid_layout(3, 3, 0.5, 1.25, center=(0.5, 0.5))
    rotation = Rotation.from_euler("z", 30, degrees=True)
    epochs = [
        simulate_bearings([0.2 + 0.1 * k, 0.4, 0.3], beacons, orientation=rotation, rng=k, time_s=0.1 * k)
        for k in range(3)
    ]
    return (
        save_beacons(beacons, tmp_path / "grid.yaml"),
        save_bearings(epochs, tmp_path / "bearings.csv"),
        rotation,
    )


def test_solve_command(capsys, tmp_path):
    beacons, bearings, rotation = _bearings_file(tmp_path)
    quaternion = ",".join(f"{q:.12f}" for q in rotation.as_quat())
    fixes = run_json(
        capsys, "solve", "--beacons", str(beacons), "--bearings", str(bearings), "--orientation", quaternion
    )
    assert [fix["time_s"] for fix in fixes] == [0.0, 0.1, 0.2]
    for k, fix in enumerate(fixes):
        for key in ("position_m", "status", "dop", "covariance_m2", "residual_rms_rad", "rejected_ids"):
            assert key in fix
        assert fix["status"] == "ok"
        assert np.linalg.norm(np.array(fix["position_m"]) - [0.2 + 0.1 * k, 0.4, 0.3]) < 0.06
    posed = run_json(capsys, "solve", "--beacons", str(beacons), "--bearings", str(bearings), "--method", "pose")
    for fix in posed:
        turned = Rotation.from_quat(fix["rotation_quat"])
        assert (turned.inv() * rotation).magnitude() < math.radians(3.0)
    code, out, _ = run(capsys, "solve", "--beacons", str(beacons), "--bearings", str(bearings), "--method", "adoa")
    assert code == 0 and "3 fixes by adoa" in out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["solve"], "needs --beacons and --bearings"),
        (["solve", "--beacons", "{beacons}", "--bearings", "{tmp}/none.csv"], "none.csv: no such file"),
        (
            [
                "solve",
                "--beacons",
                "{beacons}",
                "--bearings",
                "{bearings}",
                "--method",
                "pose",
                "--orientation",
                "0,0,0,1",
            ],
            "estimates the orientation",
        ),
        (
            ["solve", "--beacons", "{beacons}", "--bearings", "{bearings}", "--orientation", "0,0,0,0"],
            "quaternion x,y,z,w is zero",
        ),
        (
            ["solve", "--beacons", "{beacons}", "--bearings", "{bearings}", "--method", "guess"],
            "'guess' is not one of",
        ),
        (["montecarlo", "--trials", "1"], "trials must be"),
    ],
)
def test_solve_bad_input(capsys, tmp_path, args, message):
    beacons, bearings, _ = _bearings_file(tmp_path)
    code, out, err = run(capsys, *[arg.format(tmp=tmp_path, beacons=beacons, bearings=bearings) for arg in args])
    assert code == 2
    assert out == ""
    assert message in err
    assert len(err.strip().splitlines()) == 1


def test_experiment_and_montecarlo_commands(capsys, tmp_path):
    document = run_json(capsys, "solve", "experiment", "--repetitions", "2", "--grid-step", "0.05")
    assert [row["method"] for row in document["methods"]] == [
        "aoa-gauss-newton",
        "aoa",
        "adoa-grid",
        "adoa",
        "pose",
    ]
    assert len(document["positions_m"]) == 12
    plot = tmp_path / "mc.png"
    document = run_json(
        capsys, "montecarlo", "--layout", "hexagon", "--trials", "20", "--step", "0.2", "--plot", str(plot),
        "--method", "aoa", "--method", "pose",
    )  # fmt: skip
    assert [summary["method"] for summary in document["results"]] == ["aoa", "pose"]
    for summary in document["results"]:
        for key in ("mean_rmse_m", "mean_crb_m", "ratio", "failure_fraction", "points", "status_counts"):
            assert key in summary
        assert 0.7 < summary["ratio"] < 1.3
    assert plot.exists()


def test_simulated_bearings_solve_back_to_their_pose(capsys, tmp_path):
    room, bearings = tmp_path / "room.yaml", tmp_path / "bearings.csv"
    run_json(capsys, "beacons", "tessellate", "--layout", "hexagon", "--a", "1.2", "--height", "2.2", "--area",
             "0,0,6,4", "-o", str(room))  # fmt: skip
    made = run_json(capsys, "solve", "simulate", "--beacons", str(room), "--position", "2.5,1.8,0.9",
                    "--rotation-deg", "5,-3,40", "-o", str(bearings))  # fmt: skip
    assert made["bearings"] >= 6 and made["epochs"] == 1
    fixes = run_json(capsys, "solve", "--beacons", str(room), "--bearings", str(bearings), "--method", "pose")
    assert fixes[0]["status"] == "ok" and fixes[0]["position_m"] == pytest.approx([2.5, 1.8, 0.9], abs=1e-9)
    noisy = run_json(capsys, "solve", "simulate", "--beacons", str(room), "--position", "2.5,1.8,0.9",
                     "--sigma-deg", "0.5", "--epochs", "3", "-o", str(tmp_path / "noisy.csv"))  # fmt: skip
    assert noisy["epochs"] == 3
    code, _, err = run(capsys, "solve", "simulate", "--beacons", str(room), "--position", "2.5,1.8", "-o",
                       str(bearings))  # fmt: skip
    assert code == 2 and "--position" in err
    # the tilt known (the body's up direction, as an accelerometer reads it): the same pose
    up = ",".join(f"{v:.12f}" for v in Rotation.from_euler("xyz", [5, -3, 40], degrees=True).inv().apply([0, 0, 1]))
    aided = run_json(capsys, "solve", "--beacons", str(room), "--bearings", str(bearings), "--method", "pose",
                     "--up", up)  # fmt: skip
    assert aided[0]["method"] == "pose-gravity" and aided[0]["position_m"] == pytest.approx([2.5, 1.8, 0.9], abs=1e-6)
    code, _, err = run(capsys, "solve", "--beacons", str(room), "--bearings", str(bearings), "--up", "0,0,1")
    assert code == 2 and "--up is for --method pose" in err
