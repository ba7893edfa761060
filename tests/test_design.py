"""Room design: the design file, the search for the fewest beacons, its check, and the command."""

import copy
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
        ({"receiver__height_m": [0.8, 2.8]}, "room.ceiling_m", "above the highest receiver"),
        (
            {"room__zones": [{"polygon_m": [[0, 0], [2, 0], [2, 2]], "ceiling_m": 1.0}]},
            "room.zones[0].ceiling_m",
            "above the highest receiver",
        ),
        (
            {"room__zones": [{"polygon_m": [[0, 0], [9, 0], [9, 2]], "ceiling_m": 3.0}]},
            "room.zones[0].polygon_m",
            "inside the room",
        ),
        ({"room__fixtures_m": [[1, 1], [7, 1]]}, "room.fixtures_m[1]", "inside the room"),
        ({"room__fixtures_m": [[1, 1, 1.0]]}, "room.fixtures_m[0]", "not above the highest receiver"),
        ({"requirement__p95_error_m": 0.05}, "requirement", "one of sigma_p_m and p95_error_m"),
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
    assert {best.layout, *(d.layout for d in result.runner_ups)} == {"triangle", "square", "hexagon", "free"}
    assert best.layout == "free"  # pruned below the best lattice
    assert all(best.beacon_count <= d.beacon_count for d in result.runner_ups if d.meets)
    # the coverage it states is what the DOP says on the floor grid
    sigma_p, in_view = evaluate_layout(problem, best.beacons, problem.floor_points())
    met = (sigma_p <= problem.required_m) & in_view
    assert met.mean() == pytest.approx(best.coverage) and met.mean() >= 0.9
    # a sparser lattice of the same family and placement misses
    from optiloc.design.search import _candidate

    lattice = _lattice(result)
    offset = (lattice.offset_m[0] / lattice.spacing_m, lattice.offset_m[1] / lattice.spacing_m)
    sparser = _candidate(problem, problem.floor_points(), lattice.layout, lattice.a_m / 0.8, lattice.rotation_deg,
                         offset)  # fmt: skip
    assert sparser is not None and not sparser.meets and sparser.beacon_count < lattice.beacon_count
    assert result.rule_of_thumb is not None and result.rule_of_thumb.layout == lattice.layout


def _lattice(result):
    """The best lattice design of a result (the design itself, or what it was pruned from)."""
    lattices = [d for d in (result.best, *result.runner_ups) if d.layout != "free" and d.meets]
    return min(lattices, key=lambda d: d.beacon_count)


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
    assert result.best.error_at_coverage_m > 0.0005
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
    assert check.predicted_p95_m > design.error_at_coverage_m * 0.5


def test_pose_needs_more_beacons_than_aoa():
    loose = {"requirement__sigma_p_m": 0.05, "search__layouts": ["square"]}
    aoa = design_room(_problem(**loose)).best
    pose = design_room(_problem(**loose, requirement__method="pose")).best
    assert aoa.meets and pose.meets and pose.beacon_count > aoa.beacon_count


def test_the_command_writes_the_beacons_and_reports_the_check(capsys, tmp_path):
    spec = tmp_path / "small.yaml"
    spec.write_text(yaml.safe_dump({**ROOM, "identification": {"fps": 240}}))
    document = run_json(
        capsys, "design", str(spec), "--trials", "100", "-o", str(tmp_path / "beacons.yaml"),
        "--plot", str(tmp_path / "design.png"),
    )  # fmt: skip
    assert (tmp_path / "design.png").stat().st_size > 10_000 and document["plot"].endswith("design.png")
    for key in ("beacon_count", "layout", "meets_requirement", "predicted_p95_m", "simulated_p95_m", "beacons"):
        assert key in document
    assert document["meets_requirement"] and len(document["beacons"]) == document["beacon_count"]
    written = load_beacons(tmp_path / "beacons.yaml")
    assert len(written) == document["beacon_count"] and document["identification"]["unique"]
    assert len(written.codes) == len(written)  # a code per beacon: the map `optiloc locate` reads
    lattices = [d for d in (document["design"], *document["runner_ups"]) if d["layout"] != "free"]
    assert math.isfinite(document["simulated_p95_m"]) and document["rule_of_thumb"]["layout"] in {
        d["layout"] for d in lattices
    }
    spec.write_text(yaml.safe_dump({**ROOM, "room": {"polygon_m": [[0, 0], [4, 4], [4, 0], [0, 3]], "ceiling_m": 3}}))
    code, _, error = run(capsys, "design", str(spec))
    assert code == 2 and len(error.strip().splitlines()) == 1 and "small.yaml" in error and "crosses itself" in error


def test_a_saved_design_is_shown_again_and_a_foreign_file_refused(capsys, tmp_path):
    spec = tmp_path / "small.yaml"
    spec.write_text(yaml.safe_dump({**ROOM, "search": {"step_m": 0.5, "layouts": ["square"]}}))
    saved = tmp_path / "design.json"
    first = run_json(capsys, "design", str(spec), "--trials", "0", "--save", str(saved))
    assert first["format"] == "optiloc-design/2" and first["check"] is None and "machine" in first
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

    from optiloc.beacons import BeaconMap
    from optiloc.design.identification import code_groups, identification_plan

    problem, result = small
    # a room within one view: a code for each beacon, written into the map that `optiloc locate` reads
    plan = identification_plan(problem, result.best.beacons)
    assert plan.unique and plan.group_count == result.best.beacon_count
    coded = plan.coded(result.best.beacons)
    assert coded is not None and len({str(code) for code in coded.codes.values()}) == len(coded)
    # a room larger than a view: codes reused, distinct within the reuse distance, none written
    office = load_design_problem("office")
    xs, ys = np.meshgrid(np.arange(0.5, 20.0, 1.0), np.arange(0.5, 10.0, 1.0))
    many = BeaconMap(
        [f"B{k}" for k in range(xs.size)], np.column_stack([xs.ravel(), ys.ravel(), np.full(xs.size, 3.0)])
    )
    reused = identification_plan(office, many)
    assert not reused.unique and reused.coded(many) is None and reused.group_count < len(many)
    distances = squareform(pdist(many.positions[:, :2]))
    same = reused.groups[:, None] == reused.groups[None, :]
    np.fill_diagonal(same, False)
    assert not (same & (distances < reused.reuse_distance_m)).any()
    assert reused.plan is not None and len(reused.plan.codes) == reused.group_count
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
    assert [p.name for p in problems] == ["lab", "hall"] and problems[1].required_m == 0.04
    assert problems[1].coverage == 0.9  # the defaults' other fields stay
    serial = run_json(capsys, "design", str(building), "--table", str(tmp_path / "serial.csv"),
                      "--parquet", str(tmp_path / "serial.parquet"))  # fmt: skip
    parallel = run_json(capsys, "design", str(building), "--workers", "2", "--table", str(tmp_path / "dask.csv"))
    import pandas

    parquet, csv = pandas.read_parquet(tmp_path / "serial.parquet"), pandas.read_csv(tmp_path / "serial.csv")
    assert list(parquet.columns) == list(csv.columns) and parquet["beacon_count"].tolist() == [
        row["beacon_count"] for row in serial["rooms"]
    ]
    pandas.testing.assert_frame_equal(parquet.drop(columns="binding"), csv.drop(columns="binding"), check_dtype=False)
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


def test_the_design_error_model_agrees_with_the_dop_maps_and_a_monte_carlo():
    from optiloc.design.information import floor_information, floor_sums, point_errors
    from optiloc.dop import dop, orientation_free_dop
    from optiloc.geometry import FieldOfView

    rng = np.random.default_rng(3)
    beacons = np.column_stack([rng.uniform(0, 6, 30), rng.uniform(0, 4, 30), rng.uniform(2.6, 3.0, 30)])
    points = np.column_stack([rng.uniform(0, 6, 200), rng.uniform(0, 4, 200), rng.choice([0.5, 1.0], 200)])
    fov = FieldOfView.from_degrees(100)
    pairs = floor_information("aoa", points, beacons, fov)
    compiled, n_visible = floor_sums("aoa", points, beacons, fov)
    np.testing.assert_allclose(pairs.sums, compiled, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(pairs.n_visible, n_visible)
    sigma = math.radians(1.0)
    expected = dop(points, beacons, convention="isotropic", fov=fov, min_beacons=2)
    errors = point_errors("aoa", compiled, n_visible, 2, sigma, "sigma_p")
    np.testing.assert_array_equal(np.isfinite(errors), expected.available)
    np.testing.assert_allclose(errors[expected.available], sigma * expected.dop[expected.available], rtol=1e-10)
    pose = floor_information("pose", points, beacons, fov)
    free = orientation_free_dop(points, beacons, fov=fov, min_beacons=3)
    errors = point_errors("pose", pose.sums, pose.n_visible, 3, sigma, "sigma_p")
    np.testing.assert_array_equal(np.isfinite(errors), free.available)
    np.testing.assert_allclose(errors[free.available], sigma * free.dop[free.available], rtol=1e-8)
    # the 95th percentile of the 3D error against draws from the covariance it comes from
    p95 = point_errors("aoa", compiled, n_visible, 2, sigma, "p95")
    for k in np.flatnonzero(np.isfinite(p95))[:4]:
        xx, yy, zz, xy, xz, yz = compiled[k]
        covariance = sigma**2 * np.linalg.inv([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
        draws = rng.multivariate_normal(np.zeros(3), covariance, 200_000)
        assert p95[k] == pytest.approx(np.quantile(np.linalg.norm(draws, axis=1), 0.95), rel=0.015)


def test_free_placement_prunes_the_lattice_and_still_meets_the_requirement(small):
    problem, result = small
    lattice = _lattice(result)
    from optiloc.design.prune import prune_design
    from optiloc.design.search import _candidate

    offset = (lattice.offset_m[0] / lattice.spacing_m, lattice.offset_m[1] / lattice.spacing_m)
    start = _candidate(problem, problem.floor_points(), lattice.layout, lattice.a_m * 0.98**12, lattice.rotation_deg,
                       offset)  # fmt: skip
    assert start is not None and start.meets
    free = prune_design(problem, problem.floor_points(), start)
    assert free.layout == "free" and free.meets and free.beacon_count < lattice.beacon_count < start.beacon_count
    assert set(free.beacons.ids) < set(start.beacons.ids)
    # the pruning's running state is what judging the pruned layout from scratch gives
    errors, in_view = evaluate_layout(problem, free.beacons, problem.floor_points())
    met = (errors <= problem.required_m) & in_view
    assert met.mean() == pytest.approx(free.coverage) and free.coverage >= problem.coverage
    assert result.best.beacon_count == min(free.beacon_count, lattice.beacon_count)
    # a requirement nothing meets is not pruned
    loose = _problem(requirement__sigma_p_m=0.0005, search__layouts=["square"])
    missed = design_room(loose).best
    assert prune_design(loose, loose.floor_points(), missed) is missed


def test_fixtures_stay_zones_set_the_height_and_a_95_percent_error_needs_more_beacons(capsys, tmp_path):
    zone = [[0, 0], [3, 0], [3, 4], [0, 4]]
    problem = _problem(room__fixtures_m=[[1.0, 1.0], [5.0, 3.0, 2.7]],
                       room__zones=[{"polygon_m": zone, "ceiling_m": 3.2}], search__layouts=["square"])  # fmt: skip
    assert problem.fixtures_m.tolist() == [[1.0, 1.0, 3.2], [5.0, 3.0, 2.7]]
    result = design_room(problem)
    best = result.best
    assert best.meets and best.fixtures == 2 and best.new_beacons == best.beacon_count - 2
    assert best.beacons.ids[:2] == ("F001", "F002") and np.allclose(best.beacons.positions[:2], problem.fixtures_m)
    new = best.beacons.positions[2:]
    in_zone = inside_polygon(new[:, :2], np.array(zone, dtype=float))
    assert in_zone.any() and (~in_zone).any()
    assert np.allclose(new[in_zone, 2], 3.2) and np.allclose(new[~in_zone, 2], 2.8)
    gaps = np.linalg.norm(new[:, None, :2] - problem.fixtures_m[None, :, :2], axis=-1)
    assert gaps.min() >= best.spacing_m / 2 - 1e-9  # the grid's, pruned or not
    sigma_p = design_room(_problem(search__layouts=["square"], search__free=False)).best
    p95 = design_room(_problem(requirement__sigma_p_m=None, requirement__p95_error_m=0.03,
                               search__layouts=["square"], search__free=False)).best  # fmt: skip
    assert p95.meets and p95.error_at_coverage_m <= 0.03 and p95.beacon_count > sigma_p.beacon_count
    spec = tmp_path / "costed.yaml"
    costed: dict[str, Any] = copy.deepcopy(ROOM)
    costed["room"]["fixtures_m"] = [[1.0, 1.0]]
    spec.write_text(yaml.safe_dump({**costed, "cost_per_beacon": 40.0}))
    document = run_json(capsys, "design", str(spec), "--trials", "0")
    assert document["new_beacons"] == document["beacon_count"] - 1
    assert document["cost"] == 40.0 * document["new_beacons"]
    code, out, _ = run(capsys, "design", str(spec), "--trials", "0")
    assert code == 0 and "1 installed" in out and "cost" in out


CAMERA = {"model": "fisheye", "width_px": 1920, "height_px": 1080, "pixel_pitch_m": 1.55e-6,
          "camera_matrix": [[640.0, 0.0, 959.5], [0.0, 640.0, 539.5], [0.0, 0.0, 1.0]],
          "distortion": [0.0, 0.0, 0.0, 0.0]}  # fmt: skip


def test_a_camera_file_sets_the_view_and_each_bearing_s_error(tmp_path):
    (tmp_path / "camera.yaml").write_text(yaml.safe_dump(CAMERA))
    document: dict[str, Any] = copy.deepcopy(ROOM)
    document["receiver"] = {"height_m": [0.8, 1.2], "camera": "camera.yaml", "sigma_px": 0.5}
    document["requirement"] = {"sigma_p_m": 0.003, "coverage": 0.9}
    document["search"] = {"step_m": 0.5, "layouts": ["triangle"], "free": False}
    spec = tmp_path / "room.yaml"
    spec.write_text(yaml.safe_dump(document))
    problem = load_design_problem(spec)
    assert problem.camera is not None and problem.bearing_weights is not None
    assert problem.fov.max_polar_rad == pytest.approx(problem.camera.max_polar_rad)
    result = design_room(problem)
    assert result.meets
    # the camera's error grows with the centroid noise: the same layout misses with more of it
    noisier = design_problem({**document, "receiver": {**document["receiver"], "sigma_px": 1.0}}, spec)
    errors, in_view = evaluate_layout(noisier, result.best.beacons, noisier.floor_points())
    assert ((errors <= noisier.required_m) & in_view).mean() < problem.coverage
    check = check_design(problem, result.best, trials=300, seed=2)
    assert check is not None and 0.85 < check.ratio < 1.25
    # a rolling-shutter camera: one stripe frequency per beacon, one stripe apart, written with the map
    from optiloc.design.identification import identification_plan

    striped = design_problem({**document, "identification": {"method": "stripes", "row_rate_hz": 47500,
                                                              "psf_sigma_px": 40}}, spec)  # fmt: skip
    stripes = identification_plan(striped, result.best.beacons)
    coded = stripes.coded(result.best.beacons)
    assert stripes.unique and coded is not None and len(stripes.stripes_hz) == len(coded)
    step = 47500 / (2 * 40 * math.sqrt(2 * math.log(10)))  # one stripe more across the spot's extent
    assert np.allclose(np.diff(stripes.stripes_hz), step) and stripes.stripes_hz[0] == pytest.approx(4 * step)
    assert sorted(code["luma"][0] for code in coded.codes.values()) == pytest.approx(stripes.stripes_hz)
    with pytest.raises(FileFormatError) as caught:
        design_problem({**document, "identification": {"method": "stripes"}}, spec)
    assert caught.value.where == "identification.row_rate_hz"
    with pytest.raises(FileFormatError) as caught:
        design_problem({**document, "identification": {"colours": 3}}, spec)
    assert caught.value.where == "identification.fps"
    for receiver, where in (({"camera": "camera.yaml", "fov_deg": 90}, "receiver.fov_deg"),
                            ({"camera": "missing.yaml"}, "receiver.camera"),
                            ({"sigma_px": 0.5}, "receiver.sigma_px"),
                            ({"camera": "camera.yaml", "max_tilt_deg": 80}, "receiver.camera")):  # fmt: skip
        with pytest.raises(FileFormatError) as caught:
            design_problem({**document, "receiver": receiver}, spec)
        assert caught.value.where == where


def test_the_orientation_free_error_with_a_camera_is_the_fisher_information_of_its_bearings():
    """The pair terms (W/R^2, [u]x^T W [u]x, W [u]x / R) against the information of numerically
    differentiated bearings u = R(w)^T (b - p) / |b - p| in position and orientation."""
    from scipy.spatial.transform import Rotation

    from optiloc.camera import camera_from_document
    from optiloc.design.information import floor_information, point_errors
    from optiloc.geometry import FieldOfView
    from optiloc.planning import camera_weights

    camera = camera_from_document(CAMERA, "camera.yaml")
    weights, _ = camera_weights(camera, 0.5)
    rng = np.random.default_rng(5)
    beacons = np.column_stack([rng.uniform(0, 4, 8), rng.uniform(0, 4, 8), np.full(8, 2.8)])
    point = np.array([2.0, 2.1, 1.0])
    information = floor_information("pose", point[None], beacons, FieldOfView(camera.max_polar_rad), weights)
    error = point_errors("pose", information.sums, information.n_visible, 3, 1.0, "sigma_p")[0]

    def bearings(state):
        rotation = Rotation.from_rotvec(state[3:])
        offsets = rotation.inv().apply(beacons - state[:3])
        return offsets / np.linalg.norm(offsets, axis=1, keepdims=True)

    state, step = np.concatenate([point, np.zeros(3)]), 1e-6
    jacobian = np.stack([(bearings(state + step * e) - bearings(state - step * e)) / (2 * step) for e in np.eye(6)],
                        axis=-1)  # (beacons, 3, 6)  # fmt: skip
    u = bearings(state)
    seen = camera.project(u).visible
    local, _ = weights(u[seen])
    fisher = sum(j.T @ w @ j for j, w in zip(jacobian[seen], local, strict=True))
    assert error == pytest.approx(math.sqrt(np.trace(np.linalg.inv(fisher)[:3, :3])), rel=1e-5)
