"""Reading and writing beacon maps: YAML, JSON and CSV.

YAML and JSON hold one document::

    description: optional free text
    beacons:
      - {id: B1, x_m: 0.0, y_m: 0.0, z_m: 1.0}
      - {id: B2, x_m: 0.5, y_m: 0.0, z_m: 1.0, code: {...}}

CSV holds positions only, with the header ``id,x_m,y_m,z_m``; blank lines and lines starting with
``#`` are skipped. Every error names the file and the line (CSV) or the field path (YAML, JSON).
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from optiloc._files import csv_records, field_path, finite_number, parse_document, read_text, write_text
from optiloc.beacons.map import BeaconMap, MapEntryError
from optiloc.errors import FileFormatError

__all__ = ["CSV_COLUMNS", "beacons_from_document", "load_beacons", "save_beacons"]

CSV_COLUMNS = ("id", "x_m", "y_m", "z_m")
_SUFFIXES = {".yaml": "yaml", ".yml": "yaml", ".json": "json", ".csv": "csv"}


class _BeaconEntry(BaseModel):
    # a YAML id written as 7 becomes "7"; coordinates are strict: "1.0" in quotes is a mistake, not a number
    model_config = ConfigDict(extra="forbid", coerce_numbers_to_str=True, allow_inf_nan=False)

    id: str = Field(min_length=1)
    x_m: float = Field(strict=True)
    y_m: float = Field(strict=True)
    z_m: float = Field(strict=True)
    code: dict[str, Any] | None = None


class _BeaconFile(BaseModel):
    model_config = ConfigDict(extra="forbid")

    description: str | None = None
    beacons: list[_BeaconEntry]


def _file_kind(path: Path) -> str:
    kind = _SUFFIXES.get(path.suffix.lower())
    if kind is None:
        raise FileFormatError(
            path,
            "",
            f"unknown beacon file type {path.suffix!r}; expected .yaml, .yml, .json or .csv",
        )
    return kind


def beacons_from_document(document: Any, path: str | Path) -> BeaconMap:
    """A beacon map from a parsed document with a ``beacons`` list (a beacon file, or a scene).

    Raises
    ------
    FileFormatError
        Naming ``path`` and the field (``beacons[2].x_m``).
    """
    if not isinstance(document, dict):
        raise FileFormatError(path, "", "expected a mapping with a 'beacons' list at the top level")
    try:
        parsed = _BeaconFile.model_validate(document)
    except ValidationError as error:
        first = error.errors()[0]
        more = error.error_count() - 1
        suffix = f" (and {more} more problem{'s' if more > 1 else ''})" if more else ""
        raise FileFormatError(path, field_path(first["loc"]), first["msg"] + suffix) from None
    entries = parsed.beacons
    try:
        return BeaconMap(
            [entry.id for entry in entries],
            # reshape: an empty list still has shape (0, 3), so the map reports "empty", not a shape error
            np.array([[entry.x_m, entry.y_m, entry.z_m] for entry in entries]).reshape(-1, 3),
            {entry.id: entry.code for entry in entries if entry.code is not None},
        )
    except MapEntryError as problem:
        where = "beacons" if problem.index is None else f"beacons[{problem.index}]"
        if problem.field_name:
            where += f".{problem.field_name}"
        raise FileFormatError(path, where, problem.message) from None


def _from_csv(path: Path) -> BeaconMap:
    header: list[str] | None = None
    ids: list[str] = []
    rows: list[list[float]] = []
    lines: list[int] = []
    for line, fields in csv_records(path):
        if header is None:
            header = fields
            if tuple(header) != CSV_COLUMNS:
                raise FileFormatError(
                    path, f"line {line}", f"expected the columns {','.join(CSV_COLUMNS)}, got {','.join(header)}"
                )
            continue
        if len(fields) != len(CSV_COLUMNS):
            raise FileFormatError(path, f"line {line}", f"expected {len(CSV_COLUMNS)} values, got {len(fields)}")
        rows.append(
            [
                finite_number(path, line, name, value, " [m]")
                for name, value in zip(CSV_COLUMNS[1:], fields[1:], strict=True)
            ]
        )
        ids.append(fields[0])
        lines.append(line)
    if header is None:
        raise FileFormatError(path, "", f"the file is empty; expected the header {','.join(CSV_COLUMNS)}")
    try:
        return BeaconMap(ids, np.array(rows, dtype=np.float64).reshape(-1, 3))
    except MapEntryError as problem:
        where = "" if problem.index is None else f"line {lines[problem.index]}"
        field = f"{problem.field_name}: " if problem.field_name and where else ""
        raise FileFormatError(path, where, field + problem.message) from None


def load_beacons(path: str | Path) -> BeaconMap:
    """Read a beacon map from a ``.yaml``/``.yml``, ``.json`` or ``.csv`` file.

    Raises
    ------
    FileFormatError
        The file is missing, of an unknown type, or malformed; the message names the file and the
        line or field, and what was expected.
    """
    file_path = Path(path)
    kind = _file_kind(file_path)
    if kind == "csv":
        return _from_csv(file_path)
    return beacons_from_document(parse_document(file_path, read_text(file_path), kind), file_path)


def _as_document(beacons: BeaconMap) -> dict[str, Any]:
    entries = []
    for beacon_id, (x, y, z) in zip(beacons.ids, beacons.positions.tolist(), strict=True):
        entry: dict[str, Any] = {"id": beacon_id, "x_m": x, "y_m": y, "z_m": z}
        if beacon_id in beacons.codes:
            entry["code"] = dict(beacons.codes[beacon_id])
        entries.append(entry)
    return {"beacons": entries}


def save_beacons(beacons: BeaconMap, path: str | Path) -> Path:
    """Write a beacon map; the suffix chooses YAML, JSON or CSV. Returns the path written.

    Raises
    ------
    FileFormatError
        Unknown suffix, or a map with codes written to CSV (which has no column for them).
    """
    file_path = Path(path)
    kind = _file_kind(file_path)
    if kind == "csv":
        if beacons.codes:
            raise FileFormatError(file_path, "", "CSV holds no identifier codes; save as .yaml or .json")
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(CSV_COLUMNS)
        for beacon_id, position in zip(beacons.ids, beacons.positions.tolist(), strict=True):
            writer.writerow([beacon_id, *map(repr, position)])  # repr: the shortest text that reads back exactly
        text = buffer.getvalue()
    elif kind == "json":
        text = json.dumps(_as_document(beacons), indent=2) + "\n"
    else:
        text = yaml.safe_dump(_as_document(beacons), sort_keys=False)
    return write_text(file_path, text)
