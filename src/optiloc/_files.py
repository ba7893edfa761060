"""Reading and writing text files with errors that name the file."""

from __future__ import annotations

import csv
import datetime
import json
import math
import os
import platform
import sys
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import yaml

from optiloc.errors import FileFormatError, OutputError

__all__ = [
    "MAX_TEXT_BYTES",
    "STDIN",
    "CsvStream",
    "LineStream",
    "csv_records",
    "csv_stream",
    "finite_number",
    "jsonable",
    "parse_document",
    "provenance",
    "read_text",
    "write_parquet",
    "write_text",
]


MAX_TEXT_BYTES = 256 * 2**20
"""Largest text input optiloc reads (beacon maps, bearings, measurements, scenes, cameras, fixes,
truth) [bytes]: 256 MiB, a day of 60 Hz bearings to 20 beacons. CSV files are streamed
(:func:`csv_stream`); a YAML or JSON document, parsed whole, takes up to about ten times its size."""


def provenance() -> dict[str, Any]:
    """When, where and with what a saved result was made: ``optiloc`` (version), ``date``,
    ``machine``, ``python``."""
    from optiloc import __version__

    return {
        "optiloc": __version__,
        "date": datetime.date.today().isoformat(),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, {platform.system()}",
        "python": platform.python_version(),
    }


def _check_size(path: Path) -> None:
    """Refuse a missing file or one larger than :data:`MAX_TEXT_BYTES`, before reading it."""
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise FileFormatError(path, "", "no such file") from None
    except OSError as error:
        raise FileFormatError(path, "", f"cannot read the file: {error}") from None
    if size > MAX_TEXT_BYTES:
        raise FileFormatError(
            path, "", f"{size / 2**20:.0f} MiB; text inputs are limited to {MAX_TEXT_BYTES // 2**20} MiB"
        )


def read_text(path: Path) -> str:
    """The file's text (UTF-8; a byte-order mark, as Excel writes, is dropped).

    Raises
    ------
    FileFormatError
        The file is missing, cannot be read, or is larger than :data:`MAX_TEXT_BYTES`.
    """
    _check_size(path)
    try:
        return path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise FileFormatError(path, "", "no such file") from None
    except (OSError, UnicodeDecodeError) as error:
        raise FileFormatError(path, "", f"cannot read the file: {error}") from None


def csv_stream(path: Path) -> Iterator[tuple[int, list[str]]]:
    """Every record of a CSV file as the csv module reads it (nothing skipped, nothing stripped),
    with its (last) line number, read as it is consumed: the file's text is never held whole.

    Raises
    ------
    FileFormatError
        As :func:`read_text`; naming the line: text the csv module cannot read (a NUL, a field over
        its 131,072-character limit, an unclosed quote at the end) or that is not UTF-8.
    """
    _check_size(path)
    try:
        # newline="": the csv module handles line ends itself (a quoted field may hold one)
        with path.open(encoding="utf-8-sig", newline="") as file:
            reader = csv.reader(file)
            try:
                for record in reader:
                    # line_num counts the lines read so far: the record's (last) line
                    yield reader.line_num, record
            except csv.Error as error:
                raise FileFormatError(path, f"line {reader.line_num + 1}", f"not readable as CSV: {error}") from None
            except UnicodeDecodeError:
                raise FileFormatError(path, *_undecodable(path)) from None
    except FileNotFoundError:
        raise FileFormatError(path, "", "no such file") from None
    except OSError as error:
        raise FileFormatError(path, "", f"cannot read the file: {error}") from None


def _undecodable(path: Path) -> tuple[str, str]:
    """Where the first byte that is not UTF-8 is, and the message: the decoder reads ahead in
    blocks, so its own position is not the line's."""
    data = path.read_bytes()
    try:
        data.decode("utf-8")
    except UnicodeDecodeError as error:
        line = data.count(b"\n", 0, error.start) + 1
        return f"line {line}", f"not UTF-8 text (byte {data[error.start]:#04x})"
    return "", "not UTF-8 text"  # changed while read


def csv_records(path: Path) -> Iterator[tuple[int, list[str]]]:
    """The records of a CSV file with their line numbers, fields stripped; blank lines and lines
    starting with ``#`` are skipped. Streamed and refused as :func:`csv_stream`."""
    for line, record in csv_stream(path):
        if not record or not "".join(record).strip() or record[0].lstrip().startswith("#"):
            continue
        yield line, [value.strip() for value in record]


def field_path(location: Iterable[int | str]) -> str:
    """A validation error's location as a field path: ``("beacons", 2, "x_m")`` -> ``beacons[2].x_m``."""
    text = ""
    for part in location:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text


def finite_number(path: Path, line: int, name: str, text: str, unit: str = "") -> float:
    """``text`` as a finite float, else a :class:`FileFormatError` naming the file, line and field."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan  # not a number at all: the same error as NaN or infinity below
    if not math.isfinite(value):
        raise FileFormatError(path, f"line {line}", f"{name}: expected a finite number{unit}, got {text!r}")
    return value


def write_text(path: Path, text: str) -> Path:
    """Write ``text`` (UTF-8), creating missing parent folders; return the path.

    Raises
    ------
    OutputError
        The path is a folder or cannot be written.
    """
    if path.is_dir():
        raise OutputError(path, "is a folder; expected a file name")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    except OSError as error:
        raise OutputError(path, f"cannot write the file: {error.strerror or error}") from None
    return path


def parse_document(path: Path, text: str, kind: str) -> Any:
    """Parse ``text`` as ``kind`` (``json`` or ``yaml``).

    Raises
    ------
    FileFormatError
        Naming the line and the problem, on one line.
    """
    if kind == "json":
        try:
            return json.loads(text)
        except json.JSONDecodeError as error:
            raise FileFormatError(path, f"line {error.lineno}", f"invalid JSON: {error.msg}") from None
        except RecursionError:
            raise FileFormatError(path, "", "nested too deeply to read (lists or mappings thousands deep)") from None
        except ValueError as error:  # an integer of more digits than Python converts
            raise FileFormatError(path, "", f"invalid JSON: {error}") from None
    try:
        return yaml.safe_load(text)
    except RecursionError:
        raise FileFormatError(path, "", "nested too deeply to read (lists or mappings thousands deep)") from None
    except ValueError as error:  # an integer of more digits than Python converts
        raise FileFormatError(path, "", f"invalid YAML: {error}") from None
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else ""  # the mark counts lines from 0
        problem = getattr(error, "problem", None) or " ".join(str(error).split())  # PyYAML's text spans lines
        raise FileFormatError(path, where, f"invalid YAML: {problem}") from None


def jsonable(value: Any) -> Any:
    """``value`` with numpy types made plain and NaN / infinity made ``null``."""
    if isinstance(value, dict):
        return {str(key): jsonable(item) for key, item in value.items()}  # JSON keys can only be strings
    if isinstance(value, list | tuple):
        return [jsonable(item) for item in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        return jsonable(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Path):
        return str(value)
    return value


def write_parquet(path: str | Path, columns: Sequence[str], rows: Sequence[Mapping[str, Any]]) -> Path:
    """Write ``rows`` (mappings holding every one of ``columns``) as a Parquet table (pyarrow), the
    columns in that order; readable by ``pandas.read_parquet``.

    Raises
    ------
    OutputError
        The path is a folder or cannot be written.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    target = Path(path)
    if target.is_dir():
        raise OutputError(target, "is a folder; expected a Parquet file name")
    try:
        table = pa.table({column: [row[column] for row in rows] for column in columns})
        target.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(table, target)
    except OSError as error:
        raise OutputError(target, f"cannot write the file: {error.strerror or error}") from None
    except pa.lib.ArrowException as error:  # a column of mixed types
        raise OutputError(target, f"the table is not one type per column: {str(error)[:200]}") from None
    return target


STDIN = Path("-")
"""The path that stands for standard input (a video piped in) or output (fixes streamed out)."""


class LineStream:
    """A text file written a line at a time and flushed, so that the lines written survive whatever
    happens later (use as a context manager); ``-`` writes to standard output (left open).

    Raises
    ------
    OutputError
        The path is a folder or cannot be written.
    """

    def __init__(self, path: str | Path, kind: str = "text", newline: str | None = None) -> None:
        self.path = Path(path)
        self._owned = self.path != STDIN
        if not self._owned:
            self._file: TextIO = sys.stdout
        elif self.path.is_dir():
            raise OutputError(self.path, f"is a folder; expected a {kind} file name")
        else:
            try:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                self._file = self.path.open("w", newline=newline, encoding="utf-8")
            except OSError as error:
                raise OutputError(self.path, f"cannot write the file: {error.strerror or error}") from None
        self.count = 0

    def write_line(self, text: str) -> None:
        self._file.write(text + "\n")
        self._file.flush()
        self.count += 1

    def close(self) -> None:
        if self._owned:
            self._file.close()
        else:
            self._file.flush()

    def __enter__(self) -> LineStream:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class CsvStream(LineStream):
    """A CSV file written a row at a time and flushed (:class:`LineStream`).

    Raises
    ------
    OutputError
        The path is a folder or cannot be written.
    """

    def __init__(self, path: str | Path, header: Iterable[str]) -> None:
        # newline="": the csv writer writes its own line ends, which text mode must not translate
        super().__init__(path, "CSV", newline="")
        self._writer = csv.writer(self._file)
        self._writer.writerow(list(header))

    def write_row(self, values: Iterable[object]) -> None:
        self._writer.writerow(list(values))
        self._file.flush()
        self.count += 1

    def __enter__(self) -> CsvStream:
        return self
