import json

import numba
import pytest

from optiloc import __version__, warm
from optiloc.beacons import grid_layout, save_beacons
from optiloc.warm import TASKS
from tests.cli._helpers import run, run_json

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
    ["compile"],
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


def test_version(capsys):
    code, out, _ = run(capsys, "--version")
    assert code == 0
    assert out.strip() == f"optiloc {__version__}"


@pytest.mark.parametrize("command", COMMANDS, ids=lambda c: " ".join(c) or "root")
def test_help_on_every_command(capsys, command):
    code, out, _ = run(capsys, *command, "--help")
    assert code == 0
    assert "Usage" in out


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


def test_bench_json_save_and_compare(capsys, tmp_path):
    saved = tmp_path / "run.json"
    document = run_json(capsys, "bench", "--repeats", "1", "--only", "dop", "--save", str(saved))
    rows = document["rows"]
    cores = f"dop isotropic on {numba.get_num_threads()} cores"
    assert [row["name"].split(",")[0] for row in rows] == ["dop azimuth-polar", "dop isotropic", cores]
    for row in rows:
        assert set(row) == {"name", "value", "unit", "baseline", "baseline_name", "ratio", "spread", "baseline_spread"}
        assert row["unit"] == "points/s"
        assert row["ratio"] == pytest.approx(row["value"] / row["baseline"])
    assert json.loads(saved.read_text())["rows"] == rows
    # compared with a saved run whose ratios are halved: each change is the ratio of the ratios
    halved = json.loads(saved.read_text())
    for row in halved["rows"]:
        row["ratio"] /= 2.0
    saved.write_text(json.dumps(halved))
    compared = run_json(capsys, "bench", "--repeats", "1", "--only", "dop", "--compare", str(saved))
    assert [change["name"] for change in compared["changes"]] == [row["name"] for row in rows]
    for change, then in zip(compared["changes"], halved["rows"], strict=True):
        assert change["earlier_ratio"] == then["ratio"]
        assert change["change"] == pytest.approx(change["ratio"] / then["ratio"])
    code, _, err = run(capsys, "bench", "--only", "nothing")
    assert code == 2 and "unknown benchmark" in err
    saved.write_text("{}")
    code, _, err = run(capsys, "bench", "--only", "dop", "--compare", str(saved))
    assert code == 2 and "run.json: format" in err and len(err.strip().splitlines()) == 1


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


@pytest.mark.slow
def test_compile_reports_each_step(capsys):
    document = run_json(capsys, "compile")
    assert set(document["seconds"]) == {*TASKS, "wall"}
    assert {"aoa epoch", "pose batch", "adoa-grid batch", "video", "dop", "rss", "integrity"} <= set(TASKS)
    assert all(seconds >= 0.0 for seconds in document["seconds"].values())


def test_the_kernel_tasks_run_in_this_process_in_phases(monkeypatch):
    """One process runs every task once, in the phases' order (the cheap ones, not compiling)."""
    ran: list[str] = []

    def timed(name: str) -> tuple[str, float]:
        ran.append(name)
        return name, 0.0

    monkeypatch.setattr(warm, "_timed", timed)
    seconds = warm.compile_kernels(processes=1)
    assert ran == list(TASKS) == [*warm.PHASES[0], *warm.PHASES[1]]
    assert set(seconds) == {*TASKS, "wall"} and len(set(TASKS)) == len(TASKS)
