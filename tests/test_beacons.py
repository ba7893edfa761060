import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from optiloc.beacons import (
    LAYOUTS,
    BeaconMap,
    cell_layout,
    cell_side_m,
    cell_vertices,
    grid_layout,
    load_beacons,
    save_beacons,
    tessellation_layout,
)
from optiloc.errors import FileFormatError, InputError

# ------------------------------------------------------------------------------------------- map


def test_beacon_map_basics():
    beacons = BeaconMap(["A", "B", "C"], [[0, 0, 1], [1, 0, 1], [0, 1, 1]], {"B": {"red": [70.0]}})
    assert len(beacons) == 3
    np.testing.assert_array_equal(beacons.indices(["C", "A"]), [2, 0])
    np.testing.assert_array_equal(beacons.positions_of(["B"]), [[1, 0, 1]])
    sub = beacons.subset(["B", "C"])
    assert sub.ids == ("B", "C")
    assert sub.codes == {"B": {"red": [70.0]}}
    assert not beacons.positions.flags.writeable
    assert beacons == BeaconMap(["A", "B", "C"], beacons.positions.copy(), {"B": {"red": [70.0]}})
    assert beacons != sub
    with pytest.raises(InputError, match="not in the map: X, Y"):
        beacons.indices(["A", "X", "Y"])


@pytest.mark.parametrize(
    ("ids", "positions", "codes", "message"),
    [
        ([], np.empty((0, 3)), None, "empty"),
        (["A", "A"], [[0, 0, 1], [1, 0, 1]], None, "duplicate id 'A'"),
        (["A", ""], [[0, 0, 1], [1, 0, 1]], None, "non-empty string"),
        (["A", "B"], [[0, 0, 1], [1, np.nan, 1]], None, r"beacon 1\.y_m.*finite"),
        (["A", "B"], [[0, 0, 1]], None, r"expected shape \(2, 3\)"),
        (["A"], [[0, 0, 1]], {"Z": {}}, "codes given for ids not in the map: Z"),
    ],
)
def test_beacon_map_validation(ids, positions, codes, message):
    with pytest.raises(InputError, match=message):
        BeaconMap(ids, positions, codes)


# -------------------------------------------------------------------------------------------- io


@pytest.mark.parametrize("suffix", [".yaml", ".yml", ".json", ".csv"])
def test_round_trip_every_format(tmp_path, suffix):
    beacons = grid_layout(3, 2, (0.5, 0.7), 2.5, center=(1.0, -2.0))
    path = save_beacons(beacons, tmp_path / f"map{suffix}")
    assert load_beacons(path) == beacons


@given(
    st.lists(  # within the map's coordinate limit, no two beacons at one place
        st.tuples(st.floats(-1e5, 1e5), st.floats(-1e5, 1e5), st.floats(-1e5, 1e5)),
        min_size=1,
        max_size=8,
        unique=True,
    )
)
def test_csv_round_trip_is_exact(tmp_path_factory, positions):
    beacons = BeaconMap([f"L{k}" for k in range(len(positions))], positions)
    path = save_beacons(beacons, tmp_path_factory.mktemp("csv") / "map.csv")
    assert load_beacons(path) == beacons


def test_codes_round_trip_in_yaml_and_json(tmp_path):
    codes = {"S1": {"red": [70.0, 207.0], "green": []}, "S3": {"blue": [319.0]}}
    beacons = BeaconMap(cell_layout("square").ids, cell_layout("square").positions, codes)
    for suffix in (".yaml", ".json"):
        assert load_beacons(save_beacons(beacons, tmp_path / f"m{suffix}")) == beacons
    with pytest.raises(FileFormatError, match="CSV holds no identifier codes"):
        save_beacons(beacons, tmp_path / "m.csv")


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("name", "text", "where", "message"),
    [
        (
            "dup.yaml",
            "beacons:\n  - {id: A, x_m: 0, y_m: 0, z_m: 1}\n  - {id: A, x_m: 1, y_m: 0, z_m: 1}\n",
            "beacons[1].id",
            "duplicate id 'A'",
        ),
        ("missing.yaml", "beacons:\n  - {id: A, x_m: 0, y_m: 0}\n", "beacons[0].z_m", "Field required"),
        ("nan.yaml", "beacons:\n  - {id: A, x_m: .nan, y_m: 0, z_m: 1}\n", "beacons[0].x_m", "finite"),
        (
            "extra.yaml",
            "beacons:\n  - {id: A, x_m: 0, y_m: 0, z_m: 1, colour: red}\n",
            "beacons[0].colour",
            "Extra",
        ),
        ("top.yaml", "beacons: []\nroom: 5\n", "room", "Extra"),
        ("empty.yaml", "beacons: []\n", "beacons", "empty"),
        ("text.yaml", "beacons:\n  - {id: A, x_m: one, y_m: 0, z_m: 1}\n", "beacons[0].x_m", "number"),
        (
            "quoted.json",
            '{"beacons": [{"id": "A", "x_m": "1", "y_m": 0, "z_m": 1}]}',
            "beacons[0].x_m",
            "number",
        ),
        (
            "bool.json",
            '{"beacons": [{"id": "A", "x_m": 0, "y_m": true, "z_m": 1}]}',
            "beacons[0].y_m",
            "number",
        ),
        ("list.yaml", "- 1\n- 2\n", "", "'beacons' list"),
        ("syntax.yaml", "beacons:\n  - {id: A, x_m: 0\n", "line 3", "invalid YAML"),
        ("syntax.json", '{"beacons": [\n  {"id": "A",}\n]}', "line 2", "invalid JSON"),
        ("header.csv", "id,x,y,z\nA,0,0,1\n", "line 1", "expected the columns id,x_m,y_m,z_m"),
        ("short.csv", "id,x_m,y_m,z_m\nA,0,0\n", "line 2", "expected 4 values"),
        (
            "number.csv",
            "# a comment\nid,x_m,y_m,z_m\nA,0,0,1\n\nB,0,zero,1\n",
            "line 5",
            "y_m: expected a finite",
        ),
        ("inf.csv", "id,x_m,y_m,z_m\nA,0,0,inf\n", "line 2", "z_m: expected a finite"),
        ("dupe.csv", "id,x_m,y_m,z_m\nA,0,0,1\nA,1,0,1\n", "line 3", "duplicate id 'A'"),
        ("nothing.csv", "", "", "empty"),
        ("headeronly.csv", "id,x_m,y_m,z_m\n", "", "empty"),
        ("map.txt", "whatever", "", "unknown beacon file type '.txt'"),
    ],
)
def test_bad_beacon_files_name_file_and_place(tmp_path, name, text, where, message):
    path = _write(tmp_path, name, text)
    with pytest.raises(FileFormatError) as caught:
        load_beacons(path)
    error = caught.value
    assert error.path == str(path)
    assert error.where == where
    assert message in error.message
    assert str(error).startswith(str(path))


def test_missing_file(tmp_path):
    with pytest.raises(FileFormatError, match="no such file"):
        load_beacons(tmp_path / "absent.yaml")


def test_ids_may_be_numbers_in_yaml(tmp_path):
    path = _write(tmp_path, "n.yaml", "beacons:\n  - {id: 1, x_m: 0, y_m: 0, z_m: 1}\n")
    assert load_beacons(path).ids == ("1",)


def test_json_document_layout(tmp_path):
    path = save_beacons(cell_layout("triangle", 1.0, 2.0), tmp_path / "t.json")
    document = json.loads(path.read_text())
    assert [entry["id"] for entry in document["beacons"]] == ["T1", "T2", "T3"]
    assert all(entry["z_m"] == 2.0 for entry in document["beacons"])


# --------------------------------------------------------------------------------------- layouts


def _polygon_area(vertices):
    x, y = vertices.T
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


@pytest.mark.parametrize(
    ("layout", "side_per_a", "beacons_per_cell"),
    [("triangle", math.sqrt(2) / 3**0.25, 0.5), ("square", 1.0, 1.0), ("hexagon", 2 / 3**0.75, 2.0)],
)
def test_equal_density_cells(layout, side_per_a, beacons_per_cell):
    a = 1.7
    vertices = cell_vertices(layout, a)
    assert cell_side_m(layout, a) == pytest.approx(side_per_a * a)
    sides = np.linalg.norm(np.roll(vertices, -1, axis=0) - vertices, axis=1)
    np.testing.assert_allclose(sides, side_per_a * a)
    np.testing.assert_allclose(vertices.mean(axis=0), 0.0, atol=1e-12)
    # counter-clockwise, and one beacon per a**2 (paper 001 section III: 1/2, 1, 2 beacons per cell)
    area = _polygon_area(vertices)
    assert area > 0
    assert beacons_per_cell / area == pytest.approx(1.0 / a**2)
    beacons = cell_layout(layout, a, 2.5)
    np.testing.assert_allclose(beacons.positions[:, 2], 2.5)
    assert beacons.ids[0][0] == layout[0].upper()


@pytest.mark.parametrize("layout", LAYOUTS)
def test_tessellation_contains_the_cell_and_has_the_density(layout):
    a = 1.0
    half = 6.0
    beacons = tessellation_layout(layout, a, 3.0, (-half, -half, half, half))
    xy = beacons.positions[:, :2]
    for vertex in cell_vertices(layout, a):
        assert np.min(np.linalg.norm(xy - vertex, axis=1)) < 1e-9
    distances = np.linalg.norm(xy[:, None] - xy[None], axis=-1)
    np.fill_diagonal(distances, np.inf)
    np.testing.assert_allclose(distances.min(axis=1), cell_side_m(layout, a), rtol=1e-9)
    density = len(beacons) / (2 * half) ** 2
    assert density == pytest.approx(1.0 / a**2, rel=0.06)
    assert len(set(map(tuple, np.round(xy, 9)))) == len(beacons)


def test_tessellation_is_centred_on_the_room():
    beacons = tessellation_layout("square", 1.0, 2.0, (0.0, 0.0, 4.0, 3.0))
    xy = beacons.positions[:, :2]
    assert xy.min() >= 0.0
    assert np.max(xy[:, 0]) <= 4.0
    assert np.max(xy[:, 1]) <= 3.0
    assert [1.5, 1.0] in xy.tolist()
    assert [2.5, 2.0] in xy.tolist()


def test_layout_errors():
    with pytest.raises(InputError, match="unknown layout 'pentagon'"):
        cell_layout("pentagon")
    with pytest.raises(InputError, match="a_m must be a positive"):
        cell_vertices("square", -1.0)
    with pytest.raises(InputError, match="area must be"):
        tessellation_layout("square", 1.0, 1.0, (0.0, 0.0, -1.0, 1.0))
    with pytest.raises(InputError, match="holds no vertex"):
        tessellation_layout("square", 10.0, 1.0, (0.1, 0.1, 0.2, 0.2))
    with pytest.raises(InputError, match="grid size"):
        grid_layout(0, 3, 0.5, 1.0)


def test_grid_layout_of_paper_000():
    beacons = grid_layout(3, 3, 0.5, 1.0, center=(0.5, 0.5))
    assert beacons.ids == tuple(f"B{k}" for k in range(1, 10))
    np.testing.assert_allclose(beacons.positions[0], [0.0, 0.0, 1.0])
    np.testing.assert_allclose(beacons.positions[4], [0.5, 0.5, 1.0])
    np.testing.assert_allclose(beacons.positions[8], [1.0, 1.0, 1.0])


def test_csv_with_a_byte_order_mark_loads(tmp_path):
    path = tmp_path / "excel.csv"
    path.write_bytes("id,x_m,y_m,z_m\r\nA,0,0,1\r\nB,1,0,1\r\n".encode("utf-8-sig"))
    assert load_beacons(path).ids == ("A", "B")


def test_tessellation_size_is_capped():
    with pytest.raises(InputError, match="at most"):
        tessellation_layout("hexagon", 0.01, 1.0, (0.0, 0.0, 1000.0, 1000.0))


def test_a_map_refuses_extreme_and_shared_positions():
    """Finite but absurd coordinates overflow later (squares of 1e308): refused at the map, with the limit."""
    with pytest.raises(InputError, match=r"beacon 1.y_m: 200000 m is beyond the \+-100000 m limit"):
        BeaconMap(["A", "B"], [[0.0, 0.0, 1.0], [0.0, 2e5, 1.0]])
    with pytest.raises(InputError, match="beacon 2: at the same position as another beacon"):
        BeaconMap(["A", "B", "C"], [[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
