"""Saved benchmark runs, and a run compared with an earlier one."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from optiloc._files import provenance
from optiloc.bench.registry import BenchRow
from optiloc.errors import FileFormatError, OutputError

__all__ = ["Change", "compare_runs", "load_run", "run_document", "save_run"]

FORMAT = "optiloc-bench/1"


def run_document(rows: list[BenchRow], repeats: int) -> dict[str, Any]:
    """A run as JSON: its rows, and when, where and with what it was measured."""
    return {
        "format": FORMAT,
        **provenance(),
        "repeats": repeats,
        "rows": [row.as_dict() for row in rows],
    }


def save_run(document: dict[str, Any], path: str | Path) -> None:
    """Write a run (:func:`run_document`) to ``path``."""
    try:
        Path(path).write_text(json.dumps(document, indent=1) + "\n")
    except OSError as error:
        raise OutputError(path, f"cannot write the benchmark run: {error.strerror or error}") from None


def load_run(path: str | Path) -> tuple[dict[str, Any], list[BenchRow]]:
    """A saved run: its document and its rows (:class:`~optiloc.errors.FileFormatError` for a file that
    is not one, naming the field)."""
    try:
        document = json.loads(Path(path).read_text())
    except OSError as error:
        raise FileFormatError(path, "", f"cannot read: {error.strerror or error}") from None
    except (ValueError, UnicodeDecodeError, RecursionError) as error:  # JSONDecodeError is a ValueError
        raise FileFormatError(path, "", f"not a JSON document ({type(error).__name__})") from None
    if not isinstance(document, dict) or document.get("format") != FORMAT:
        raise FileFormatError(path, "format", f"expected {FORMAT!r}: a file saved by optiloc bench --save")
    entries = document.get("rows", [])
    if not isinstance(entries, list):
        raise FileFormatError(path, "rows", "expected a list of benchmark rows")
    repeats = document.get("repeats", 1)
    if not isinstance(repeats, int) or isinstance(repeats, bool) or repeats < 1:
        raise FileFormatError(path, "repeats", f"expected a positive integer, got {repeats!r}")
    rows = []
    for index, entry in enumerate(entries):
        try:
            rows.append(_checked_row(BenchRow.from_dict(entry)))
        except (TypeError, ValueError, AttributeError) as error:
            raise FileFormatError(path, f"rows[{index}]", f"not a benchmark row ({error})") from None
    return document, rows


def _checked_row(row: BenchRow) -> BenchRow:
    """``row`` if its fields have the types a run writes (ValueError otherwise)."""
    if not all(isinstance(text, str) for text in (row.name, row.unit, row.baseline_name)):
        raise ValueError("name, unit and baseline_name must be strings")
    numbers = [row.value, row.baseline, row.ratio]
    for spread in (row.spread, row.baseline_spread):
        if spread is not None:
            numbers += [spread.median, spread.p95, spread.max]
    if not all(isinstance(x, int | float) and not isinstance(x, bool) for x in numbers):
        raise ValueError("value, baseline, ratio and the spreads must be numbers")
    return row


@dataclass(frozen=True)
class Change:
    """One row measured now and in an earlier run: ``change`` is the ratio of their ratios against
    the same baseline, above 1 when optiloc got better (the baseline's own speed cancels out)."""

    name: str
    baseline_name: str
    unit: str
    value: float
    earlier_value: float
    ratio: float
    earlier_ratio: float

    @property
    def change(self) -> float:
        return self.ratio / self.earlier_ratio if self.earlier_ratio else math.nan

    def as_dict(self) -> dict[str, Any]:
        """Plain dict (JSON-ready), with ``change``."""
        return {**self.__dict__, "change": self.change}


def compare_runs(rows: list[BenchRow], earlier: list[BenchRow]) -> list[Change]:
    """The rows of this run that an earlier run also has (same name and baseline), in this run's order."""
    then = {(row.name, row.baseline_name): row for row in earlier}
    changes = []
    for row in rows:
        old = then.get((row.name, row.baseline_name))
        if old is not None:
            changes.append(Change(row.name, row.baseline_name, row.unit, row.value, old.value, row.ratio, old.ratio))
    return changes
