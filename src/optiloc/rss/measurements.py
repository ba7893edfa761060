"""RSS measurement files: one reading per LED and epoch, in any linear unit.

Two CSV forms, told apart by their header (blank lines and lines starting with ``#`` skipped):

**long**, a row per reading: ``t_s,id,rss`` and optionally ``sigma`` (the reading's standard
deviation), truth ``x_m,y_m,z_m`` and the receiver's normal ``nx,ny,nz`` (the same on every row
of an epoch)::

    t_s,id,rss,x_m,y_m,z_m
    0.0,L1,0.0812,1.0,2.0,0.85

**wide**, a row per epoch: ``t_s``, optionally ``x_m,y_m,z_m`` and ``nx,ny,nz``, then a column
``rss_<id>`` per LED (and optionally ``sigma_<id>``); an empty cell is an LED not measured::

    t_s,x_m,y_m,z_m,rss_L1,rss_L2,rss_L3
    0.0,1.0,2.0,0.85,0.0812,0.0433,

A reading of 0 is an LED measured dark (out of view, blocked): kept, and not used by the solvers.
A negative, NaN or infinite reading is refused, naming the file, line and column.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optiloc._files import csv_records, finite_number, write_text
from optiloc.errors import FileFormatError, InputError

__all__ = ["RssEpoch", "load_rss", "save_rss"]

FloatArray = NDArray[np.float64]
_TRUTH = ("x_m", "y_m", "z_m")
_NORMAL = ("nx", "ny", "nz")


@dataclass(frozen=True, init=False, eq=False)
class RssEpoch:
    """The readings of one receiver epoch.

    Parameters
    ----------
    ids : sequence of str
        LED ids, one per reading.
    rss : array_like, shape (n,)
        Readings [any linear unit], >= 0 (0: dark).
    sigma : float or array_like, shape (n,)
        Each reading's standard deviation [reading unit]; NaN where none is given (the model's noise
        is used).
    time_s : float
        Epoch time [s].
    normal : array_like, shape (3,), optional
        The receiver's normal in the room frame, if known (else level, or estimated); normalised.
    truth_m : array_like, shape (3,), optional
        The true position [m], if known.

    Raises
    ------
    InputError
        Ids and readings of different lengths, a repeated id, negative or non-finite readings,
        sigmas that are not positive, a zero normal.
    """

    ids: tuple[str, ...]
    rss: FloatArray
    sigma: FloatArray
    time_s: float
    normal: FloatArray | None
    truth_m: FloatArray | None

    def __init__(
        self,
        ids: Sequence[str],
        rss: ArrayLike,
        sigma: ArrayLike = math.nan,
        time_s: float = 0.0,
        normal: ArrayLike | None = None,
        truth_m: ArrayLike | None = None,
    ) -> None:
        readings = np.asarray(rss, dtype=np.float64).reshape(-1)
        sigmas = np.broadcast_to(np.asarray(sigma, dtype=np.float64), readings.shape).copy()
        if len(ids) != len(readings):
            raise InputError(f"RSS epoch: {len(ids)} ids for {len(readings)} readings")
        if len(set(ids)) != len(ids):
            raise InputError("RSS epoch: an LED id appears twice")
        if not np.all(np.isfinite(readings) & (readings >= 0.0)):
            raise InputError("RSS readings must be finite and >= 0")
        if np.any(~np.isnan(sigmas) & ~(np.isfinite(sigmas) & (sigmas > 0.0))):
            raise InputError("RSS sigmas must be finite and > 0 (or NaN: from the model)")
        unit = None
        if normal is not None:
            vector = np.asarray(normal, dtype=np.float64).reshape(3)
            largest = float(np.max(np.abs(vector)))
            if not (math.isfinite(largest) and largest > 0.0):
                raise InputError("RSS epoch: the receiver normal must be a finite, non-zero vector")
            vector = vector / largest  # scaled first: the norm of (1e308, 1e308, 1e308) overflows
            unit = vector / np.linalg.norm(vector)
        object.__setattr__(self, "ids", tuple(ids))
        object.__setattr__(self, "rss", readings)
        object.__setattr__(self, "sigma", sigmas)
        object.__setattr__(self, "time_s", float(time_s))
        object.__setattr__(self, "normal", unit)
        object.__setattr__(
            self, "truth_m", None if truth_m is None else np.asarray(truth_m, dtype=np.float64).reshape(3)
        )


def _optional_vector(
    path: Path, line: int, values: dict[str, str], names: tuple[str, ...], unit: str
) -> FloatArray | None:
    given = [values.get(name, "") != "" for name in names]
    if not any(given):
        return None
    if not all(given):
        missing = [name for name, present in zip(names, given, strict=True) if not present]
        raise FileFormatError(path, f"line {line}", f"{', '.join(missing)} missing: give all of {','.join(names)}")
    return np.array([finite_number(path, line, name, values[name], unit) for name in names])


def _reading(path: Path, line: int, name: str, text: str) -> float:
    value = finite_number(path, line, name, text)
    if value < 0.0:
        raise FileFormatError(path, f"line {line}", f"{name}: a reading must be >= 0 (0: dark), got {text}")
    return value


def _sigma(path: Path, line: int, name: str, text: str) -> float:
    if text == "":
        return math.nan
    value = finite_number(path, line, name, text)
    if value <= 0.0:
        raise FileFormatError(path, f"line {line}", f"{name}: a standard deviation must be > 0, got {text}")
    return value


def _check_columns(path: Path, line: int, header: Sequence[str], allowed: set[str]) -> None:
    unknown = [column for column in header if column not in allowed]
    if unknown:
        raise FileFormatError(path, f"line {line}", f"unknown column {unknown[0]!r}")
    repeated = [column for column in header if header.count(column) > 1]
    if repeated:
        raise FileFormatError(path, f"line {line}", f"column {repeated[0]!r} appears twice")
    for group in (_TRUTH, _NORMAL):
        present = [column in header for column in group]
        if any(present) and not all(present):
            raise FileFormatError(path, f"line {line}", f"give all of {','.join(group)} or none")


def load_rss(path: str | Path) -> list[RssEpoch]:
    """Read an RSS measurement file, long or wide (module notes).

    Returns
    -------
    list of RssEpoch
        In the order their ``t_s`` first appears.

    Raises
    ------
    FileFormatError
        Naming the file, line and column: unknown or missing columns, bad or negative numbers, an
        LED twice in an epoch, truth or normals that differ within an epoch.
    """
    file_path = Path(path)
    records = csv_records(file_path)
    first = next(records, None)
    if first is None:
        raise FileFormatError(file_path, "", "the file is empty; expected a header such as t_s,id,rss")
    line, header = first
    if "t_s" not in header:
        raise FileFormatError(file_path, f"line {line}", "expected a t_s column")
    base = {"t_s", *_TRUTH, *_NORMAL}
    if "id" in header or "rss" in header:
        if not {"id", "rss"} <= set(header):
            raise FileFormatError(file_path, f"line {line}", "the long form needs the columns t_s,id,rss")
        _check_columns(file_path, line, header, base | {"id", "rss", "sigma"})
        return _load_long(file_path, header, records)
    readings = [column[4:] for column in header if column.startswith("rss_") and len(column) > 4]
    if not readings:
        raise FileFormatError(
            file_path, f"line {line}", "expected t_s,id,rss (long) or t_s and rss_<id> columns (wide)"
        )
    _check_columns(file_path, line, header, base | {f"rss_{i}" for i in readings} | {f"sigma_{i}" for i in readings})
    return _load_wide(file_path, header, readings, records)


def _load_long(path: Path, header: Sequence[str], records: Iterable[tuple[int, list[str]]]) -> list[RssEpoch]:
    epochs: dict[float, dict[str, object]] = {}
    for line, fields in records:
        if len(fields) != len(header):
            raise FileFormatError(path, f"line {line}", f"expected {len(header)} values, got {len(fields)}")
        values = dict(zip(header, fields, strict=True))
        time_s = finite_number(path, line, "t_s", values["t_s"], " [s]")
        if values["id"] == "":
            raise FileFormatError(path, f"line {line}", "id: empty")
        epoch = epochs.setdefault(time_s, {"ids": [], "rss": [], "sigma": [], "line": line})
        ids: list[str] = epoch["ids"]  # type: ignore[assignment]
        if values["id"] in ids:
            raise FileFormatError(path, f"line {line}", f"LED {values['id']!r} appears twice at t = {time_s:g} s")
        ids.append(values["id"])
        epoch["rss"].append(_reading(path, line, "rss", values["rss"]))  # type: ignore[attr-defined]
        epoch["sigma"].append(_sigma(path, line, "sigma", values.get("sigma", "")))  # type: ignore[attr-defined]
        for key, names, unit in (("truth", _TRUTH, " [m]"), ("normal", _NORMAL, "")):
            vector = _optional_vector(path, line, values, names, unit)
            if key not in epoch:
                epoch[key] = vector
            elif not _same(epoch[key], vector):  # type: ignore[arg-type]
                raise FileFormatError(
                    path, f"line {line}", f"{','.join(names)} differ from line {epoch['line']} of the same epoch"
                )
    if not epochs:
        raise FileFormatError(path, "", "the file holds no readings")
    return [_epoch(path, time_s, epoch) for time_s, epoch in epochs.items()]


def _same(first: FloatArray | None, second: FloatArray | None) -> bool:
    if first is None or second is None:
        return first is second
    return bool(np.array_equal(first, second))


def _epoch(path: Path, time_s: float, epoch: dict[str, object]) -> RssEpoch:
    try:
        return RssEpoch(
            tuple(epoch["ids"]),  # type: ignore[arg-type]
            np.array(epoch["rss"]),
            np.array(epoch["sigma"]),
            time_s,
            epoch.get("normal"),  # type: ignore[arg-type]
            epoch.get("truth"),  # type: ignore[arg-type]
        )
    except InputError as error:
        raise FileFormatError(path, f"line {epoch['line']}", str(error)) from None


def _load_wide(
    path: Path, header: Sequence[str], leds: Sequence[str], records: Iterable[tuple[int, list[str]]]
) -> list[RssEpoch]:
    epochs: list[RssEpoch] = []
    times: set[float] = set()
    for line, fields in records:
        if len(fields) != len(header):
            raise FileFormatError(path, f"line {line}", f"expected {len(header)} values, got {len(fields)}")
        values = dict(zip(header, fields, strict=True))
        time_s = finite_number(path, line, "t_s", values["t_s"], " [s]")
        if time_s in times:
            raise FileFormatError(path, f"line {line}", f"t = {time_s:g} s appears twice (one row per epoch)")
        times.add(time_s)
        ids = [led for led in leds if values[f"rss_{led}"] != ""]
        epoch: dict[str, object] = {
            "ids": ids,
            "rss": [_reading(path, line, f"rss_{led}", values[f"rss_{led}"]) for led in ids],
            "sigma": [_sigma(path, line, f"sigma_{led}", values.get(f"sigma_{led}", "")) for led in ids],
            "line": line,
            "truth": _optional_vector(path, line, values, _TRUTH, " [m]"),
            "normal": _optional_vector(path, line, values, _NORMAL, ""),
        }
        epochs.append(_epoch(path, time_s, epoch))
    if not epochs:
        raise FileFormatError(path, "", "the file holds no epochs")
    return epochs


def save_rss(epochs: Sequence[RssEpoch], path: str | Path, form: Literal["long", "wide"] = "long") -> Path:
    """Write epochs as an RSS measurement file (module notes); truth and normals where every epoch has
    them, sigmas where any reading has one. Returns the path."""
    with_truth = all(e.truth_m is not None for e in epochs)
    with_normal = all(e.normal is not None for e in epochs)
    with_sigma = any(np.any(np.isfinite(e.sigma)) for e in epochs)
    extra = [*(_TRUTH if with_truth else ()), *(_NORMAL if with_normal else ())]

    def vectors(epoch: RssEpoch) -> list[str]:
        parts = [*(epoch.truth_m if with_truth else ()), *(epoch.normal if with_normal else ())]  # type: ignore[misc]
        return [repr(float(v)) for v in parts]

    def number(value: float) -> str:
        return "" if math.isnan(value) else repr(float(value))

    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    if form == "long":
        writer.writerow(["t_s", "id", "rss", *(["sigma"] if with_sigma else []), *extra])
        for epoch in epochs:
            for led, rss, sigma in zip(epoch.ids, epoch.rss, epoch.sigma, strict=True):
                sigma_part = [number(sigma)] if with_sigma else []
                writer.writerow([repr(epoch.time_s), led, repr(float(rss)), *sigma_part, *vectors(epoch)])
    elif form == "wide":
        leds = list(dict.fromkeys(led for epoch in epochs for led in epoch.ids))
        sigma_columns = [f"sigma_{led}" for led in leds] if with_sigma else []
        writer.writerow(["t_s", *extra, *(f"rss_{led}" for led in leds), *sigma_columns])
        for epoch in epochs:
            row = dict(zip(epoch.ids, zip(epoch.rss, epoch.sigma, strict=True), strict=True))
            readings = [number(row[led][0]) if led in row else "" for led in leds]
            sigmas = [number(row[led][1]) if led in row else "" for led in leds] if with_sigma else []
            writer.writerow([repr(epoch.time_s), *vectors(epoch), *readings, *sigmas])
    else:
        raise InputError(f"RSS file form must be long or wide, got {form!r}")
    return write_text(Path(path), buffer.getvalue())
