import json
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from optiloc import __version__
from optiloc.beacons import grid_layout, load_beacons, save_beacons
from optiloc.cli import main

COMMANDS = [
    [],
    ["dop"],
    ["dop", "cell"],
    ["dop", "table"],
    ["dop", "sweep"],
    ["dop", "min-ratio"],
    ["dop", "map"],
    ["beacons"],
    ["beacons", "cell"],
    ["beacons", "tessellate"],
    ["beacons", "grid"],
    ["beacons", "check"],
    ["demo"],
    ["bench"],
    ["solve"],
    ["solve", "experiment"],
    ["montecarlo"],
    ["scene"],
    ["scene", "default"],
    ["scene", "show"],
    ["render"],
    ["locate"],
    ["locate-image"],
    ["evaluate"],
    ["camera"],
    ["camera", "check"],
    ["camera", "calibrate"],
    ["camera", "sigma"],
    ["ids"],
    ["ids", "capacity"],
    ["ids", "alias"],
    ["ids", "plan"],
    ["ids", "roc"],
    ["tdoa"],
    ["tdoa", "simulate"],
    ["photodiode"],
    ["photodiode", "spectrum"],
    ["photodiode", "compare"],
]


def run(capsys, *args):
    """Run the CLI; return (exit code, stdout, stderr)."""
    try:
        main(list(args))
        code = 0
    except SystemExit as stop:
        code = stop.code if isinstance(stop.code, int) else 1
    out, err = capsys.readouterr()
    return code, out, err


def run_json(capsys, *args):
    code, out, err = run(capsys, *args, "--json")
    assert code == 0, err
    return json.loads(out)


def test_version(capsys):
    code, out, _ = run(capsys, "--version")
    assert code == 0
    assert out.strip() == f"optiloc {__version__}"


@pytest.mark.parametrize("command", COMMANDS, ids=lambda c: " ".join(c) or "root")
def test_help_on_every_command(capsys, command):
    code, out, _ = run(capsys, *command, "--help")
    assert code == 0
    assert "Usage" in out


def test_dop_cell_json(capsys, tmp_path):
    document = run_json(capsys, "dop", "cell", "--layout", "hexagon", "--plot", str(tmp_path / "cell.png"))
    for key in ("layout", "mean_sigma_p_m", "std_sigma_p_m", "mean_dop", "std_dop", "coverage"):
        assert key in document
    assert document["layout"] == "hexagon"
    assert document["mean_sigma_p_m"] == pytest.approx(0.0187, rel=0.02)
    assert (tmp_path / "cell.png").stat().st_size > 10_000
    narrow = run_json(
        capsys, "dop", "cell", "--layout", "triangle", "--height", "0.5", "--fov-deg", "120", "--step", "0.02"
    )
    assert narrow["coverage"] < 1.0


def test_dop_cell_human_output(capsys):
    code, out, _ = run(capsys, "dop", "cell", "--layout", "square", "--step", "0.02")
    assert code == 0
    assert "square cell" in out and "2.25" in out


def test_dop_table_json(capsys):
    rows = run_json(capsys, "dop", "table", "--step", "0.02")
    assert [row["layout"] for row in rows] == ["triangle", "square", "hexagon"]
    for row in rows:
        for key in ("mean_sigma_p_m", "std_sigma_p_m", "paper_mean_m", "paper_std_m"):
            assert isinstance(row[key], float)
        assert row["mean_sigma_p_m"] == pytest.approx(row["paper_mean_m"], rel=0.02)


def test_dop_sweep_json_and_plot(capsys, tmp_path):
    plot = tmp_path / "fig6.png"
    document = run_json(capsys, "dop", "sweep", "--ratios", "0.5:1.5:0.25", "--step", "0.04", "--plot", str(plot))
    assert [sweep["layout"] for sweep in document["sweeps"]] == ["triangle", "square", "hexagon"]
    assert document["sweeps"][0]["ratios"] == [0.5, 0.75, 1.0, 1.25, 1.5]
    assert document["sweeps"][2]["min_ratio"] == pytest.approx(1.1547, abs=1e-4)
    assert plot.exists()
    one = run_json(capsys, "dop", "sweep", "--layout", "square", "--ratios", "1:1:1")
    assert len(one["sweeps"]) == 1 and len(one["sweeps"][0]["mean_dop"]) == 1


def test_dop_min_ratio_json(capsys):
    document = run_json(capsys, "dop", "min-ratio", "--fov-deg", "120")
    assert {key: round(document[key], 2) for key in ("triangle", "square", "hexagon")} == {
        "triangle": 0.58,
        "square": 0.82,
        "hexagon": 1.15,
    }
    geometric = run_json(capsys, "dop", "min-ratio", "--fov-deg", "60", "--rule", "geometric")
    assert geometric["rule"] == "geometric"
    assert round(geometric["paper"]["hexagon"], 2) == 3.46


def test_dop_map_with_plot_and_csv(capsys, tmp_path):
    beacons = save_beacons(grid_layout(3, 3, 1.0, 2.5, center=(1.5, 1.5)), tmp_path / "room.csv")
    plot, table = tmp_path / "map.png", tmp_path / "map.csv"
    document = run_json(
        capsys,
        "dop", "map", "--beacons", str(beacons), "--height-m", "0.8", "--area", "0,0,3,3", "--step", "0.05",
        "--fov-deg", "90", "--convention", "isotropic", "--plot", str(plot), "--csv", str(table),
    )  # fmt: skip
    assert document["grid"] == [61, 61]
    assert document["n_beacons"] == 9
    assert 0.0 < document["coverage"] <= 1.0
    lines = table.read_text().splitlines()
    assert lines[0] == "x_m,y_m,dop,sigma_p_m"
    assert len(lines) == 1 + 61 * 61
    assert plot.exists()


def test_beacon_commands(capsys, tmp_path):
    made = run_json(
        capsys,
        "beacons",
        "tessellate",
        "--layout",
        "square",
        "--area",
        "0,0,4,3",
        "-o",
        str(tmp_path / "t.yaml"),
    )
    assert made["n_beacons"] == len(load_beacons(tmp_path / "t.yaml"))
    grid = run_json(
        capsys, "beacons", "grid", "--nx", "3", "--ny", "3", "--spacing", "0.5", "-o", str(tmp_path / "g.csv")
    )
    assert grid["n_beacons"] == 9
    cell = run_json(capsys, "beacons", "cell", "--layout", "hexagon", "-o", str(tmp_path / "h.json"))
    assert cell["ids"] == [f"H{k}" for k in range(1, 7)]
    checked = run_json(capsys, "beacons", "check", str(tmp_path / "h.json"))
    assert checked["n_beacons"] == 6


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["dop", "map", "--beacons", "{tmp}/absent.yaml"], "absent.yaml: no such file"),
        (["dop", "map", "--beacons", "{tmp}/bad.yaml"], "bad.yaml: beacons[1].id: duplicate id 'A'"),
        (["dop", "cell", "--height", "-1"], "height_m must be a positive number"),
        (
            ["dop", "map", "--beacons", "{tmp}/one.csv", "--area", "0,0,1,1"],
            "at least 2 beacons; the map has 1",
        ),
        (["dop", "cell", "--fov-deg", "0"], "field of view"),
        (["dop", "cell", "--sigma-deg", "0"], "--sigma-deg"),
        (["dop", "sweep", "--ratios", "1:0.5"], "--ratios"),
        (["dop", "sweep", "--ratios", "2:1:0.1"], "--ratios"),
        (["dop", "min-ratio", "--fov-deg", "400"], "field of view"),
        (["dop", "map", "--beacons", "{tmp}/bad.yaml", "--area", "0,0,1"], "bad.yaml"),
        (["beacons", "grid", "--nx", "0", "-o", "{tmp}/g.yaml"], "grid size"),
        (["beacons", "tessellate", "--area", "1,1,0,0", "-o", "{tmp}/t.yaml"], "area must be"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, tmp_path, args, message):
    (tmp_path / "one.csv").write_text("id,x_m,y_m,z_m\nA,0,0,1\n")
    (tmp_path / "bad.yaml").write_text(
        "beacons:\n  - {id: A, x_m: 0, y_m: 0, z_m: 1}\n  - {id: A, x_m: 1, y_m: 0, z_m: 1}\n"
    )
    code, out, err = run(capsys, *[arg.format(tmp=tmp_path) for arg in args])
    assert code == 2
    assert out == ""
    assert message in err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_usage_errors_exit_2(capsys):
    code, _, err = run(capsys, "dop", "cell", "--layout", "pentagon")
    assert code == 2
    assert "pentagon" in err


def test_dop_demo_writes_its_files(capsys, tmp_path):
    document = run_json(capsys, "demo", "--dop", "--out", str(tmp_path / "demo"))
    names = sorted(path.rsplit("/", 1)[-1] for path in document["files"])
    assert names == ["cells.png", "height_ratio.png", "room_hexagon.png", "room_hexagon.yaml", "table_i.json"]
    for name in names:
        assert (tmp_path / "demo" / name).stat().st_size > 0
    assert [row["layout"] for row in document["table"]] == ["triangle", "square", "hexagon"]
    assert 0.0 < document["room_coverage"] <= 1.0


def test_bench_json(capsys):
    rows = run_json(capsys, "bench", "--repeats", "1", "--only", "dop")
    assert {row["name"].split(",")[0] for row in rows} == {"dop azimuth-polar", "dop isotropic"}
    for row in rows:
        assert set(row) == {"name", "value", "unit", "baseline", "baseline_name", "ratio"}
        assert row["unit"] == "points/s"
        assert row["ratio"] == pytest.approx(row["value"] / row["baseline"])
    code, _, err = run(capsys, "bench", "--only", "nothing")
    assert code == 2 and "unknown benchmark" in err


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["dop", "cell", "--layout", "pentagon"], "'pentagon' is not one of"),
        (["dop", "map"], "Missing option '--beacons'"),
        (["dop", "cell", "--bogus"], "No such option: --bogus"),
        (["dop", "nonsense"], "No such command 'nonsense'"),
        (["dop", "cell", "--a", "wide"], "Invalid value for '--a'"),
    ],
)
def test_usage_errors_are_one_line(capsys, args, message):
    code, out, err = run(capsys, *args)
    assert code == 2
    assert out == ""
    assert message in err
    assert len(err.strip().splitlines()) == 1


def test_bare_group_shows_help(capsys):
    code, out, err = run(capsys, "dop")
    assert "Usage" in out
    assert err == ""
    assert code in (0, 2)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["dop", "cell", "--plot", "{tmp}/figure.xyz"], "expected a figure file ending in .png"),
        (["dop", "cell", "--plot", "{tmp}"], "expected a figure file ending in .png"),
        (["dop", "map", "--beacons", "{tmp}/room.csv", "--csv", "{tmp}"], "is a folder"),
        (["beacons", "cell", "-o", "{tmp}"], "unknown beacon file type"),
    ],
)
def test_output_errors_are_one_line(capsys, tmp_path, args, message):
    save_beacons(grid_layout(3, 3, 1.0, 2.5), tmp_path / "room.csv")
    code, out, err = run(capsys, *[arg.format(tmp=tmp_path) for arg in args])
    assert code == 2
    assert out == ""
    assert message in err
    assert len(err.strip().splitlines()) == 1


def test_min_ratio_reports_sigma_p_at_the_minimum(capsys):
    document = run_json(capsys, "dop", "min-ratio", "--fov-deg", "120")
    paper = document["mean_sigma_p_m"]
    geometric = document["geometric"]["mean_sigma_p_m"]
    # paper 001: "a similar mean ... of about 1.8 cm" at the minimum ratios for a 120 deg FOV
    for means in (paper, geometric):
        assert set(means) == {"triangle", "square", "hexagon"}
    assert all(abs(value / 0.018 - 1.0) < 0.06 for value in geometric.values())
    assert max(geometric.values()) - min(geometric.values()) < max(paper.values()) - min(paper.values())
    assert all(0.0004 < value < 0.0007 for value in document["std_sigma_p_m"].values())


def test_sweep_markers_follow_the_fov(capsys):
    document = run_json(capsys, "dop", "sweep", "--layout", "square", "--ratios", "2:3:0.5", "--fov-deg", "60")
    assert document["marker_fov_deg"] == 60.0
    assert document["sweeps"][0]["min_ratio"] == pytest.approx(2.449, abs=1e-3)
    assert document["fov_deg"] == 60.0


def test_map_reports_points_below_a_beacon(capsys, tmp_path):
    beacons = save_beacons(grid_layout(2, 2, 1.0, 1.0, center=(0.5, 0.5)), tmp_path / "square.csv")
    paper = run_json(capsys, "dop", "map", "--beacons", str(beacons), "--step", "0.05")
    assert paper["n_undefined"] == 4  # the four corners of the area are below the beacons
    assert paper["coverage"] == pytest.approx(1 - 4 / 21**2)
    iso = run_json(capsys, "dop", "map", "--beacons", str(beacons), "--step", "0.05", "--convention", "isotropic")
    assert iso["n_undefined"] == 0 and iso["coverage"] == 1.0
    code, out, _ = run(capsys, "dop", "map", "--beacons", str(beacons), "--step", "0.05")
    assert code == 0 and "4 grid points lie directly below a beacon" in out


def _bearings_file(tmp_path):
    from scipy.spatial.transform import Rotation

    from optiloc.bearings import save_bearings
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


def test_camera_commands(capsys, tmp_path):
    from optiloc.camera import CameraModel, save_camera

    camera = save_camera(
        CameraModel(
            "fisheye", 1920, 1080, 1.55e-6, camera_matrix=[[600, 0, 959.5], [0, 600, 539.5], [0, 0, 1]], fov_deg=170
        ),
        tmp_path / "camera.yaml",
    )
    checked = run_json(capsys, "camera", "check", str(camera))
    assert checked["max_polar_deg"] == pytest.approx(85.0)
    sigma = run_json(
        capsys, "camera", "sigma", "--camera", str(camera), "--step-deg", "20", "--plot", str(tmp_path / "s.png")
    )
    assert sigma["polar_deg"] == pytest.approx([0.0, 20.0, 40.0, 60.0, 80.0])
    assert all(value > 0 for value in sigma["radial_deg"])
    beacons = save_beacons(grid_layout(3, 3, 1.0, 2.5, center=(1.0, 1.0)), tmp_path / "room.csv")
    room = run_json(capsys, "dop", "map", "--beacons", str(beacons), "--camera", str(camera), "--step", "0.1")
    assert room["convention"] == "isotropic" and 0 < room["mean_sigma_p_m"] < 0.01
    code, _, err = run(capsys, "dop", "map", "--beacons", str(beacons), "--camera", str(camera), "--fov-deg", "90")
    assert code == 2 and "--camera sets the field of view" in err


def test_camera_calibrate_command(capsys, tmp_path):
    from optiloc.camera import CameraModel, Observations, save_camera, save_observations

    truth = CameraModel("linear", 1280, 1024, 6e-6, k_rad_per_m=300.0, principal_point_px=(645.0, 508.0))
    beacons = grid_layout(5, 5, 0.5, 2.5, center=(1.0, 1.0))
    rng = np.random.default_rng(2)
    rows = []
    for _ in range(15):
        position = rng.uniform([0, 0, 0], [2, 2, 1])
        rotation = Rotation.from_euler("xyz", rng.uniform(-8, 8, 3), degrees=True)
        projected = truth.project(rotation.inv().apply(beacons.positions - position))
        rows += [
            (position, rotation.as_quat(), beacons.ids[i], projected.pixels[i] + rng.normal(0, 0.3, 2))
            for i in np.flatnonzero(projected.visible)
        ]
    observations = Observations(
        np.array([r[0] for r in rows]),
        Rotation.from_quat(np.array([r[1] for r in rows])),
        tuple(r[2] for r in rows),
        np.array([r[3] for r in rows]),
    )
    paths = (
        save_camera(truth.with_changes(k_rad_per_m=330.0, principal_point_px=None), tmp_path / "guess.yaml"),
        save_beacons(beacons, tmp_path / "b.csv"),
        save_observations(observations, tmp_path / "obs.csv"),
    )
    guess, beacon_file, observation_file = (str(path) for path in paths)
    document = run_json(
        capsys, "camera", "calibrate", "--camera", guess, "--beacons", beacon_file, "--observations", observation_file,
        "-o", str(tmp_path / "fitted.yaml"),
    )  # fmt: skip
    assert document["camera"]["k_rad_per_m"] == pytest.approx(300.0, rel=0.005)
    assert (tmp_path / "fitted.yaml").exists()


def test_ids_commands(capsys, tmp_path):
    plan = run_json(capsys, "ids", "plan", "--fps", "240", "--beacons", "9", "--colours", "3", "--window-s", "0.5")
    assert plan["frequencies"] == [66.0, 74.0]
    assert len(plan["beacon_codes"]) == 9
    alias = run_json(capsys, "ids", "alias", "--fps", "240", "70", "207", "319")
    assert alias["aliases_hz"] == [70.0, 33.0, 79.0]
    paper = run_json(capsys, "ids", "alias", "--paper")
    assert paper["paper_fig4"]["best_fps"] == 240.0
    capacity = run_json(capsys, "ids", "capacity", "--frequencies", "2")
    assert {"frequencies": 2, "colours": 3, "every-colour": 27, "at-least-one": 63} in capacity
    beacons = save_beacons(grid_layout(3, 3, 0.5, 1.25), tmp_path / "grid.yaml")
    run_json(capsys, "ids", "plan", "--map", str(beacons), "-o", str(tmp_path / "coded.yaml"))
    assert len(load_beacons(tmp_path / "coded.yaml").codes) == 9
    roc = run_json(capsys, "ids", "roc", "--trials", "27", "--plot", str(tmp_path / "roc.png"))
    assert {row["window_s"] for row in roc["temporal"]} == {0.25, 0.5, 1.0}
    assert all(row["wrong_confident"] == 0 for row in roc["temporal"])
    code, _, err = run(capsys, "ids", "plan", "--fps", "-1")
    assert code == 2 and "frame rate" in err


def test_scene_commands(capsys, tmp_path):
    code, _, _ = run(capsys, "scene", "default", "-o", str(tmp_path / "scene.yaml"))
    assert code == 0 and (tmp_path / "scene.yaml").read_text().startswith("# optiloc's default scene")
    shown = run_json(capsys, "scene", "show", str(tmp_path / "scene.yaml"))
    assert shown["frames"] == 2760 and len(shown["beacons"]) == 9 and shown["bearing_error_rms_deg"] < 1e-6
    assert shown["plan"]["frequencies"] == [66.0, 74.0, 82.0, 90.0, 98.0]
    code, _, err = run(capsys, "scene", "show", str(tmp_path / "missing.yaml"))
    assert code == 2 and "no such file" in err


def test_render_locate_evaluate(capsys, tmp_path):
    """The end-to-end commands on the first static position of the default scene (1.5 s of it)."""
    clip, truth, fixes = tmp_path / "clip.mp4", tmp_path / "truth.csv", tmp_path / "fixes.csv"
    rendered = run_json(
        capsys, "render", "default", "-o", str(clip), "--codec", "h264", "--duration-s", "0.75", "--truth", str(truth)
    )
    assert rendered["frames"] == 180 and clip.stat().st_size > 0
    located = run_json(capsys, "locate", str(clip), "--scene", "default", "-o", str(fixes))
    assert located["statuses"] == {"ok": 2} and len(fixes.read_text().splitlines()) == 3
    scored = run_json(capsys, "evaluate", str(fixes), str(truth), "--plot", str(tmp_path / "evaluation.png"))
    assert scored["static"]["count"] == 2 and scored["static"]["mean_m"] < 3e-3
    assert scored["identification"]["rate"] == 1.0 and (tmp_path / "evaluation.png").stat().st_size > 0
    code, out, _ = run(capsys, "evaluate", str(fixes), str(truth))
    assert code == 0 and "static positions" in out
    free = run_json(capsys, "locate", str(clip), "--scene", "default", "--method", "pose")
    assert [row["status"] for row in free["fixes"]] == ["ok", "ok"]
    assert all(not math.isnan(row["qw"]) for row in free["fixes"])
    code, _, err = run(capsys, "locate", str(clip), "--scene", "default", "--method", "pose", "--orientation", "level")
    assert code == 2 and "estimates the orientation" in err
    code, _, err = run(capsys, "locate", str(clip))
    assert code == 2 and "--scene" in err


def test_locate_with_a_beacon_map_and_a_camera(capsys, tmp_path):
    from optiloc.camera import save_camera
    from optiloc.scene import default_scene

    scene = default_scene()
    save_beacons(scene.beacons, tmp_path / "coded.yaml")
    save_camera(scene.camera, tmp_path / "camera.yaml")
    save_camera(scene.camera.with_changes(width_px=1280), tmp_path / "other.yaml")
    clip = tmp_path / "clip.mkv"
    run_json(capsys, "render", "default", "-o", str(clip), "--duration-s", "0.5")
    coded, camera = str(tmp_path / "coded.yaml"), str(tmp_path / "camera.yaml")
    located = run_json(capsys, "locate", str(clip), "--beacons", coded, "--camera", camera)
    assert [row["status"] for row in located["fixes"]] == ["ok"]
    code, _, err = run(capsys, "locate", str(clip), "--beacons", coded, "--camera", str(tmp_path / "other.yaml"))
    assert code == 2 and "1920x1080 pixels but the camera is 1280x1080" in err
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(b"not a video at all" * 100)
    code, out, err = run(capsys, "locate", str(junk), "--scene", "default")
    assert code == 2 and err.count("\n") == 1 and "cannot open the video" in err and out == ""


def test_locate_image_on_a_rendered_photo(capsys, tmp_path):
    photo = tmp_path / "photo.png"
    run_json(capsys, "render", "rolling-photo", "-o", str(photo))
    result = run_json(capsys, "locate-image", str(photo), "--scene", "rolling-photo")
    assert result["status"] == "ok" and result["identified"] >= 6
    assert result["rotation_deg"] == pytest.approx([4.0, -3.0, 25.0], abs=0.1)
    assert [result["x_m"], result["y_m"], result["z_m"]] == pytest.approx([0.45, 0.55, 0.15], abs=3e-3)
    code, _, err = run(capsys, "locate-image", str(photo), "--scene", "rolling-photo", "--method", "aoa")
    assert code == 2 and "orientation-free" in err


def test_demo_runs_the_main_job(capsys, tmp_path):
    """``make demo``: the default scene rendered, located (AOA and pose) and scored, under the targets."""
    document = run_json(capsys, "demo", "--out", str(tmp_path / "demo"))
    names = sorted(path.rsplit("/", 1)[-1] for path in document["files"])
    assert names == sorted(
        ["clip.mp4", "truth.csv", "frame.png", "fixes_aoa.csv", "evaluation_aoa.png", "fixes_pose.csv",
         "evaluation_pose.png", "summary.json"]
    )  # fmt: skip
    for method in ("aoa", "pose"):
        result = document["methods"][method]
        assert result["identification"]["rate"] == 1.0
        assert result["static"]["count"] >= 24 and result["static"]["mean_m"] < 3e-3
        assert result["moving"]["count"] >= 6 and result["moving"]["mean_m"] < 3e-3


@pytest.mark.parametrize("output", ["clip.mkv", "clip.mp4", "frames"])
def test_a_clip_rendered_from_a_later_start_keeps_its_times(capsys, tmp_path, output):
    """``render --start-s``: the frames carry the scene's times, so fixes meet their truth."""
    from tests.scenes import STATIC, small_scene_file

    scene = str(small_scene_file(tmp_path, STATIC))
    clip, truth, fixes = tmp_path / output, tmp_path / "truth.csv", tmp_path / "fixes.csv"
    codec = ["--codec", "h264"] if output.endswith(".mp4") else []
    rendered = run_json(
        capsys, "render", scene, "-o", str(clip), *codec, "--start-s", "0.75", "--duration-s", "0.75",
        "--truth", str(truth),
    )  # fmt: skip
    assert rendered["frames"] == 180
    located = run_json(capsys, "locate", str(clip), "--scene", scene, "-o", str(fixes))
    assert located["statuses"] == {"ok": 2}
    assert [row["t_s"] for row in located["fixes"]] == pytest.approx([1.0, 1.25], abs=0.01)
    scored = run_json(capsys, "evaluate", str(fixes), str(truth))
    assert scored["static"]["count"] == 2 and scored["static"]["mean_m"] < 3e-3


def test_locate_refuses_what_it_cannot_use(capsys, tmp_path):
    from tests.scenes import STATIC, small_scene_file

    scene = str(small_scene_file(tmp_path, STATIC[:1]))
    clip = tmp_path / "clip.mkv"
    run_json(capsys, "render", scene, "-o", str(clip), "--duration-s", "0.5")
    for args, message in [
        (["--scene", "rolling-photo"], "use optiloc locate-image"),
        (["--scene", scene, "--hop-s", "0"], "hop"),
        (["--scene", scene, "--crosstalk", "1,0,0,1"], "luma"),
    ]:
        code, _, err = run(capsys, "locate", str(clip), *args)
        assert code == 2 and message in err and err.count("\n") == 1, (args, err)


def test_colour_codes_with_the_sensors_crosstalk(capsys, tmp_path):
    from tests.scenes import STATIC, small_scene_file

    mixing = [[1.0, 0.15, 0.03], [0.15, 1.0, 0.15], [0.03, 0.15, 1.0]]
    scene = str(small_scene_file(
        tmp_path, STATIC[:1], sensor={"colour": "rgb", "crosstalk": mixing}, identification={"colours": 3}
    ))  # fmt: skip
    clip = tmp_path / "clip.mkv"
    run_json(capsys, "render", scene, "-o", str(clip), "--duration-s", "0.75")
    from_scene = run_json(capsys, "locate", str(clip), "--scene", scene)
    given = ",".join(str(value) for row in mixing for value in row)
    from_option = run_json(capsys, "locate", str(clip), "--scene", scene, "--crosstalk", given)
    assert from_scene["fixes"] == from_option["fixes"]  # the scene's mixing is the default
    assert all(row["status"] == "ok" for row in from_scene["fixes"])
    code, _, err = run(capsys, "locate", str(clip), "--scene", scene, "--crosstalk", "1,0,0,1")
    assert code == 2 and "--crosstalk" in err and "9" in err


def test_damaged_frames_are_flagged_not_hidden(capsys, tmp_path):
    from tests.scenes import STATIC, small_scene_file

    scene = str(small_scene_file(tmp_path, STATIC[:1]))
    clip, damaged = tmp_path / "clip.mkv", tmp_path / "damaged.mkv"
    run_json(capsys, "render", scene, "-o", str(clip))
    data = bytearray(clip.read_bytes())
    middle = len(data) // 2
    data[middle : middle + 2000] = np.random.default_rng(0).integers(0, 256, 2000, dtype=np.uint8).tobytes()
    damaged.write_bytes(bytes(data))
    code, _, err = run(capsys, "locate", str(damaged), "--scene", scene)
    assert code == 0 and "decoder reported damaged" in err
    located = run_json(capsys, "locate", str(damaged), "--scene", scene)
    notes = [row["note"] for row in located["fixes"]]
    assert any("damaged frame" in note for note in notes)
    clean = run_json(capsys, "locate", str(clip), "--scene", scene)
    assert not any("damaged" in row["note"] for row in clean["fixes"])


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
