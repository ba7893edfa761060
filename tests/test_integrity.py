"""The integrity Monte Carlo: its epochs, its counts, and its command."""

import numpy as np
import pytest

from optiloc.errors import InputError
from optiloc.integrity import INTEGRITY_ROOM, IntegrityCase, _epochs, integrity_monte_carlo
from tests.cli._helpers import run, run_json


def test_epochs_hold_the_blunders_they_say():
    rng = np.random.default_rng(0)
    detectable = []
    for bearings, truth, turn, blunders, seen in _epochs(
        INTEGRITY_ROOM, IntegrityCase("pose", 2, "reflection"), 20, rng
    ):
        assert 3 <= len(bearings.ids) <= 12 and len(blunders) == 2 and blunders <= set(bearings.ids)
        rows = INTEGRITY_ROOM.beacons.indices(bearings.ids)
        offsets = INTEGRITY_ROOM.beacons.positions[rows] - truth
        predicted = turn.inv().apply(offsets / np.linalg.norm(offsets, axis=1, keepdims=True))
        angles = np.degrees(np.arccos(np.clip(np.sum(predicted * bearings.directions, axis=1), -1.0, 1.0)))
        bad = np.array([beacon in blunders for beacon in bearings.ids])
        assert np.all(angles[~bad] < 6.0)  # 1 deg noise: 6 deg is beyond any of 24 draws
        assert angles[bad].min() > 3.0  # reflections 0.5-1 m off their beacon, 1.1-4.3 m away
        detectable.append(seen)
        if len(bearings.ids) == 3:  # a pose of three bearings has no redundancy: no fault shows
            assert not seen
    assert any(detectable)


def test_counts_add_up_and_random_blunders_are_caught():
    rows = integrity_monte_carlo([IntegrityCase("aoa", 1, "random")], 120, workers=1, seed=3)
    total = rows[-1]
    assert total.beacons == 0 and total.epochs == 120 == sum(row.epochs for row in rows[:-1])
    assert total.ok + total.unverified + total.ambiguous + total.unavailable + total.other == 120
    assert total.blunder_epochs == 120
    assert total.blunders_rejected + total.blunders_flagged + total.blunders_missed == 120
    summary = total.as_dict()
    assert summary["blunders_caught_share"] >= 0.95
    assert total.misleading == 0
    assert summary["good_rejected_share"] < 0.02


def test_the_same_seed_gives_the_same_counts_in_any_pool():
    cases = [IntegrityCase("aoa", 0), IntegrityCase("aoa", 2, "reflection")]
    assert integrity_monte_carlo(cases, 30, workers=1, seed=5) == integrity_monte_carlo(cases, 30, workers=2, seed=5)


def test_bad_cases_are_refused():
    with pytest.raises(InputError, match="blunders per epoch"):
        IntegrityCase("aoa", 3)
    with pytest.raises(InputError, match="integrity solver"):
        IntegrityCase("tdoa")
    with pytest.raises(InputError, match="epochs"):
        integrity_monte_carlo([IntegrityCase("aoa")], 0)


def test_the_command_prints_a_table_per_beacon_count(capsys):
    document = run_json(capsys, "integrity", "--solver", "aoa", "--blunders", "0", "--epochs", "40", "--workers", "1")
    rows = document["rows"]
    assert rows[-1]["beacons"] == 0 and rows[-1]["epochs"] == 40
    assert {row["case"] for row in rows} == {"aoa, clean"}
    code, _, error = run(capsys, "integrity", "--epochs", "0")
    assert code == 2 and "--epochs" in error


def test_a_saved_run_is_shown_again_and_a_foreign_file_refused(capsys, tmp_path):
    saved = tmp_path / "run.json"
    first = run_json(
        capsys, "integrity", "--solver", "aoa", "--blunders", "1", "--kind", "random", "--epochs", "30",
        "--workers", "1", "--save", str(saved),
    )  # fmt: skip
    assert first["format"] == "optiloc-integrity/2" and first["epochs_per_case"] == 30 and "machine" in first
    again = run_json(capsys, "integrity", "--from", str(saved), "--from", str(saved))
    assert again["rows"] == first["rows"] * 2
    foreign = tmp_path / "other.json"
    foreign.write_text('{"format": "optiloc-bench/1", "rows": []}')
    code, _, error = run(capsys, "integrity", "--from", str(foreign))
    assert code == 2 and "other.json" in error and "format" in error
