"""Room design: the design file, the search for the fewest beacons, its check, and the command."""

import math
from typing import Any

import numpy as np
import pytest
import yaml

from optiloc.beacons import load_beacons
from optiloc.design import (
    check_design,
    design_problem,
    design_room,
    evaluate_layout,
    inside_polygon,
    load_design_problem,
)
from optiloc.errors import FileFormatError, InputError
from tests.cli._helpers import run, run_json

ROOM = {
    "name": "small",
    "room": {"polygon_m": [[0, 0], [6, 0], [6, 4], [0, 4]], "ceiling_m": 2.8},
    "receiver": {"height_m": [0.8, 1.2], "fov_deg": 120, "sigma_deg": 1.0},
    "requirement": {"sigma_p_m": 0.03, "coverage": 0.9},
    "search": {"step_m": 0.5},
}


def _problem(**changes):
    document: dict[str, Any] = {key: dict(value) if isinstance(value, dict) else value for key, value in ROOM.items()}
    for path, value in changes.items():
        section, field = path.split("__")
        document[section][field] = value
    return design_problem(document, "room.yaml")


@pytest.mark.parametrize(
    ("changes", "where", "message"),
    [
        ({"room__polygon_m": [[0, 0], [4, 4], [4, 0], [0, 3]]}, "room.polygon_m", "crosses itself"),
        ({"room__polygon_m": [[0, 0], [4, 4], [4, 0], [0, 4]]}, "room.polygon_m", "crosses itself"),
        ({"room__polygon_m": [[0, 0], [1, 1], [2, 2]]}, "room.polygon_m", "no area"),
        ({"room__keep_out_m": [[[5, 3], [8, 3], [8, 5]]]}, "room.keep_out_m[0]", "inside the room"),
        ({"receiver__height_m": [0.8, 2.8]}, "receiver.height_m", "below the ceiling"),
        ({"receiver__fov_deg": 20, "receiver__max_tilt_deg": 15}, "receiver.fov_deg", "guarantees no direction"),
        ({"requirement__min_in_view": 2, "requirement__method": "pose"}, "requirement.min_in_view", "needs 3"),
        ({"requirement__sigma_p_m": -1}, "requirement.sigma_p_m", "greater than 0"),
        ({"room__height_m": 3}, "room.height_m", "Extra inputs"),
        ({"search__step_m": 1e-4}, "search.step_m", "more than"),
    ],
)
def test_bad_design_files_are_refused_naming_the_field(changes, where, message):
    with pytest.raises(FileFormatError) as caught:
        _problem(**changes)
    assert caught.value.where == where and message in caught.value.message


def test_an_unknown_design_is_refused():
    with pytest.raises(InputError, match="office"):
        load_design_problem("no-such-room")


def test_points_inside_an_l_shaped_room():
    l_shape = np.array([[0, 0], [4, 0], [4, 1], [1, 1], [1, 3], [0, 3]], dtype=float)
    points = np.array([[0.5, 0.5], [3.5, 0.5], [0.5, 2.5], [2.0, 2.0], [5.0, 0.5], [-0.1, 1.0]])
    np.testing.assert_array_equal(inside_polygon(points, l_shape), [True, True, True, False, False, False])


@pytest.fixture(scope="module")
def small():
    problem = _problem()
    return problem, design_room(problem)


def test_the_design_meets_the_requirement_with_the_fewest_beacons_found(small):
    problem, result = small
    best = result.best
    assert result.meets and best.meets and not result.binding
    assert {best.layout, *(d.layout for d in result.runner_ups)} == {"triangle", "square", "hexagon"}
    assert all(best.beacon_count <= d.beacon_count for d in result.runner_ups if d.meets)
    # the coverage it states is what the DOP says on the floor grid
    sigma_p, in_view = evaluate_layout(problem, best.beacons, problem.floor_points())
    met = (sigma_p <= problem.sigma_p_m) & in_view
    assert met.mean() == pytest.approx(best.coverage) and met.mean() >= 0.9
    # a sparser lattice of the same family and placement misses
    from optiloc.design.search import _candidate

    sparser = _candidate(problem, problem.floor_points(), best.layout, best.a_m / 0.8, best.rotation_deg,
                         (best.offset_m[0] / best.spacing_m, best.offset_m[1] / best.spacing_m))  # fmt: skip
    assert sparser is not None and not sparser.meets and sparser.beacon_count < best.beacon_count
    assert result.rule_of_thumb is not None and result.rule_of_thumb.layout == best.layout


def test_an_l_shaped_room_with_a_keep_out_zone_gets_a_feasible_design():
    keep_out = [[2.0, 0.5], [3.0, 0.5], [3.0, 1.5], [2.0, 1.5]]
    problem = _problem(room__polygon_m=[[0, 0], [6, 0], [6, 2], [2.5, 2], [2.5, 5], [0, 5]],
                       room__keep_out_m=[keep_out], search__layouts=["hexagon"])  # fmt: skip
    result = design_room(problem)
    assert result.meets
    xy = result.best.beacons.positions[:, :2]
    assert inside_polygon(xy, problem.polygon_m).all()
    assert not inside_polygon(xy, np.array(keep_out)).any()
    assert np.allclose(result.best.beacons.positions[:, 2], 2.8)


def test_an_impossible_requirement_says_what_binds_and_the_best_achievable():
    result = design_room(_problem(requirement__sigma_p_m=0.0005, search__layouts=["square", "hexagon"]))
    assert not result.meets and "angular error" in result.binding
    assert result.best.sigma_p_at_coverage_m > 0.0005
    assert all(result.best.coverage >= d.coverage for d in result.runner_ups)
    narrow = design_room(
        _problem(
            receiver__fov_deg=4, requirement__min_in_view=6, requirement__sigma_p_m=1.0, search__layouts=["square"]
        )
    )
    assert not narrow.meets and "field of view" in narrow.binding


def test_the_monte_carlo_check_agrees_with_the_prediction(small):
    problem, result = small
    design = result.best
    check = check_design(problem, design, trials=400, seed=1)
    assert check is not None and check.trials == 400
    assert check.consistent_share > 0.98
    assert 0.85 < check.ratio < 1.15  # the 95th percentile of 400 draws: about 5 % either way
    assert check.predicted_p95_m > design.sigma_p_at_coverage_m * 0.5


def test_pose_needs_more_beacons_than_aoa():
    loose = {"requirement__sigma_p_m": 0.05, "search__layouts": ["square"]}
    aoa = design_room(_problem(**loose)).best
    pose = design_room(_problem(**loose, requirement__method="pose")).best
    assert aoa.meets and pose.meets and pose.beacon_count > aoa.beacon_count


def test_the_command_writes_the_beacons_and_reports_the_check(capsys, tmp_path):
    spec = tmp_path / "small.yaml"
    spec.write_text(yaml.safe_dump(ROOM))
    document = run_json(
        capsys, "design", str(spec), "--trials", "100", "-o", str(tmp_path / "beacons.yaml"),
        "--plot", str(tmp_path / "design.png"),
    )  # fmt: skip
    assert (tmp_path / "design.png").stat().st_size > 10_000 and document["plot"].endswith("design.png")
    for key in ("beacon_count", "layout", "meets_requirement", "predicted_p95_m", "simulated_p95_m", "beacons"):
        assert key in document
    assert document["meets_requirement"] and len(document["beacons"]) == document["beacon_count"]
    assert len(load_beacons(tmp_path / "beacons.yaml")) == document["beacon_count"]
    assert math.isfinite(document["simulated_p95_m"]) and document["rule_of_thumb"]["layout"] == document["layout"]
    spec.write_text(yaml.safe_dump({**ROOM, "room": {"polygon_m": [[0, 0], [4, 4], [4, 0], [0, 3]], "ceiling_m": 3}}))
    code, _, error = run(capsys, "design", str(spec))
    assert code == 2 and len(error.strip().splitlines()) == 1 and "small.yaml" in error and "crosses itself" in error


def test_a_saved_design_is_shown_again_and_a_foreign_file_refused(capsys, tmp_path):
    spec = tmp_path / "small.yaml"
    spec.write_text(yaml.safe_dump({**ROOM, "search": {"step_m": 0.5, "layouts": ["square"]}}))
    saved = tmp_path / "design.json"
    first = run_json(capsys, "design", str(spec), "--trials", "0", "--save", str(saved))
    assert first["format"] == "optiloc-design/1" and first["check"] is None and "machine" in first
    again = run_json(capsys, "design", "--from", str(saved))
    assert again["design"] == first["design"] and again["beacons"] == first["beacons"]
    code, out, _ = run(capsys, "design", "--from", str(saved))
    assert code == 0 and "chosen" in out and "square" in out
    foreign = tmp_path / "other.json"
    foreign.write_text('{"format": "optiloc-integrity/2"}')
    code, _, error = run(capsys, "design", "--from", str(foreign))
    assert code == 2 and "other.json" in error and "format" in error
    code, _, error = run(capsys, "design")
    assert code == 2 and "design file" in error


def test_codes_differ_wherever_one_view_holds_two_beacons(small):
    from scipy.spatial.distance import pdist, squareform

    from optiloc.design.identification import code_groups, identification_plan

    problem, result = small
    positions = result.best.beacons.positions
    plan = identification_plan(problem, result.best.beacons, 240.0)
    distances = squareform(pdist(positions[:, :2]))
    same = plan.groups[:, None] == plan.groups[None, :]
    np.fill_diagonal(same, False)
    assert not (same & (distances < plan.reuse_distance_m)).any()
    assert plan.plan is not None and len(plan.plan.codes) == plan.group_count <= len(positions)
    # a long corridor reuses codes: beacons 20 m apart share them
    corridor = np.column_stack([np.arange(0.0, 60.0, 1.0), np.zeros(60), np.full(60, 3.0)])
    groups = code_groups(corridor, 6.5)  # 1 m apart: seven in any 6.5 m
    assert groups.max() + 1 == 7 and (groups[:7] != groups[:7, None]).sum() == 42


def test_a_building_gets_a_row_per_room_the_same_on_a_two_worker_cluster(capsys, tmp_path):
    from optiloc.design import load_building

    building = tmp_path / "building.yaml"
    defaults = {key: ROOM[key] for key in ("receiver", "requirement")}
    rooms = [{"name": "lab", "room": ROOM["room"], "search": {"step_m": 1.0, "layouts": ["square"]}},
             {"name": "hall", "room": {"polygon_m": [[0, 0], [8, 0], [8, 3], [0, 3]], "ceiling_m": 3.0},
              "search": {"step_m": 1.0, "layouts": ["hexagon"]}, "requirement": {"sigma_p_m": 0.04}}]  # fmt: skip
    building.write_text(yaml.safe_dump({"defaults": defaults, "rooms": rooms}))
    problems = load_building(building)
    assert [p.name for p in problems] == ["lab", "hall"] and problems[1].sigma_p_m == 0.04
    assert problems[1].coverage == 0.9  # the defaults' other fields stay
    serial = run_json(capsys, "design", str(building), "--table", str(tmp_path / "serial.csv"))
    parallel = run_json(capsys, "design", str(building), "--workers", "2", "--table", str(tmp_path / "dask.csv"))
    assert serial["rooms"] == parallel["rooms"] and [r["room"] for r in serial["rooms"]] == ["lab", "hall"]
    assert (tmp_path / "serial.csv").read_text() == (tmp_path / "dask.csv").read_text()
    assert serial["beacon_count"] == sum(r["beacon_count"] for r in serial["rooms"])
    # a folder of room files is a building too; a bad room is named
    folder = tmp_path / "rooms"
    folder.mkdir()
    for room in rooms:
        (folder / f"{room['name']}.yaml").write_text(yaml.safe_dump({**defaults, **room}))
    assert [p.name for p in load_building(folder)] == ["hall", "lab"]
    rooms[1]["room"] = {"polygon_m": [[0, 0], [1, 1], [2, 2]], "ceiling_m": 3.0}
    building.write_text(yaml.safe_dump({"defaults": defaults, "rooms": rooms}))
    code, _, error = run(capsys, "design", str(building))
    assert code == 2 and "rooms[1].room.polygon_m" in error


def test_rooms_that_are_valid_though_awkward_are_accepted():
    u_shape = [[0, 0], [3, 0], [3, 2], [2, 2], [2, 1], [1, 1], [1, 2], [0, 2]]  # collinear edges that do not meet
    assert len(_problem(room__polygon_m=u_shape, search__step_m=0.25).polygon_m) == 8
    touching = _problem(room__keep_out_m=[[[5, 1], [6, 1], [6, 2], [5, 2]]])  # a keep-out along the wall
    assert len(touching.keep_out_m) == 1
    with pytest.raises(FileFormatError, match="no point inside") as caught:
        _problem(room__polygon_m=[[0, 0], [10, 0], [10, 0.3], [0.3, 0.3], [0.3, 10], [0, 10]], search__step_m=5.0)
    assert caught.value.where == "search.step_m"


def test_a_building_of_one_room_and_a_check_that_finds_no_receiver(capsys, tmp_path):
    one = tmp_path / "one.yaml"
    one.write_text(yaml.safe_dump({"rooms": [{**ROOM, "search": {"step_m": 0.5, "layouts": ["square"]}}]}))
    document = run_json(capsys, "design", str(one), "--trials", "0")
    assert document["name"] == "small" and document["meets_requirement"]
    problem = _problem(search__layouts=["square"])
    design = design_room(problem).best
    blind = _problem(receiver__fov_deg=2, requirement__min_in_view=5, search__layouts=["square"])
    assert check_design(blind, design, trials=5) is None  # no receiver sees 5 beacons in a 2 deg view
    code, _, error = run(capsys, "design", str(one), "--seed", "-1")
    assert code == 2 and "--seed" in error
