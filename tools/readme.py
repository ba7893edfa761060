#!/usr/bin/env python3
"""README.md's result blocks, generated from the commands that print them.

    python tools/readme.py --write [NAME ...]   regenerate the blocks in README.md (all by default)
    python tools/readme.py --check [NAME ...]   compare them; print a diff and exit 1 when one differs
    python tools/readme.py --print [NAME ...]   print them as generated; change nothing
    python tools/readme.py --list               the blocks, their commands and how they are checked

``make readme`` runs ``--write``; ``tests/test_readme.py`` runs the checks.

In README.md a generated block sits between two marker lines::

    <!-- generated: NAME -->
    ...
    <!-- end generated -->

Everything between them is rewritten by ``--write``: edit the formatter below, not README. A block may
appear more than once; every copy is regenerated and checked.

Each block names the ``optiloc`` command lines (with ``--json``) that produce its data and a formatter
that turns their JSON documents into markdown. The commands are run through the command line only (a
subprocess of this interpreter calling ``optiloc.cli.main``), never optiloc's internal modules, so
this script survives any refactoring inside the package. ``{tmp}`` in a command stands for a scratch
folder shared by all commands of one run; a command line that several blocks share runs once.

Two kinds of block:

* exact (the default): the command is deterministic, README must equal the formatter's output;
* measured: speeds and timings, which depend on the machine. ``--write`` stamps them with the date,
  the machine and its load; ``--check`` compares only their form (the text with every number and the
  stamp masked), so a renamed or vanished benchmark row still fails.

``slow`` marks blocks whose commands take more than about 20 s; ``tests/test_readme.py`` runs them
only under ``pytest -m slow``.

This is a development tool, not part of the installed package: plain Python and the installed optiloc.
"""

from __future__ import annotations

import argparse
import atexit
import csv
import datetime
import difflib
import itertools
import json
import math
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import textwrap
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "BLOCKS",
    "README",
    "Block",
    "ReadmeError",
    "Run",
    "block_texts",
    "check",
    "find_blocks",
    "generate",
    "replace_blocks",
    "structure",
    "wrap",
    "write",
]

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
START = re.compile(r"^<!-- generated: ([a-z0-9-]+) -->$")
END = "<!-- end generated -->"
ENTRY = "import sys; from optiloc.cli import main; main(sys.argv[1:])"
LIGHT_SPEED = 299_792_458.0  # [m/s]


REPO = Path(__file__).resolve().parents[1]


class ReadmeError(Exception):
    """A command failed, a marker is malformed, or a document lacks what a formatter needs."""


@dataclass(frozen=True)
class Run:
    """One ``optiloc`` command: its argv (``{tmp}`` unexpanded), JSON document, wall time and load."""

    argv: tuple[str, ...]
    document: Any
    seconds: float
    load: float
    """One-minute load average just before it started."""


Formatter = Callable[[Sequence[Run]], str]


@dataclass(frozen=True)
class Block:
    """A generated block of README.md: the commands that produce its data and how to write it."""

    name: str
    commands: tuple[tuple[str, ...], ...]
    format: Formatter
    measured: bool = False
    slow: bool = False

    @property
    def check_kind(self) -> str:
        return "structure" if self.measured else "exact"


# ---------------------------------------------------------------------------------------------------------
# running the commands


_SCRATCH: list[Path] = []
_RUNS: dict[tuple[str, ...], Run] = {}


def _scratch() -> Path:
    if not _SCRATCH:
        path = Path(tempfile.mkdtemp(prefix="optiloc-readme-"))
        atexit.register(shutil.rmtree, path, True)
        _SCRATCH.append(path)
    return _SCRATCH[0]


def optiloc(argv: Sequence[str]) -> Run:
    """Run ``optiloc ARGV`` (once per argv and process) and parse its JSON document."""
    key = tuple(argv)
    if key in _RUNS:
        return _RUNS[key]
    if "--json" not in key:
        raise ReadmeError(f"optiloc {' '.join(key)}: a block's command must print JSON (--json)")
    folder = _scratch()
    args = [part.replace("{tmp}", str(folder)).replace("{repo}", str(REPO)) for part in key]
    env = {**os.environ, "MPLBACKEND": "Agg"}
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-c", ENTRY, *args], capture_output=True, text=True, cwd=folder, env=env, check=False
    )
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        tail = "\n".join(done.stderr.strip().splitlines()[-15:])
        raise ReadmeError(f"optiloc {' '.join(key)} exited with {done.returncode}:\n{tail}")
    try:
        document = json.loads(done.stdout)
    except json.JSONDecodeError as error:
        raise ReadmeError(f"optiloc {' '.join(key)} printed no JSON document ({error})") from None
    run = Run(key, document, seconds, load)
    _RUNS[key] = run
    return run


def generate(block: Block) -> str:
    """Run the block's commands and format them: the text between its markers."""
    runs = [optiloc(argv) for argv in block.commands]
    try:
        return wrap(block.format(runs).strip("\n"))
    except (KeyError, IndexError, TypeError, StopIteration) as error:
        raise ReadmeError(f"{block.name}: the commands' JSON lacks what the formatter needs ({error!r})") from error


WIDTH = 104  # README's prose is wrapped at about this width
_GLUE = "\x00"  # a space inside a code span while wrapping: never broken there
_STARTS_A_BLOCK = re.compile(r"^(?:[-+*>#=]|\d+[.)]|-+|=+)(?:\s|$)")


def wrap(markdown: str) -> str:
    """Prose paragraphs wrapped to README's width (tables kept), never inside a code span nor before
    what markdown would read as a list item, a quote or a heading."""
    paragraphs = []
    for paragraph in markdown.split("\n\n"):
        if paragraph.startswith("|"):
            paragraphs.append(paragraph)
            continue
        glued = re.sub(r"`[^`]*`", lambda span: span[0].replace(" ", _GLUE), " ".join(paragraph.split()))
        lines = textwrap.wrap(glued, WIDTH, break_long_words=False, break_on_hyphens=False)
        lines = [line.replace(_GLUE, " ") for line in lines]
        for k in range(len(lines) - 1, 0, -1):
            if _STARTS_A_BLOCK.match(lines[k]):  # pull its first word up onto the line before
                first, _, rest = lines[k].partition(" ")
                lines[k - 1] += " " + first
                lines[k] = rest
        paragraphs.append("\n".join(line for line in lines if line))
    return "\n\n".join(paragraphs)


# ---------------------------------------------------------------------------------------------------------
# README's markers


def find_blocks(text: str) -> list[tuple[str, int, int]]:
    """``(name, first, last)`` for each block: the line indices of its start and end markers."""
    found: list[tuple[str, int, int]] = []
    lines = text.split("\n")
    open_at: tuple[str, int] | None = None
    for index, line in enumerate(lines):
        start = START.match(line.strip())
        if start:
            if open_at is not None:
                raise ReadmeError(f"README.md line {index + 1}: block {start[1]!r} opens inside {open_at[0]!r}")
            open_at = (start[1], index)
        elif line.strip() == END:
            if open_at is None:
                raise ReadmeError(f"README.md line {index + 1}: {END} without a block")
            found.append((open_at[0], open_at[1], index))
            open_at = None
        elif line.strip().startswith("<!-- generated"):
            raise ReadmeError(f"README.md line {index + 1}: malformed marker {line.strip()!r}")
    if open_at is not None:
        raise ReadmeError(f"README.md line {open_at[1] + 1}: block {open_at[0]!r} is never closed")
    return found


def block_texts(text: str) -> dict[str, list[str]]:
    """Every copy of every block in ``text``, by name, without the blank lines next to its markers."""
    lines = text.split("\n")
    texts: dict[str, list[str]] = {}
    for name, first, last in find_blocks(text):
        texts.setdefault(name, []).append("\n".join(lines[first + 1 : last]).strip("\n"))
    return texts


def replace_blocks(text: str, contents: dict[str, str]) -> str:
    """``text`` with each named block's lines replaced by ``contents[name]`` (others kept).

    A blank line separates the content from its markers, so that a table or a paragraph is never read
    as continuing into a marker."""
    lines = text.split("\n")
    for name, first, last in reversed(find_blocks(text)):
        if name in contents:
            lines[first + 1 : last] = ["", *contents[name].split("\n"), ""]
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------------------
# checking


STAMP = re.compile(r"Measured by `make readme` on \d{4}-\d{2}-\d{2} \([^)]*\)")
NUMBER = re.compile(r"\d[\d,]*(?:\.\d+)?(?:e[-+]?\d+)?")


def structure(text: str) -> str:
    """The form of a measured block: ``text`` with its line breaks (which move with the numbers' widths),
    the measurement stamp and every number masked; one sentence a line."""
    flat = " ".join(text.split())
    return NUMBER.sub("#", STAMP.sub("STAMP", flat)).replace(". ", ".\n")


def _diff(name: str, current: str, generated: str) -> str:
    lines = difflib.unified_diff(
        current.split("\n"), generated.split("\n"), f"README.md ({name})", "generated", lineterm=""
    )
    return "\n".join(lines)


def check(name: str, text: str | None = None) -> str | None:
    """None when README's copies of block ``name`` match what its commands print, else a diff.

    Measured blocks are compared by :func:`structure`; the diff then shows the masked texts.
    """
    block = BLOCKS[name]
    copies = block_texts(README.read_text() if text is None else text).get(name)
    if not copies:
        return f"README.md has no block {name!r} (<!-- generated: {name} --> ... {END})"
    generated = generate(block)
    problems = []
    for current in copies:
        if block.measured:
            if structure(current) != structure(generated):
                problems.append(_diff(name, structure(current), structure(generated)))
        elif current != generated:
            problems.append(_diff(name, current, generated))
    return "\n".join(problems) or None


def write(names: Iterable[str]) -> list[str]:
    """Regenerate the named blocks in README.md; return the diffs of those that changed."""
    contents = {name: generate(BLOCKS[name]) for name in names}
    text = README.read_text()  # read only now: others may have edited it while the commands ran
    present = block_texts(text)
    diffs = []
    for name, generated in contents.items():
        if name not in present:
            print(f"readme: README.md has no block {name!r}; skipped", file=sys.stderr)
            continue
        for current in present[name]:
            if current != generated:
                diffs.append(_diff(name, current, generated))
    updated = replace_blocks(text, contents)
    if updated != text:
        README.write_text(updated)
    return diffs


# ---------------------------------------------------------------------------------------------------------
# number formatting


_WORDS = ("no", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten", "eleven", "twelve")


def word(count: int) -> str:
    """A small count in words (``nine``), a large one in digits."""
    return _WORDS[count] if 0 <= count < len(_WORDS) else f"{count:,}"


def pct(rate: float) -> str:
    """A rate in percent, one decimal, more when that would round a rate below 1 up to 100."""
    if rate == 1.0:
        return "100"
    for digits in (1, 2, 3, 4):
        text = f"{100.0 * rate:.{digits}f}"
        if float(text) < 100.0:
            return text
    return f"{100.0 * rate:.5f}"


def sci(value: float, digits: int = 2) -> str:
    """``1.5e5``, ``6e-8``: scientific notation without the ``+`` and leading zeros of the exponent."""
    mantissa, exponent = f"{value:.{digits - 1}e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def ceil_sig(value: float) -> str:
    """An upper bound with one significant digit: ``5.5e-11`` -> ``6e-11``."""
    exponent = math.floor(math.log10(value))
    mantissa = math.ceil(value / 10.0**exponent - 1e-9)
    if mantissa == 10:
        mantissa, exponent = 1, exponent + 1
    return f"{mantissa}e{exponent}"


def round_sig(value: float, digits: int = 2) -> str:
    """``20,000``: rounded to ``digits`` significant digits, with thousands separators."""
    if value == 0:
        return "0"
    exponent = math.floor(math.log10(abs(value))) - digits + 1
    rounded = round(value / 10.0**exponent) * 10.0**exponent
    return f"{rounded:,.0f}" if exponent >= 0 else f"{rounded:.{-exponent}f}"


def and_list(items: Sequence[str]) -> str:
    """``a``, ``a and b``, ``a, b and c``."""
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def stamp(runs: Sequence[Run]) -> str:
    """The stamp of a measured block: when, on what and under which load it was measured."""
    load = max(run.load for run in runs)
    where = f"{platform.system()} {platform.machine()}, {os.cpu_count()} cores, load average {load:.1f}"
    return f"_Measured by `make readme` on {datetime.date.today().isoformat()} ({where}); other machines differ._"


def cm(metres: float, digits: int = 1) -> str:
    return f"{100.0 * metres:.{digits}f}"


def mm(metres: float, digits: int = 1) -> str:
    return f"{1000.0 * metres:.{digits}f}"


def row(cells: Iterable[object]) -> str:
    """``| a | b |`` (an empty cell ``| |``)."""
    return "|" + "|".join(f" {cell} " if str(cell) else " " for cell in cells) + "|"


def table(header: Sequence[str], rows: Iterable[Iterable[object]]) -> str:
    """A markdown table, README's style: ``|---|---|`` under the header."""
    return "\n".join([row(header), "|" + "|".join("---" for _ in header) + "|", *(row(cells) for cells in rows)])


def bench_row(runs: Sequence[Run], name: str, baseline: str = "") -> dict[str, Any]:
    """The ``optiloc bench`` row whose name starts with ``name`` (and baseline with ``baseline``)."""
    for run in runs:
        for entry in run.document["rows"]:
            if entry["name"].startswith(name) and entry["baseline_name"].startswith(baseline):
                found: dict[str, Any] = entry
                return found
    raise ReadmeError(f"no bench row {name!r} (baseline {baseline!r}) in {[r.argv for r in runs]}")


def number_in(text: str, pattern: str) -> str:
    """The number that ``pattern`` (one group) finds in ``text``."""
    found = re.search(pattern, text)
    if found is None:
        raise ReadmeError(f"{pattern!r} not in {text!r}")
    return found[1]


# ---------------------------------------------------------------------------------------------------------
# the blocks: DOP


def _dop_table(runs: Sequence[Run]) -> str:
    header = ["cell", "mean sigma_p [cm]", "paper", "std [cm]", "paper", "in a tessellated array: mean"]
    return table(
        header,
        (
            [
                r["layout"], cm(r["mean_sigma_p_m"], 3), cm(r["paper_mean_m"], 2), cm(r["std_sigma_p_m"], 3),
                cm(r["paper_std_m"], 3), cm(r["array_mean_sigma_p_m"], 3),
            ]
            for r in runs[0].document
        ),
    )  # fmt: skip


def _dop_isotropic(runs: Sequence[Run]) -> str:
    papers = {r["layout"]: r["mean_sigma_p_m"] for r in runs[0].document}
    cells = [run.document for run in runs[1:]]
    means = and_list([cm(c["mean_sigma_p_m"], 3) for c in cells])
    above = and_list([f"{100.0 * (c['mean_sigma_p_m'] / papers[c['layout']] - 1.0):.0f} %" for c in cells])
    names = and_list([c["layout"] for c in cells])
    return (
        f"With the `isotropic` convention (`optiloc dop cell --convention isotropic`) the mean `sigma_p` of "
        f"the {names} cells is {means} cm: {above} above the papers' convention."
    )


def _dop_min_ratio(runs: Sequence[Run]) -> str:
    d = runs[0].document
    geometric = d["geometric"]
    layouts = ("triangle", "square", "hexagon")
    ratios = ", ".join(f"{layout} {geometric[layout]:.2f}" for layout in layouts)
    at_geometric = and_list([cm(geometric["mean_sigma_p_m"][layout], 2) for layout in layouts])
    at_paper = and_list([cm(d["mean_sigma_p_m"][layout], 2) for layout in layouts])
    return (
        "Its minimum-h/a formulas `1/tan(FOV/2)`, `sqrt(2)/tan(FOV/2)`, `2/tan(FOV/2)` are the "
        "corner-to-corner distances of cells of side `a`, not of its own equal-density cells; `optiloc dop "
        f"min-ratio --rule geometric` gives the values for those ({ratios} at {d['fov_deg']:g} deg). At "
        f'those, the mean `sigma_p` is {at_geometric} cm, close to the paper\'s "about 1.8 cm" for all three; '
        f"at the paper's ratios it is {at_paper} cm (`optiloc dop min-ratio` prints both)."
    )


def _codes(plan: dict[str, Any]) -> str:
    if not plan["planned"]:
        return f"Its {plan['groups']} code groups find no frequency plan: {plan['reason']}."
    if plan.get("unique"):
        return (
            f"Identified at {plan['fps']:g} fps, each of its {plan['groups']} beacons gets a code of its own: "
            f"{len(plan['frequencies_hz'])} frequencies in {len(plan['colours'])} colours."
        )
    return (
        f"Identified at {plan['fps']:g} fps, it needs {plan['groups']} codes, reused across the room (beacons closer "
        f"than {plan['reuse_distance_m']:.1f} m, which one receiver can see together, differ): "
        f"{len(plan['frequencies_hz'])} frequencies in {len(plan['colours'])} colours."
    )


def _design_office(runs: Sequence[Run]) -> str:
    d = runs[0].document
    best, check, rule = d["design"], d["check"], d["rule_of_thumb"]
    lattices = [r for r in d["runner_ups"] if r["layout"] != "free"]
    lattice = min(lattices, key=lambda r: r["beacon_count"]) if best["layout"] == "free" else best
    others = and_list([f"{r['beacon_count']:,} ({r['layout']})" for r in lattices if r is not lattice])
    verdict = "meets it" if d["meets_requirement"] else f"does not meet it ({d['binding']})"
    placement = (
        f"{best['beacon_count']:,} beacons, pruned beacon by beacon from the best lattice ({lattice['beacon_count']:,} "
        f"on a {lattice['layout']} lattice, a = {lattice['a_m']:.3f} m, turned {lattice['rotation_deg']:g} deg)"
        if best["layout"] == "free"
        else f"{best['beacon_count']:,} beacons on a {best['layout']} lattice (a = {best['a_m']:.3f} m, turned "
        f"{best['rotation_deg']:g} deg)"
    )
    return (
        "For the embedded `office` (a 20 x 10 m open office, 3 m ceiling, receivers at 0.8-1.2 m, 120 deg field "
        f"of view, 1 deg; `{d['requirement']['label']}` at "
        f"{100 * d['requirement']['coverage']:g} % of the floor, {d['requirement']['method'].upper()}), `optiloc "
        f"design office` installs {placement}, which {verdict}: "
        f"{cm(best['error_at_coverage_m'], 3)} cm at that share of the floor; the other lattice families need "
        f"{others}. Paper 001's minimum h/a would install {rule['beacon_count']:,} beacons (a = {rule['a_m']:.2f} m) "
        "and "
        + (
            f"reach {cm(rule['error_at_coverage_m'], 2)} cm there."
            if rule["error_at_coverage_m"] is not None
            else f"leave {100 * (1 - rule['in_view_share']):.0f} % of the floor with too few beacons in view."
        )
        + " Checked by Monte Carlo with the "
        f"{d['requirement']['method']} solver ({check['trials']:,} receivers over the floor): the 95th-percentile "
        f"error is {cm(check['simulated_p95_m'], 3)} cm against {cm(check['predicted_p95_m'], 3)} cm predicted by the "
        f"Cramer-Rao bound (ratio {check['ratio']:.2f}). {_codes(d['identification'])} "
        f"The search took {d['search_s']:.0f} s "
        f"({d['candidates']} candidates; `make design`, saved in `docs/design/`, {d['date']}, {d['machine']})."
    )


# ---------------------------------------------------------------------------------------------------------
# solvers


_SOLVER_LABELS = {
    "aoa-gauss-newton": "aoa-gauss-newton (paper's AOA)",
    "aoa": "aoa (default)",
    "adoa-grid": "adoa-grid (paper's ADOA, 1 cm)",
}


def _solve_experiment(runs: Sequence[Run]) -> str:
    header = ["method", "mean error [cm]", "RMS error [cm]", "Cramer-Rao bound, RMS [cm]", "paper, measured mean [cm]"]
    return table(
        header,
        (
            [
                _SOLVER_LABELS.get(m["method"], m["method"]), cm(m["mean_error_m"], 2), cm(m["rms_error_m"], 2),
                cm(m["rms_crb_m"], 2), cm(m["paper_m"], 1),
            ]
            for m in runs[0].document["methods"]
        ),
    )  # fmt: skip


def _montecarlo(runs: Sequence[Run]) -> str:
    square = runs[0].document["results"]
    first = square[0]
    a, h = first["a_m"], first["height_m"]
    geometry = f"h = a = {a:g} m" if a == h else f"a = {a:g} m, h = {h:g} m"
    labels = {"aoa-gauss-newton": "the paper's `aoa-gauss-newton`"}
    ratios = and_list([f"{r['ratio']:.3f} for {labels.get(r['method'], '`' + r['method'] + '`')}" for r in square])
    others = [run.document["results"][0] for run in runs[1:]]
    other = and_list([f"{r['ratio']:.3f} on the {r['layout']} cell ({r['points']} positions)" for r in others])
    return (
        f"`optiloc montecarlo` checks the solvers against the bound over a cell ({first['layout']}, {geometry}, "
        f"{first['trials']} trials at each of {first['points']} positions): RMSE / CRB is {ratios}; for "
        f"`aoa` it is {other} of paper 001."
    )


def saved_stamp(run: Run) -> str:
    """The stamp of a block from a saved benchmark run: when and on what it was measured."""
    return f"_Measured by `make bench` on {run.document['date']} ({run.document['machine']}); other machines differ._"


def _spread(spread: dict[str, float]) -> str:
    return f"{spread['median']:.0f} / {spread['p95']:.0f} / {spread['max']:.0f}"


def _bench_solve(runs: Sequence[Run]) -> str:
    rows = runs[0].document["rows"]
    lines = []
    for index, entry in enumerate(rows):
        if " per fix, " not in entry["name"] or entry["spread"] is None:
            continue
        method, epochs = entry["name"].split(" per fix, ")
        # each latency row is followed by the accuracy and the share with a fix on the same epochs
        accuracy, fixed = rows[index + 1], rows[index + 2]
        lines.append((
            epochs, f"`{method}`", _spread(entry["spread"]), entry["baseline_name"],
            _spread(entry["baseline_spread"]), f"{entry['ratio']:.2f}",
            f"{accuracy['value']:.2f} ({100 * (1 - fixed['value']):.0f} %)",
            f"{accuracy['baseline']:.2f} ({100 * (1 - fixed['baseline']):.0f} %)",
        ))  # fmt: skip
    batch = bench_row(runs, "aoa batch, room")
    cores = bench_row(runs, "aoa batch on")
    ghosts = {method: bench_row(runs, f"{method} ghosts rejected, room")["value"] for method in ("aoa", "pose", "adoa")}
    single = bench_row(runs, "aoa single fix")
    adoa = bench_row(runs, "adoa single fix")
    error = bench_row(runs, "adoa mean error")
    fixes = number_in(error["name"], r"(\d+) fixes")
    header = (
        "epochs", "solver", "us per fix: median / p95 / max", "baseline", "its us per fix", "speed ratio",
        "RMS error / CRB (no fix)", "baseline's (no fix)",
    )  # fmt: skip
    return (
        "Speed (`optiloc bench --only solve`): each solver and the tool a user would pick instead, timed "
        "fix by fix on the same epochs drawn from three rooms (`optiloc.bench.epochs`: a 6 x 4 m room "
        "under a 24-beacon grid at 2.8 m, paper 000's cell, a sparse ceiling with 4 to 6 in view; yaw free, "
        "tilt up to 30, 10 and 15 deg; 1 deg noise), then with a reflection ghost (the bearing of a point "
        "0.5-1 m from its beacon) in 20 % of the epochs. The speed ratio is the baseline's median over "
        "optiloc's (above 1: optiloc is faster); the error is the RMS over the epochs with a fix, over the "
        "Cramer-Rao bound at the true poses with the ghosts left out.\n\n" + table(header, lines) + "\n\n"
        f"In a batch, `aoa` gives {sci(batch['value'])} fixes/s on the room's epochs, {batch['ratio']:.2f} "
        f"times numpy's vectorised closed form, and {cores['ratio']:.2f} times its own speed on one core. "
        f"The blunder search rejects the ghost in {pct(ghosts['aoa'])} %, {pct(ghosts['pose'])} % and "
        f"{pct(ghosts['adoa'])} % of the room's ghost epochs (`aoa`, `pose`, `adoa`). On paper 000's own "
        f"geometry `aoa` takes {single['value']:.0f} us per fix, {single['ratio']:.1f} times faster than the "
        f"paper's Gauss-Newton, and `adoa` {adoa['value']:.0f} us, {round_sig(adoa['ratio'])} times faster "
        f"than its 1 cm exhaustive search ({adoa['baseline'] / 1e6:.2g} s per fix), with a mean error of "
        f"{cm(error['value'], 2)} vs {cm(error['baseline'], 2)} cm on the same {fixes} fixes. "
        f"{saved_stamp(runs[0])}"
    )


# ---------------------------------------------------------------------------------------------------------
# identification


def _ids_plan(runs: Sequence[Run]) -> str:
    plan, capacity = runs[0].document, runs[1].document
    frequencies = and_list([f"{f:g}" for f in plan["frequencies"]])
    aliases = sorted(plan["aliases_hz"])
    gap = min(b - a for a, b in itertools.pairwise(aliases)) if len(aliases) > 1 else math.inf
    pairs = sorted({sum(len(v) for v in code.values()) for code in plan["codes"]})
    pairs_text = word(pairs[0]) if len(pairs) == 1 else f"{pairs[0]} to {pairs[-1]}"
    nested = (
        "and no code contains another, so neither one wrong bin decision nor a missed identifier can turn one "
        "beacon into another"
        if not plan["nested"]
        else "(some codes contain others: a missed identifier can turn one beacon into another)"
    )
    n_f, n_c = len(plan["frequencies"]), len(plan["colours"])
    counts = next(r for r in capacity if r["frequencies"] == n_f and r["colours"] == n_c)
    return (
        f"`optiloc ids plan --fps 240 --beacons 9 --colours 3` picks {frequencies} Hz ({plan['bin_hz']:g} Hz "
        f"bins of a {plan['window_s']:g} s window; aliases kept {gap:g} Hz apart, so an LED or a frame rate "
        f"slightly off nominal still lands on its own bin) and {word(len(plan['codes']))} codes of {pairs_text} "
        f"(colour, frequency) pairs each: any two differ in at least {word(plan['min_distance'])} bins, {nested}. "
        "Capacity with `n_f` frequencies on `n_c` colours: the paper's `(2^n_f - 1)^n_c` counts codes with a "
        f"frequency on every colour ({counts['every-colour']} for {n_f} x {n_c}); allowing DC on some colours, "
        f"as the paper's own example does, gives `2^(n_f n_c) - 1` ({counts['at-least-one']})."
    )


def _ids_roc(runs: Sequence[Run]) -> str:
    d = runs[0].document
    temporal = d["temporal"]
    windows = sorted({r["window_s"] for r in temporal}, key=lambda w: (w != 0.5, w))
    parts = []
    for k, window in enumerate(windows):
        rows = sorted((r for r in temporal if r["window_s"] == window), key=lambda r: r["setting"])
        cited: list[str] = []
        for r in rows:
            if r["correct_rate"] >= 0.5 or cited:
                correct = "" if cited else " correct"
                cited.append(f"{pct(r['correct_rate'])} %{correct if k == 0 else ''} at {r['setting']:g} dB")
                if r["correct_rate"] == 1.0:
                    break
        lead = f"with a {window:g} s window " if k == 0 else f"{window:g} s: "
        parts.append(lead + (", ".join(cited) if cited else "below 50 % throughout"))
    decodes = sum(r["trials"] for r in temporal)
    wrong = sum(r["wrong"] for r in temporal)
    verdict = "not one wrong id" if wrong == 0 else f"{wrong:,} wrong ids"
    rolling = sorted(d["rolling_shutter"], key=lambda r: r["setting"])
    needed = next((r["setting"] for r in rolling if r["setting"] > 0 and r["correct_rate"] >= 0.99), None)
    unmodulated = next(r for r in rolling if r["setting"] == 0)
    named = unmodulated["correct"] + unmodulated["wrong"]
    spots = unmodulated["trials"]
    on_flat = (
        f"names no beacon on any of {spots} unmodulated spots"
        if named == 0
        else (f"names a beacon on {named} of {spots} unmodulated spots")
    )
    if needed is None:
        stripes = "never reaches 99 % in the sweep"
    else:
        shown = [r for r in rolling if r["setting"] == int(r["setting"]) and 2 <= r["setting"] <= needed]
        rates = ", ".join(f"{pct(r['correct_rate'])} % at {r['setting']:g}" for r in reversed(shown))
        stripes = f"needs about {word(int(needed))} stripes across a spot ({rates})"
    return (
        "`optiloc ids roc` measures the temporal decoder on that plan (SNR per identifier and sample; the "
        "identifier's peak in the spectrum of a 0.5 s window stands 16 dB higher): "
        f"{'; '.join(parts)}. Over all {decodes:,} decodes of the sweep {verdict}: below those levels the "
        "decoder answers `unknown`, `ambiguous` or `weak` (a name it will not vouch for), never a guess. An LED "
        "0.7 Hz off its frequency and a Bayer sensor's 10 % colour crosstalk are tested not to mislead it. The "
        f"rolling-shutter decoder {stripes} and {on_flat} (on noise, its false-alarm rate is 1e-3)."
    )


# ---------------------------------------------------------------------------------------------------------
# end to end


def cli(command: str) -> tuple[str, ...]:
    """An ``optiloc`` argv from its command line (no argument holds a space)."""
    return tuple(command.split())


DEMO = cli("demo --out {tmp}/demo --json")
SAVED_BENCH = cli("bench --from {repo}/docs/bench/latest.json --json")
"""The benchmark run `make bench` saved: README's speeds come from it, not from a run of their own."""
SAVED_INTEGRITY = cli(
    "integrity " + " ".join(f"--from {{repo}}/docs/integrity/{name}.json" for name in (
        "aoa_0_reflection", "aoa_1_reflection", "aoa_1_random", "aoa_2_reflection", "aoa_2_random",
        "pose_0_reflection", "pose_1_reflection", "pose_1_random", "pose_2_reflection", "pose_2_random",
    )) + " --json"
)  # fmt: skip
"""The integrity runs saved in docs/integrity (``optiloc integrity --save``): 10^5 epochs a case take an hour."""
SAVED_DESIGN = cli("design --from {repo}/docs/design/office.json --json")
"""The office design saved in docs/design (``make design``: the search and its check take minutes)."""
IMPERFECT_RENDER = cli("render imperfect -o {tmp}/imperfect.mp4 --codec h264 --truth {tmp}/imperfect.csv --json")
IMPERFECT_METHODS = ("aoa", "aoa-gauss-newton", "adoa", "pose")


def _imperfect(method: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Locate the imperfect clip with ``method`` and evaluate the fixes."""
    fixes = f"{{tmp}}/imperfect-{method}.csv"
    return (
        cli(f"locate {{tmp}}/imperfect.mp4 --scene imperfect --method {method} --sigma-deg 1 -o {fixes} --json"),
        cli(f"evaluate {fixes} {{tmp}}/imperfect.csv --json"),
    )


def _identified(identification: dict[str, Any], *, full: str) -> str:
    seen, named = identification["beacon_windows_in_view"], identification["identified"]
    if seen == named:
        return full.format(count=named)
    return f"{pct(named / seen)} % of the beacon-windows in view identified ({named} of {seen})"


def _e2e_default(runs: Sequence[Run]) -> str:
    methods = runs[0].document["methods"]
    aoa, pose = methods["aoa"], methods["pose"]
    labels = {"aoa": "`aoa` (orientation known)", "pose": "`pose` (orientation free)"}
    rows = []
    for name, result in (("aoa", aoa), ("pose", pose)):
        s, m = result["static"], result["moving"]
        rows.append([labels[name], f"{mm(s['mean_m'], 3)} mm", mm(s["median_m"], 3), mm(s["p95_m"], 3),
                     mm(s["max_m"], 3), f"{mm(m['mean_m'], 3)} mm", mm(m["max_m"], 3)])  # fmt: skip
    every = "every beacon in view identified in every window ({count} of {count} beacon-windows)"
    ids = _identified(aoa["identification"], full=every)
    windows = aoa["windows"]
    header = ["method", "static: mean", "median", "p95", "max", "moving 0.5 m/s: mean", "max"]
    return (
        "The default scene (the demo), an ideal camera (the assumed camera is the filming one), H.264 at crf 12: "
        f"{ids}, and\n\n{table(header, rows)}\n\nover {windows['static']} static and {windows['moving']} moving "
        f"windows (the {windows['transition']} windows that straddle a jump between positions are counted, not "
        "scored)."
    )


def _demo_time(runs: Sequence[Run]) -> str:
    d = runs[0].document
    located = and_list([f"{r['locate_seconds']:.0f} s with `{name}`" for name, r in d["methods"].items()])
    return (
        f"`optiloc demo` (what `make demo` runs) took {runs[0].seconds:.0f} s: rendering the {d['frames']} frames "
        f"{d['render_seconds']:.0f} s, locating them {located}. {stamp(runs)}"
    )


def _e2e_imperfect_scene(runs: Sequence[Run]) -> str:
    error = runs[0].document["calibration_error"]
    du, dv = error["principal_point_offset_px"]
    return (
        "The same scene with an imperfect camera (the embedded scene `imperfect`: its scale "
        f"{100.0 * abs(error['k_scale'] - 1.0):.1f} % and its principal point ({du:g}, {dv:g}) px off the assumed "
        f"ones, {runs[0].document['bearing_error_rms_deg']:.2f} deg RMS bearing error), located with `--sigma-deg 1`:"
    )


_PAPER_000 = {"aoa": "14 mm", "aoa-gauss-newton": "14 mm", "adoa": "39 mm (ADOA)", "pose": "39 mm (ADOA)"}


def _e2e_imperfect(runs: Sequence[Run]) -> str:
    evaluations = [run.document for run in runs if run.argv[0] == "evaluate"]
    header = ["method", "static mean", "p95", "max", "predicted (DOP x 1 deg, RMS)", "paper 000, measured"]
    rows = []
    for method, e in zip(IMPERFECT_METHODS, evaluations, strict=True):
        s = e["static"]
        label = f"`{method}`" + (" (paper)" if method == "aoa-gauss-newton" else "")
        rows.append([label, f"{mm(s['mean_m'])} mm", mm(s["p95_m"]), mm(s["max_m"]), f"{mm(s['predicted_rms_m'])} mm",
                     _PAPER_000[method]])  # fmt: skip
    return table(header, rows)


def _e2e_imperfect_ids(runs: Sequence[Run]) -> str:
    identification = runs[-1].document["identification"]
    seen, named = identification["beacon_windows_in_view"], identification["identified"]
    misses = seen - named
    why = (
        "; the three misses: a spot 5.5 px from the image's top edge in two windows, whose blob reaches the "
        "border band the extractor ignores, and a faint one, 1,500 electrons, in the first window"
        if misses == 3
        else ""  # the misses are explained for the three found when this was written
    )
    return f"{pct(named / seen)} % of the beacon-windows in view are identified ({named} of {seen}{why})."


def _quaternion_angle_deg(a: Sequence[float], b: Sequence[float]) -> float:
    dot = abs(sum(x * y for x, y in zip(a, b, strict=True)))
    norm = math.sqrt(sum(x * x for x in a) * sum(y * y for y in b))
    return math.degrees(2.0 * math.acos(min(1.0, dot / norm)))


def _rolling_photo(runs: Sequence[Run]) -> str:
    fix = runs[1].document
    with (_scratch() / runs[0].document["truth"]).open() as handle:  # the render's truth file
        truth = next(csv.DictReader(handle))
    position = math.dist([fix["x_m"], fix["y_m"], fix["z_m"]], [float(truth[k]) for k in ("x_m", "y_m", "z_m")])
    angle = _quaternion_angle_deg(
        [fix[k] for k in ("qx", "qy", "qz", "qw")], [float(truth[k]) for k in ("qx", "qy", "qz", "qw")]
    )
    ids = (
        "every beacon in view its id"
        if fix["identified"] == fix["spots"] and fix["unidentified"] == 0
        else f"{fix['identified']} of its {fix['spots']} spots their ids"
    )
    return (
        "A rolling-shutter photo of the same beacons (`rolling-photo`: a phone-like camera reading 1080 rows in "
        "1/30 s, defocused spots, one frequency per beacon from 4 to 12 stripes across a spot) gives "
        f"{ids} and the pose to {mm(position, 2)} mm and {angle:.2g} deg."
    )


def _phone_photo(runs: Sequence[Run]) -> str:
    fix = runs[1].document
    with (_scratch() / runs[0].document["truth"]).open() as handle:  # the render's truth file
        truth = next(csv.DictReader(handle))
    visible = sorted(k[: -len("_visible")] for k, v in truth.items() if k.endswith("_visible") and v == "1")
    identified = fix["identified_ids"].split()
    position = math.dist([fix["x_m"], fix["y_m"], fix["z_m"]], [float(truth[k]) for k in ("x_m", "y_m", "z_m")])
    sigma = math.sqrt(sum(fix[k] ** 2 for k in ("sigma_x_m", "sigma_y_m", "sigma_z_m")))
    bare = runs[2].document
    bare_error = math.dist([bare["x_m"], bare["y_m"], bare["z_m"]], [float(truth[k]) for k in ("x_m", "y_m", "z_m")])
    bare_sigma = math.sqrt(sum(bare[k] ** 2 for k in ("sigma_x_m", "sigma_y_m", "sigma_z_m")))
    spots = fix["spots_found"]
    rejected = [s for s in spots if s["status"] == "rejected"]
    others = sorted({s["status"] for s in spots if s["beacon_id"] is None})
    named = (
        f"all {len(visible)} beacons in view" if sorted(identified) == visible
        else f"{len(identified)} beacons ({len(visible)} in view)"
    )  # fmt: skip
    reflection = (
        f"the reflection, which carries {rejected[0]['beacon_id']}'s frequency, is rejected by the pose "
        if rejected else "no blob is rejected "
    )  # fmt: skip
    return (
        "A 12 MP phone JPEG (`phone-photo`: five round LEDs 12 cm across switched on and off at 2000-4000 Hz, "
        "clipped bright stripes, vignetting, quality 90, a window and the window glass's mirror image of a "
        f"beacon): `locate-image` finds {len(spots)} bright blobs and names {named}; {reflection}and the "
        f"others are listed as {', '.join(others)}. The row rate comes out {fix['row_rate_scale']:.4f} times "
        f"the camera file's, and the position {mm(position, 1)} mm from the truth, with a predicted sigma of "
        f"{mm(sigma, 1)} mm (status {fix['status']})"
        + (": the 0.05 deg calibration allowance dominates it." if sigma > 2 * bare_sigma else ".")
        + " With the "
        f"centroid model alone (`--sigma-deg 0`: noise, stripes, shading, the perspective term taken out for "
        f"LEDs 12 cm across) the position is {mm(bare_error, 1)} mm off with a predicted sigma of "
        f"{mm(bare_sigma, 1)} mm."
    )


WALK_S = 2
"""The stretch of the ``walk`` scene README's tracking block renders [s]."""


def _walk_track(runs: Sequence[Run]) -> str:
    static, moving = runs[2].document["static"], runs[2].document["moving"]
    fixes = static["count"] + moving["count"]
    single_mean = (static["count"] * static["mean_m"] + moving["count"] * moving["mean_m"]) / fixes
    scores = {name: runs[k].document for name, k in (("cv", 6), ("imu", 7), ("smooth", 8))}
    rows = [
        ("single-epoch `pose` at every frame (`locate --rate frame`, 0.05 deg)", single_mean, math.nan, math.nan,
         fixes),
        *((label, scores[name]["position"]["mean_m"], scores[name]["position"]["p95_m"],
           scores[name]["orientation_deg"]["mean"], scores[name]["frames"])
          for label, name in (("filter, constant velocity (`track`)", "cv"), ("filter + IMU (`track --imu`)", "imu"),
                              ("filter + IMU, smoothed (`track --imu --smooth`)", "smooth"))),
    ]  # fmt: skip
    body = table(
        ("", "mean 3D error", "p95", "orientation error (mean)", "frames"),
        [(label, f"{mm(mean, 2)} mm", "" if math.isnan(p95) else f"{mm(p95, 2)} mm",
          "" if math.isnan(angle) else f"{angle:.3f} deg", count) for label, mean, p95, angle, count in rows],
    )  # fmt: skip
    imu = scores["imu"]["nees"]
    return (
        f"The first {WALK_S} s of `walk` ({runs[0].document['frames']} frames at 240 fps, 1920x1080 H.264, a camera "
        "carried at up to 1.5 m/s under 15 beacons, 9-14 of them in view):\n\n"
        + body
        + f"\n\nWith the IMU the position NEES averages {imu['position_mean']:.2f} (3 for an honest covariance) and "
        f"{pct(imu['position_inside_95_band'])} % of the frames lie inside its chi-square 95 % band. Single-epoch "
        "fixes are scored where `evaluate` scores fixes (consistent ones, in windows that do not straddle two legs "
        "of the walk)."
    )


def _bench_video(runs: Sequence[Run]) -> str:
    decode = bench_row(runs, "locate 1920x1080 H.264", "PyAV")
    real_time = bench_row(runs, "locate 1920x1080 H.264", "real time")
    memory = bench_row(runs, "locate peak memory")
    long_s = number_in(memory["name"], r"(\d+) s clip")
    short_s = number_in(memory["baseline_name"], r"(\d+) s clip")
    return (
        "Speed and memory (`optiloc bench --only video --only memory`): the whole pipeline on 1920x1080 H.264 "
        f"runs at {decode['value']:.0f} frames/s, {decode['ratio']:.2f} of PyAV decoding the same file alone "
        f"({decode['baseline']:.0f} frames/s, measured in the same run) and {real_time['ratio']:.1f} times the "
        f"camera's real time; its peak memory is {memory['value']:.0f} MB on a {long_s} s clip and "
        f"{memory['baseline']:.0f} MB on a {short_s} s one (streaming: one frame in memory). {saved_stamp(runs[0])}"
    )


# ---------------------------------------------------------------------------------------------------------
# photodiodes


TDOA_FLOOR_SIGMA = "1e-5"  # the floor figure's noise on D [m]
TDOA_PHASE_SIGMA = "1e-3"  # [rad]


def _tdoa_no_fix(statuses: dict[str, int]) -> int:
    """Points without a fix, as ``tdoa simulate --rooms`` counts them."""
    return sum(v for k, v in statuses.items() if k not in ("ok", "ambiguous", "does_not_fit"))


def _tdoa_table(runs: Sequence[Run]) -> str:
    point, grid, noisy, rooms = (run.document for run in runs)
    exact = point["mean_error_m"]
    first = f"exact ({sci(exact)} m)" if exact < 1e-9 else f"{cm(exact)} cm off"
    ambiguous = grid["statuses"].get("ambiguous", 0)
    floor = (
        f"the nearest crossing < {ceil_sig(grid['max_error_nearest_m'])} m everywhere; {ambiguous} points have a "
        "second crossing inside the room (`ambiguous`)"
    )
    draws = noisy["statuses"].get("ambiguous", 0)
    draws_text = f"{word(draws)} draw{'s' if draws != 1 else ''} `ambiguous`; " if draws else ""
    noise = (
        f"on D [m], {noisy['trials']} draws: median {cm(noisy['median_error_m'])} cm, mean "
        f"{cm(noisy['mean_error_m'])} cm, RMS {cm(noisy['rms_error_m'])} cm ({draws_text}the worst "
        f"{noisy['max_error_m']:.1f} m off; CRB RMS {cm(noisy['crb_rms_m'])} cm)"
    )
    sweep = rooms["rooms"]
    means = [r["mean_error_nearest_m"] for r in sweep]
    growing = ", growing with the size" if all(b > a for a, b in itertools.pairwise(means)) else ""
    no_fix = [_tdoa_no_fix(r["statuses"]) for r in sweep]
    tight = [r for r in sweep if r["statuses"].get("does_not_fit", 0)]
    sizes = and_list([f"{r['size_m']:g}" for r in tight]) if tight else ""
    counts = and_list([str(r["statuses"]["does_not_fit"]) for r in tight]) if tight else ""
    fit = (
        f" (and in the {sizes} m rooms {counts} points where the 12.7 cm receiver does not fit beside a wall)"
        if tight
        else ""
    )
    size = f"room {sweep[0]['size_m']:g} to {sweep[-1]['size_m']:g} m, same noise"
    room_text = (
        f"mean error of the nearest crossing {cm(means[0])} to {cm(means[-1])} cm{growing} (DOP "
        f"{sweep[0]['median_dop']:.0f} to {sweep[-1]['median_dop']:.0f}); {min(no_fix)} to {max(no_fix)} of "
        f"{sweep[0]['points']} points without a fix{fit}"
    )
    x, y = point["point_m"]
    rows = [
        [f"({x:g}, {y:g}), noise-free", first, 'the crossing "indicates the location" (Fig. 3)'],
        [f"the {grid['points']}-point {grid['spacing_m']:g} m floor grid, noise-free", floor,
         "max 5.568 mm, mean 0.691 mm (Fig. 6)"],
        [f'({x:g}, {y:g}), "Gaussian, sigma 1e-3"', noise, "one estimate, 8.7 cm off (Fig. 4)"],
        [size, room_text, "grows with the size (Fig. 5)"],
    ]  # fmt: skip
    return table(["", "optiloc", "paper 002"], rows)


def _tdoa_readings(runs: Sequence[Run]) -> str:
    phase, floor = runs[0].document, runs[1].document
    per_radian = LIGHT_SPEED / (2.0 * math.pi * 1e6)  # sigma_D per radian of phase at 1 MHz [m]
    needed = float(TDOA_FLOOR_SIGMA) * 0.691e-3 / floor["mean_error_nearest_m"]  # the error scales with sigma_D
    return (
        "The paper does not say what its noise is added to. On the distance difference in metres it reproduces "
        "Fig. 4 (the paper's 8.7 cm is a typical draw, near our median); on the phase in radians "
        f"(`sigma_D = sigma c / (2 pi f)`, {cm(float(TDOA_PHASE_SIGMA) * per_radian)} cm at 1 MHz) the CRB is "
        f"{phase['crb_rms_m']:.1f} m, and on the time in seconds it is absurd. No reading gives Fig. 6's "
        f"millimetres: the mean of 0.691 mm would need `sigma_D` of about {1e6 * needed:.0f} um (a phase of "
        f"{sci(needed / per_radian, 1)} rad at 1 MHz), and the geometry amplifies a distance error "
        f"{floor['median_dop']:.0f} times at the median point of the floor (more near the curve where the "
        "hyperbolas touch, right panel below)."
    )


def _tdoa_physical(runs: Sequence[Run]) -> str:
    noisy, noisy_grid, reflected, reflected_grid = (run.document for run in runs)
    snr = [value for pair in noisy["photodiode_snr_db"] for value in pair]
    x, y = noisy["point_m"]
    return (
        "Physically it is harder still: with 1 W LEDs, 1 cm^2 photodiodes and shot and thermal noise over 10 MHz "
        f"(`--noise photodiode:1`: SNRs of {min(snr):.0f}-{max(snr):.0f} dB per tone at ({x:g}, {y:g})), 0.5 ms "
        f"of signal leaves a CRB of {noisy['crb_rms_m']:.1f} m RMS there, and "
        f"{noisy_grid['statuses'].get('inconsistent', 0)} of the {noisy_grid['points']} grid points get no fix at "
        "all (`inconsistent`); walls reflecting 10 % (`--reflections 0.1 --grid 0.2`) move the fix by "
        f"{cm(reflected['mean_error_m'], 0)} cm at ({x:g}, {y:g}), {cm(reflected_grid['mean_error_nearest_m'], 0)} "
        f"cm on average over the grid, and {reflected_grid['statuses'].get('inconsistent', 0)} points get no fix: "
        "the multipath the paper calls negligible is not, for phases."
    )


def _bench_tdoa(runs: Sequence[Run]) -> str:
    single = bench_row(runs, "tdoa single fix")
    among = bench_row(runs, "tdoa true crossing among the answers")
    points = number_in(among["name"], r"(\d+) points")
    return (
        f"Speed (`optiloc bench --only tdoa`): {single['value'] / 1e3:.2f} ms per fix, {single['ratio']:.1f} "
        "times faster than `scipy.optimize.least_squares` started at the room's centre on the same "
        f"{points} points; and it returns every crossing (the true one among them at {among['value'] * 100:.0f} % "
        f"of the points), where the general solver finds the true one at {among['baseline'] * 100:.0f} %. "
        f"{saved_stamp(runs[0])}"
    )


def _bench_rss(runs: Sequence[Run]) -> str:
    single = bench_row(runs, "rss single fix, 6 LEDs, height unknown")
    accuracy = bench_row(runs, "rss RMS error / CRB, 6 LEDs")
    among = bench_row(runs, "rss true position among the answers, 3 LEDs, noise-free")
    return (
        f"Speed (`optiloc bench --only rss`): {single['value'] / 1e3:.1f} ms per fix of six LEDs with the height "
        f"unknown, {single['ratio']:.1f} times faster than `scipy.optimize.least_squares` started at the LEDs' "
        f"centroid, at the same accuracy ({accuracy['value']:.2f} and {accuracy['baseline']:.2f} of the CRB); with "
        f"three LEDs the true position is among its answers at {among['value'] * 100:.0f} % of the points, where "
        f"the general solver finds it at {among['baseline'] * 100:.0f} %. {saved_stamp(runs[0])}"
    )


def _bench_sweep(runs: Sequence[Run]) -> str:
    started = bench_row(runs, "sweep on 2 Dask workers")
    running = bench_row(runs, "sweep on a running 2-worker cluster")
    points = number_in(started["name"], r"(\d+) design points")
    return (
        f"Speed (`optiloc bench --only sweep`): a sweep of {points} design points (400 Monte Carlo receivers each) "
        f"runs at {started['value']:.2f} points/s on two Dask workers started for it, {started['ratio']:.2f} times "
        f"the {started['baseline']:.2f} points/s of one process, and at {running['value']:.2f} points/s "
        f"({running['ratio']:.2f} times) on a cluster already running. {saved_stamp(runs[0])}"
    )


def _integrity(runs: Sequence[Run]) -> str:
    document = runs[0].document
    rows = document["rows"]
    header = ["case", "epochs", "ok", "unverified", "misleading per 10^4 (worst beacon count)",
              "blunders caught (detectable)", "good rejected", "alarms"]  # fmt: skip
    body = []
    for total in (row for row in rows if row["beacons"] == 0):
        counts = [row for row in rows if row["case"] == total["case"] and row["beacons"] > 0]
        worst = max(counts, key=lambda row: row["misleading"] / row["epochs"])
        worst_rate = 1e4 * worst["misleading"] / worst["epochs"]
        caught = (
            "-" if total["blunder_epochs"] == 0
            else f"{100 * total['blunders_caught_share']:.2f} % ({100 * total['detectable_caught_share']:.2f} %)"
        )  # fmt: skip
        alarms = "-" if total["blunder_epochs"] else f"{100 * total['alarm_rate']:.3f} %"
        body.append([
            total["case"], f"{total['epochs']:,}", f"{100 * total['ok'] / total['epochs']:.1f} %",
            f"{100 * total['unverified'] / total['epochs']:.1f} %",
            f"{total['misleading_per_10k']:.2f} ({worst_rate:.1f} at {worst['beacons']})" if worst_rate else "0",
            caught, f"{100 * total['good_rejected_share']:.2f} %", alarms,
        ])  # fmt: skip
    run = document["runs"][0]
    return table(header, body) + (
        f"\n\n_`make integrity`, saved in `docs/integrity/` ({run['date']}, {run['machine']}): 3-12 beacons an "
        "epoch, counted per beacon count; misleading: `ok`, more than 5 sigma and more than the protection level "
        "off; caught: every blunder rejected, or the fix not `ok`; detectable: blunders beyond their minimal "
        "detectable bias (the tests detect them with probability 0.999, linearised at the truth); alarms: clean "
        "epochs with a rejection or `inconsistent` (the chi-square and the per-bearing tests' false-alarm "
        "probabilities are 0.1 % each)._"
    )


def _photodiode_compare(runs: Sequence[Run]) -> str:
    cube, camera = runs[0].document
    walls = runs[1].document[0]
    seen = (
        f"sees all {word(9)} everywhere"
        if camera["coverage"] == 1.0 and camera["beacons_seen_mean"] == 9.0
        else f"sees {camera['beacons_seen_mean']:.1f} beacons on average"
    )
    return (
        f"`optiloc photodiode compare` on paper 000's nine beacons over 1 m^3, {cube['points']} positions: a cube "
        "whose photodiodes are tilted 1.5 deg and whose gains are 3 % off measures AOAs to "
        f"{cube['bearing_error_rms_deg']:.2f} deg RMS (the paper: 2.4 deg) and positions to {cm(cube['mean_error_m'])} "
        f"cm mean (paper: about 5 cm), seeing {cube['beacons_seen_mean']:.1f} beacons on average and positioning "
        f"at {100 * cube['coverage']:.0f} % of the points (at least two beacons in its octant); a camera with 1 deg "
        f"per axis ({camera['bearing_error_rms_deg']:.2f} deg RMS) {seen} and positions to "
        f"{cm(camera['mean_error_m'])} cm (paper: 1.4 cm). In a 3 x 3 x 1.25 m room whose walls reflect 20 % "
        f"(`--reflections 0.2`) the cube's AOA error grows to {walls['bearing_error_rms_deg']:.1f} deg RMS and its "
        f"position error to {cm(walls['mean_error_m'], 0)} cm: light off the walls reaches photodiodes that a "
        "beacon's direct light misses, so beacons outside the octant seem to be in it, at wrong angles (a camera "
        "images the walls' light as a diffuse background, not as spots, and is left as it is)."
    )


def _tdoa_amplitudes(runs: Sequence[Run]) -> str:
    plain, aided, grid, noisy = (run.document for run in runs)
    x, y = plain["point_m"]
    choices, noisy_choices = grid["amplitude_choices"], noisy["amplitude_choices"]
    decided = noisy_choices["right"] + noisy_choices["wrong"]
    return (
        f"**RSS-aided TDOA** (`--amplitudes`). The same two photodiodes measure each tone's amplitude (I/Q after "
        "the band-pass); the Lambertian model of eq. (2) predicts it at each crossing, and a likelihood-ratio test "
        f"chooses. At ({x:g}, {y:g}) the phases alone give `{plain['status']}` and a first estimate "
        f"{cm(plain['mean_error_m'], 0)} cm off; with the amplitudes the fix is `{aided['status']}` and exact "
        f"({sci(aided['mean_error_m'], 1)} m). Over the 625-point grid, noise-free (the test at the modelled "
        f"photodiode noise), the amplitudes choose right at {choices['right']} of the "
        f"{choices['right'] + choices['wrong'] + choices['undecided']} points with two crossings in the room, "
        f"wrong at {choices['wrong']}, and leave {word(choices['undecided'])} `ambiguous` whose crossings they "
        f"cannot tell apart; every fix is then within {ceil_sig(grid['max_error_m'])} m. With 0.1 mm on each "
        f"distance difference (`--noise distance:1e-4`) they choose right at {noisy_choices['right']} of "
        f"{decided} ({pct(noisy_choices['right'] / decided)} %)."
    )


def _rss_compare(runs: Sequence[Run]) -> str:
    clean, walls = ({row["method"]: row for row in run.document["methods"]} for run in runs)
    points, reflectivity = runs[0].document["points"], runs[1].document["reflectivity"]
    rss, cube, tdoa, aided = clean["rss"], clean["corner cube"], clean["tdoa"], clean["tdoa+rss"]
    ambiguous = rss["statuses"].get("ambiguous", 0)
    rows = []
    for name, row in clean.items():
        other = walls[name]
        rows.append([
            f"`{name}`", f"{100 * row['coverage_ok']:.0f} %", cm(row["median_error_m"]), cm(row["median_crb_m"]),
            f"{100 * other['coverage_ok']:.0f} %", cm(other["median_error_m"]),
        ])  # fmt: skip
    text = table(
        ["method", "consistent", "median error [cm]", "median CRB [cm]",
         f"consistent, walls {100 * reflectivity:.0f} %", "median error [cm], walls"],
        rows,
    )  # fmt: skip
    return text + (
        f"\n\n`optiloc rss compare --spacing 0.5` ({points} floor points; errors of consistent fixes, `ok` or "
        "`unverified`, horizontal). "
        f"The modelled noise over TDOA's 10 MHz band leaves its phases a median CRB of {tdoa['median_crb_m']:.0f} m: "
        f"`ok` at {100 * tdoa['coverage_ok']:.0f} % of the floor ({100 * aided['coverage_ok']:.0f} % with the "
        f"amplitudes). RSS from the same front end reaches {cm(rss['median_error_m'])} cm (each fix's error a "
        f"median {rss['median_error_over_crb']:.2f} of its own CRB), but with the paper's two LEDs it has as "
        "many readings as unknowns: "
        f"{ambiguous} of {rss['points']} points are `ambiguous` (two circles, the mirror crossing in the room; a "
        f"prior's pick is {cm(rss['mean_error_nearest_m'])} cm off on average). The corner cube sees both LEDs "
        f"inside its octant at {100 * cube['coverage_ok']:.0f} % of the floor; its two bearings leave one "
        "redundant angle, too few to see a blunder: its fixes are `unverified`. Walls reflecting "
        f"{100 * reflectivity:.0f} % bias RSS, whose model has no multipath, to {cm(walls['rss']['median_error_m'])} "
        "cm, and light off them reaches the cube's photodiodes from inside its octant: it then positions at "
        f"{100 * walls['corner cube']['coverage_ok']:.0f} % of the floor, "
        f"{cm(walls['corner cube']['median_error_m'], 0)} cm off."
    )


def _rss_calibrate(runs: Sequence[Run]) -> str:
    calibration, located = runs[2].document, runs[4].document
    leds = calibration["leds"]
    gain_error = max(abs(led["gain"] - 1.0) for led in leds)
    order_error = max(abs(led["order"] - 1.0) for led in leds)
    errors = located["summary"]["errors"]
    return (
        f"Calibrated from {runs[1].document['epochs']} reference points (tilted up to 20 deg, 1 % noise per "
        f"reading; `rss simulate` then `rss calibrate --fit gain,order,detector_order`), the {len(leds)} LEDs' "
        f"gains come out within {100 * gain_error:.1f} % of the truth (stated 1-sigma "
        f"{100 * max(led['gain_sigma'] for led in leds):.1f} % at most), their orders within {order_error:.3f}, the "
        f"detector's order {calibration['detector_order']:.3f} +- {calibration['detector_order_sigma']:.3f} (truth "
        f"1), and the residual {100 * calibration['residual_rms_relative']:.2f} % RMS. With that model, "
        f"{errors['count']} fresh level points: median error {cm(errors['median_m'])} cm, 95 % "
        f"{cm(errors['p95_m'])} cm, the stated sigma {cm(errors['predicted_rms_m'])} cm RMS."
    )


# ---------------------------------------------------------------------------------------------------------
# the registry


def _blocks(*blocks: Block) -> dict[str, Block]:
    return {block.name: block for block in blocks}


BLOCKS: dict[str, Block] = _blocks(
    Block("dop-table", (cli("dop table --json"),), _dop_table),
    Block(
        "dop-isotropic",
        (
            cli("dop table --json"),
            *(
                cli(f"dop cell --layout {layout} --convention isotropic --json")
                for layout in ("triangle", "square", "hexagon")
            ),
        ),
        _dop_isotropic,
    ),
    Block("dop-min-ratio", (cli("dop min-ratio --fov-deg 120 --json"),), _dop_min_ratio),
    Block("design-office", (SAVED_DESIGN,), _design_office),
    Block("solve-experiment", (cli("solve experiment --json"),), _solve_experiment, slow=True),
    Block(
        "montecarlo",
        (
            cli(
                "montecarlo --layout square --trials 100 --method aoa --method aoa-gauss-newton --method adoa "
                "--method pose --json"
            ),
            cli("montecarlo --layout triangle --trials 100 --json"),
            cli("montecarlo --layout hexagon --trials 100 --json"),
        ),
        _montecarlo,
        slow=True,
    ),
    Block("bench-solve", (SAVED_BENCH,), _bench_solve),
    Block(
        "ids-plan",
        (cli("ids plan --fps 240 --beacons 9 --colours 3 --json"), cli("ids capacity --json")),
        _ids_plan,
    ),
    Block("ids-roc", (cli("ids roc --json"),), _ids_roc),
    Block("e2e-default", (DEMO,), _e2e_default, slow=True),
    Block("demo-time", (DEMO,), _demo_time, measured=True, slow=True),
    Block("e2e-imperfect-scene", (cli("scene show imperfect --json"),), _e2e_imperfect_scene),
    Block(
        "e2e-imperfect",
        (IMPERFECT_RENDER, *(command for method in IMPERFECT_METHODS for command in _imperfect(method))),
        _e2e_imperfect,
        slow=True,
    ),
    Block("e2e-imperfect-ids", (IMPERFECT_RENDER, *_imperfect("aoa")), _e2e_imperfect_ids, slow=True),
    Block(
        "rolling-photo",
        (
            cli("render rolling-photo -o {tmp}/photo.png --truth {tmp}/photo.csv --json"),
            cli("locate-image {tmp}/photo.png --scene rolling-photo --json"),
        ),
        _rolling_photo,
    ),
    Block(
        "phone-photo",
        (
            cli("render phone-photo -o {tmp}/phone.jpg --truth {tmp}/phone.csv --json"),
            cli("locate-image {tmp}/phone.jpg --scene phone-photo --json"),
            cli("locate-image {tmp}/phone.jpg --scene phone-photo --sigma-deg 0 --json"),
        ),
        _phone_photo,
    ),
    Block(
        "walk-track",
        (
            cli(
                f"render walk -o {{tmp}}/walk.mp4 --codec h264 --duration-s {WALK_S} --truth {{tmp}}/walk.csv "
                "--imu {tmp}/imu.csv --json"
            ),
            cli("locate {tmp}/walk.mp4 --scene walk --method pose --rate frame -o {tmp}/single.csv --json"),
            cli("evaluate {tmp}/single.csv {tmp}/walk.csv --json"),
            cli("track {tmp}/walk.mp4 --scene walk --sigma-deg 0.01 -o {tmp}/cv.csv --json"),
            cli("track {tmp}/walk.mp4 --scene walk --sigma-deg 0.01 --imu {tmp}/imu.csv -o {tmp}/fused.csv --json"),
            cli(
                "track {tmp}/walk.mp4 --scene walk --sigma-deg 0.01 --imu {tmp}/imu.csv --smooth -o {tmp}/smooth.csv "
                "--json"
            ),
            cli("evaluate {tmp}/cv.csv {tmp}/walk.csv --json"),
            cli("evaluate {tmp}/fused.csv {tmp}/walk.csv --plot {tmp}/track.png --json"),
            cli("evaluate {tmp}/smooth.csv {tmp}/walk.csv --json"),
        ),
        _walk_track,
        slow=True,
    ),
    Block("bench-video", (SAVED_BENCH,), _bench_video),
    Block(
        "tdoa-table",
        (
            cli("tdoa simulate --json"),
            cli("tdoa simulate --grid 0.2 --json"),
            cli("tdoa simulate --point 2.5,2 --noise distance:1e-3 --trials 300 --json"),
            cli("tdoa simulate --rooms 1,2,3,4,5 --noise distance:1e-3 --json"),
        ),
        _tdoa_table,
    ),
    Block(
        "tdoa-readings",
        (
            cli(f"tdoa simulate --noise phase:{TDOA_PHASE_SIGMA} --json"),
            cli(f"tdoa simulate --grid 0.2 --noise distance:{TDOA_FLOOR_SIGMA} --json"),
        ),
        _tdoa_readings,
    ),
    Block(
        "tdoa-physical",
        (
            cli("tdoa simulate --noise photodiode:1 --json"),
            cli("tdoa simulate --grid 0.2 --noise photodiode:1 --json"),
            cli("tdoa simulate --reflections 0.1 --json"),
            cli("tdoa simulate --reflections 0.1 --grid 0.2 --json"),
        ),
        _tdoa_physical,
        slow=True,
    ),
    Block("bench-tdoa", (SAVED_BENCH,), _bench_tdoa),
    Block(
        "photodiode-compare",
        (cli("photodiode compare --json"), cli("photodiode compare --reflections 0.2 --json")),
        _photodiode_compare,
    ),
    Block("bench-rss", (SAVED_BENCH,), _bench_rss),
    Block("bench-sweep", (SAVED_BENCH,), _bench_sweep),
    Block("integrity", (SAVED_INTEGRITY,), _integrity),
    Block(
        "tdoa-amplitudes",
        (
            cli("tdoa simulate --point 3.3,1.1 --json"),
            cli("tdoa simulate --point 3.3,1.1 --amplitudes --json"),
            cli("tdoa simulate --grid 0.2 --amplitudes --json"),
            cli("tdoa simulate --grid 0.2 --amplitudes --noise distance:1e-4 --json"),
        ),
        _tdoa_amplitudes,
    ),
    Block(
        "rss-compare",
        (cli("rss compare --spacing 0.5 --json"), cli("rss compare --spacing 0.5 --reflections 0.1 --json")),
        _rss_compare,
    ),
    Block(
        "rss-calibrate",
        (
            cli("beacons grid --nx 3 --ny 2 --spacing 2 --height 2.8 --center 3,2 -o {tmp}/rss-leds.yaml --json"),
            cli("rss simulate --beacons {tmp}/rss-leds.yaml --points 40 --tilt-deg 20 -o {tmp}/rss-ref.csv --json"),
            cli(
                "rss calibrate --beacons {tmp}/rss-leds.yaml --measurements {tmp}/rss-ref.csv "
                "--fit gain,order,detector_order -o {tmp}/rss-model.yaml --json"
            ),
            cli("rss simulate --beacons {tmp}/rss-leds.yaml --points 100 --seed 1 -o {tmp}/rss-test.csv --json"),
            cli(
                "rss locate --beacons {tmp}/rss-leds.yaml --measurements {tmp}/rss-test.csv "
                "--model {tmp}/rss-model.yaml --json"
            ),
        ),
        _rss_calibrate,
    ),
)


# ---------------------------------------------------------------------------------------------------------
# the command line


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="README.md's generated result blocks.")
    action = parser.add_mutually_exclusive_group(required=True)
    action.add_argument("--write", action="store_true", help="regenerate the blocks in README.md")
    action.add_argument("--check", action="store_true", help="exit 1 and print a diff when a block differs")
    action.add_argument("--print", action="store_true", help="print the blocks as generated, change nothing")
    action.add_argument("--list", action="store_true", help="the blocks, their commands and checks")
    parser.add_argument("names", nargs="*", help="blocks (default: all)")
    options = parser.parse_args(argv)
    unknown = [name for name in options.names if name not in BLOCKS]
    if unknown:
        parser.error(f"unknown block(s) {', '.join(unknown)}; expected some of {', '.join(BLOCKS)}")
    names = options.names or list(BLOCKS)
    try:
        if options.list:
            for name in names:
                block = BLOCKS[name]
                kind = f"{block.check_kind}{', slow' if block.slow else ''}"
                print(f"{name} ({kind}):")
                for command in block.commands:
                    print("    optiloc " + " ".join(command))
            return 0
        if options.print:
            for name in names:
                print(f"<!-- generated: {name} -->\n{generate(BLOCKS[name])}\n{END}")
            return 0
        if options.write:
            for diff in write(names):
                print(diff)
            return 0
        failed = 0
        for name in names:
            start = time.perf_counter()
            problem = check(name)
            status = "differs" if problem else "ok"
            print(f"{name}: {status} ({BLOCKS[name].check_kind}, {time.perf_counter() - start:.0f} s)")
            if problem:
                print(problem)
                failed += 1
        return 1 if failed else 0
    except ReadmeError as error:
        print(f"readme: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
