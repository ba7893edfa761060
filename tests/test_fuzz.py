"""No traceback on any input: mutated files through every command that reads them (``tools/fuzz.py``).

A bounded run here (hypothesis chooses the command, the mutation and its seed, and shrinks a failure
to its smallest case); ``make fuzz`` runs the long one and prints its counts.
"""

from __future__ import annotations

import tempfile
from functools import cache
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.tools import load_tool

fuzz = load_tool("fuzz")
_SCRATCH = tempfile.TemporaryDirectory(prefix="optiloc-fuzz-test-")


@cache
def _seeds() -> dict[str, Path]:
    """The seed files, written once per test process."""
    return dict(fuzz.make_seeds(Path(_SCRATCH.name) / "seeds"))


def test_the_seeds_are_accepted():
    """Unmutated, every command runs (exit 0): a refusal then means the mutation, not the seed."""
    seeds = _seeds()
    for command in fuzz.COMMANDS:
        outcome = fuzz.run_case(fuzz.Case(command, "none", 0), seeds, Path(_SCRATCH.name))
        assert outcome.category == "ok", (command.argv, outcome.detail)


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow], database=None)
@given(
    command=st.sampled_from(fuzz.COMMANDS),
    mutation=st.sampled_from(sorted(fuzz.MUTATIONS)),
    seed=st.integers(0, 2**32 - 1),
)
def test_a_mutated_file_is_run_or_refused_in_one_line(command: Any, mutation: str, seed: int) -> None:
    outcome = fuzz.run_case(fuzz.Case(command, mutation, seed), _seeds(), Path(_SCRATCH.name), time_limit_s=20.0)
    assert outcome.passed, (
        f"{outcome.category}: {' '.join(command.argv)} on {mutation!r} (seed {seed}): {outcome.detail}"
    )


def test_the_verdicts_can_fail():
    """The judge itself: a long refusal, an unnamed one and a traceback are each caught."""
    case = fuzz.Case(fuzz.COMMANDS[0], "CRLF", 0)
    assert not fuzz.Outcome(case, "long", 2, 0.0).passed and not fuzz.Outcome(case, "traceback", None, 0.0).passed
    assert fuzz.summary([fuzz.Outcome(case, "unnamed", 2, 0.0, "x")])["failures"]


FOUND = [  # cases the fuzzer found, each a traceback or a refusal too long or unnamed before its fix
    ("rss-long.csv", "rss locate", "long field", 3738645480),  # csv: field larger than field limit
    ("observations.csv", "camera calibrate", "deep nesting", 3631070993),
    ("beacons.csv", "beacons check", "deep nesting", 3641190978),
    ("beacons.csv", "beacons check", "deep nesting", 1116932915),  # a 10,000-character refusal
    ("scene.yaml", "scene show", "deep nesting", 2743962364),  # RecursionError in YAML
    ("camera.yaml", "dop map", "deep nesting", 1309545939),
    ("beacons.json", "beacons check", "long field", 3784375578),  # a 200,000-digit integer
    ("model.yaml", "rss locate", "long field", 2101470722),
    ("observations.csv", "camera calibrate", "swapped characters", 2749385531),  # ids not in the map: unnamed
    ("observations.csv", "camera calibrate", "all numbers odd", 2637659864),  # spots off the sensor: unnamed
    ("observations.csv", "camera calibrate", "all numbers odd", 62971990),  # quaternions of 1e-320
    ("beacons.yaml", "dop map", "truncate", 4119610318),  # one beacon, no area: unnamed
    ("beacons.csv", "--method pose", "all numbers odd", 3799691085),  # all beacons at -1e308
    ("camera.yaml", "dop map", "odd number", 2174476704),  # cx = 1e308
    ("camera.yaml", "dop map", "odd number", 1713581033),  # fy = 1e-320
    ("model.yaml", "rss locate", "drop line", 1312094839),  # an LED without a gain: unnamed
    ("rss-long.csv", "rss calibrate", "deep nesting", 3001675045),
    ("rss-wide.csv", "--fingerprints", "all numbers odd", 1402926236),  # a normal of 1e308s: an overflow warning
    ("camera.yaml", "dop map", "odd number", 2873804853),  # a distortion coefficient that overflows: warnings
    ("scene.yaml", "scene show", "odd number", 2574430376),  # a distortion of -1e308: refusal without the file
    ("photo.jpg", "rolling-photo", "all numbers odd", 550),  # Pillow's "Truncated File Read" warning on EXIF
]


def test_the_cases_found_stay_fixed():
    seeds = _seeds()
    for fmt, words, mutation, seed in FOUND:
        command = next(c for c in fuzz.COMMANDS if c.format == fmt and words in " ".join(c.argv))
        outcome = fuzz.run_case(fuzz.Case(command, mutation, seed), seeds, Path(_SCRATCH.name))
        assert outcome.passed, (fmt, words, mutation, seed, outcome.category, outcome.detail)
