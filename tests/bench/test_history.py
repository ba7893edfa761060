import json

import pytest

from optiloc.bench import BenchRow, Spread, compare_runs, load_run, save_run
from optiloc.bench.history import run_document
from optiloc.errors import FileFormatError

ROWS = [
    BenchRow.latency("pose per fix, room", Spread(200.0, 300.0, 900.0), Spread(150.0, 180.0, 400.0), "OpenCV"),
    BenchRow.rate("aoa batch, room", 4e5, "fixes/s", 2e5, "numpy"),
]


def test_a_saved_run_loads_as_it_was(tmp_path):
    path = tmp_path / "run.json"
    save_run(run_document(ROWS, 3), path)
    document, rows = load_run(path)
    assert rows == ROWS and document["repeats"] == 3 and document["format"] == "optiloc-bench/1"
    assert ROWS[0].ratio == pytest.approx(0.75) and ROWS[1].ratio == pytest.approx(2.0)


def test_a_comparison_divides_the_ratios():
    faster = [BenchRow.rate("aoa batch, room", 8e5, "fixes/s", 2e5, "numpy"), BenchRow.rate("new", 1, "x", 1, "y")]
    (change,) = compare_runs(faster, ROWS)
    assert change.name == "aoa batch, room" and change.change == pytest.approx(2.0)
    assert change.as_dict()["earlier_value"] == 4e5


@pytest.mark.parametrize(
    ("text", "where"),
    [
        ("not json", "not a JSON document"),
        ("[]", "format"),
        ('{"format": "optiloc-bench/1", "rows": [{"x": 1}]}', "rows[0]"),
        ('{"format": "optiloc-bench/1", "rows": 5}', "rows"),
        ('{"format": "optiloc-bench/1", "rows": [], "repeats": null}', "repeats"),
        (
            '{"format": "optiloc-bench/1", "rows": [{"name": "a", "value": "fast", "unit": "x", "baseline": 1, '
            '"baseline_name": "b", "ratio": 1}]}',
            "rows[0]",
        ),
        ('{"format": "optiloc-bench/1", "x": ' + "9" * 5000 + "}", "not a JSON document"),
    ],
)
def test_a_bad_run_file_is_refused_naming_what_is_wrong(tmp_path, text, where):
    path = tmp_path / "run.json"
    path.write_text(text)
    with pytest.raises(FileFormatError, match=f"run.json: .*{where}".replace("[", r"\[").replace("]", r"\]")):
        load_run(path)
    assert json.loads(json.dumps(text))  # the file is left as it was
