"""README.md's result blocks say what the commands print (``tools/readme.py``).

Every block between ``<!-- generated: NAME -->`` and ``<!-- end generated -->`` is rerun from its
``optiloc ... --json`` commands and formatted: an exact block must equal README's text, a measured one
(speeds, timings) must keep its form (numbers masked). A change that moves a number fails here until
``make readme`` rewrites README. Blocks whose commands take more than about 20 s are marked ``slow``:
CI runs them, a local ``make test`` leaves them out (``pytest -m slow tests/test_readme.py`` runs them).
"""

from __future__ import annotations

from typing import Any

import pytest

from tests.tools import load_tool

readme = load_tool("readme")
BLOCKS: dict[str, Any] = readme.BLOCKS


CHECKED = [name for name, block in BLOCKS.items() if not (block.measured and block.slow) and name != "e2e-default"]
"""Every block but the slow measured ones (the video and solver benchmarks, the demo's time): their
numbers belong to the machine, their time to the benchmark; ``make readme`` regenerates them. The
demo's block is checked with the demo's own test."""


def _groups(names: list[str]) -> list[tuple[str, ...]]:
    """``names`` grouped so that blocks sharing a command are checked in one test (one process runs
    each command once)."""
    groups: list[tuple[set[tuple[str, ...]], list[str]]] = []
    for name in names:
        commands = set(BLOCKS[name].commands)
        joined = [group for group in groups if group[0] & commands]
        for group in joined:
            groups.remove(group)
            commands |= group[0]
        groups.append((commands, [n for group in joined for n in group[1]] + [name]))
    return [tuple(members) for _, members in groups]


def _group_param(names: tuple[str, ...]) -> Any:
    slow = any(BLOCKS[name].slow for name in names)
    return pytest.param(names, id="+".join(names), marks=[pytest.mark.slow] if slow else [])


def _check(name: str) -> None:
    problem = readme.check(name)
    assert problem is None, f"README.md's block {name!r} is not what its commands print; run `make readme`:\n{problem}"


@pytest.mark.parametrize("names", [_group_param(names) for names in _groups(CHECKED)])
def test_block_matches_its_commands(names: tuple[str, ...]) -> None:
    for name in names:
        _check(name)


def test_the_demo_runs_the_main_job_and_readme_says_what_it_prints() -> None:
    """``make demo``: the default scene rendered, located (AOA and pose) and scored, under the targets;
    README's block on it is what it prints."""
    document = readme.optiloc(readme.DEMO).document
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
    _check("e2e-default")


def test_readme_holds_every_block_and_only_those() -> None:
    found = [name for name, _, _ in readme.find_blocks(readme.README.read_text())]
    assert sorted(set(found)) == sorted(BLOCKS), "README.md's markers and tools/readme.py's registry disagree"


def test_every_command_prints_json() -> None:
    for block in BLOCKS.values():
        assert block.commands, block.name
        for command in block.commands:
            assert "--json" in command, (block.name, command)


START, END = "<!-- generated: one -->", "<!-- end generated -->"


def test_markers_are_found_replaced_and_refused_when_malformed() -> None:
    text = "\n".join(["a", START, "old", "lines", END, "b", START, END])
    assert readme.find_blocks(text) == [("one", 1, 4), ("one", 6, 7)]
    assert readme.block_texts(text) == {"one": ["old\nlines", ""]}
    new = "\n".join(["a", START, "", "new", "", END, "b", START, "", "new", "", END])
    assert readme.replace_blocks(text, {"one": "new"}) == new
    assert readme.block_texts(new) == {"one": ["new", "new"]}
    assert readme.replace_blocks(text, {}) == text
    for broken in ([START, "never closed"], [END], [START, START.replace("one", "two"), END], ["<!-- generated:x -->"]):
        with pytest.raises(readme.ReadmeError):
            readme.find_blocks("\n".join(broken))


def test_structure_masks_numbers_and_the_stamp_only() -> None:
    stamp = "_Measured by `make readme` on {} ({}); other machines differ._"
    measured = "`aoa` 45 us per fix, 1.5e5 fixes/s, 20,000 times. " + stamp.format(
        "2025-01-02", "Linux x86_64, 2 cores, load average 3.1"
    )
    other = "`aoa` 61 us per fix, 2.2e4 fixes/s, 7,300 times. " + stamp.format(
        "2026-11-30", "Darwin arm64, 8 cores, load average 0.4"
    )
    assert readme.structure(measured) == readme.structure(other)
    assert readme.structure(measured) == readme.structure(readme.wrap(measured.replace("45 us", "45.123456789 us")))
    assert readme.structure(measured) != readme.structure(measured.replace("`aoa`", "`pose`"))
    assert readme.structure(measured) != readme.structure(measured.replace("per fix, ", ""))


def test_number_formats() -> None:
    assert [readme.pct(r) for r in (1.0, 0.9594, 0.9983, 0.99999, 0.0)] == ["100", "95.9", "99.8", "99.999", "0.0"]
    assert readme.sci(154_321.0) == "1.5e5" and readme.sci(6.1e-8, 1) == "6e-8"
    assert readme.ceil_sig(5.51e-11) == "6e-11" and readme.ceil_sig(9.5e-3) == "1e-2"
    assert readme.round_sig(73254.6) == "73,000" and readme.round_sig(0.0123) == "0.012"
    assert readme.and_list(["a"]) == "a" and readme.and_list(["a", "b", "c"]) == "a, b and c"
