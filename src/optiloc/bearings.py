"""``Bearings``: what a receiver measured in one epoch, the one interface between measuring and solving.

A bearing is the unit direction from the receiver to an identified beacon, in the receiver body frame
(+z the optical axis), with its angular standard deviation. Bearing files are CSV, one row per beacon
and epoch::

    t_s,id,ux,uy,uz[,sigma_deg]            or            t_s,id,azimuth_deg,polar_deg[,sigma_deg]

Rows with the same ``t_s`` form one epoch, in the order they first appear.
"""

from __future__ import annotations

import csv
import io
import math
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optiloc._files import csv_records, finite_number, read_text, write_text
from optiloc.errors import FileFormatError, InputError
from optiloc.geometry import direction_from_azimuth_polar

__all__ = ["DEFAULT_SIGMA_RAD", "Bearings", "load_bearings", "save_bearings"]

DEFAULT_SIGMA_RAD = math.radians(1.0)
"""Angular standard deviation assumed when none is given: paper 001's receiver, 1 deg [rad]."""

_VECTOR_COLUMNS = ("t_s", "id", "ux", "uy", "uz")
_ANGLE_COLUMNS = ("t_s", "id", "azimuth_deg", "polar_deg")


@dataclass(frozen=True, init=False, eq=False, repr=False)
class Bearings:
    """Unit directions to identified beacons in the receiver body frame, for one epoch.

    Parameters
    ----------
    ids : sequence of str
        Beacon ids, unique.
    directions : array_like, shape (n, 3)
        Directions in the body frame; normalised here (any non-zero length is accepted).
    sigma_rad : float or array_like, shape (n,)
        Angular standard deviation of each bearing [rad]; default 1 deg.
    time_s : float
        Epoch time [s].

    Raises
    ------
    InputError
        Duplicate ids, a count mismatch, NaN or zero directions, non-positive sigma.
    """

    ids: tuple[str, ...]
    directions: NDArray[np.float64]
    sigma_rad: NDArray[np.float64]
    time_s: float

    def __init__(
        self,
        ids: Iterable[str],
        directions: ArrayLike,
        sigma_rad: float | ArrayLike = DEFAULT_SIGMA_RAD,
        time_s: float = 0.0,
    ) -> None:
        id_tuple = tuple(str(beacon_id) for beacon_id in ids)
        vectors = np.array(directions, dtype=np.float64).reshape(-1, 3) if len(id_tuple) else np.empty((0, 3))
        if vectors.shape != (len(id_tuple), 3):
            raise InputError(f"bearings: {len(id_tuple)} ids but directions of shape {vectors.shape}")
        duplicates = sorted(beacon_id for beacon_id, count in Counter(id_tuple).items() if count > 1)
        if duplicates:
            raise InputError(f"bearings: duplicate beacon ids {', '.join(duplicates)}")
        bad = ~np.isfinite(vectors).all(axis=1)
        if bad.any():
            raise InputError(f"bearings: NaN or infinite direction for {', '.join(np.asarray(id_tuple)[bad].tolist())}")
        norms = np.linalg.norm(vectors, axis=1)
        if np.any(norms == 0.0):
            raise InputError(
                f"bearings: zero-length direction for {', '.join(np.asarray(id_tuple)[norms == 0].tolist())}"
            )
        sigma = np.broadcast_to(np.asarray(sigma_rad, dtype=np.float64), (len(id_tuple),)).copy()
        if not np.all(np.isfinite(sigma) & (sigma > 0.0)):
            raise InputError(f"bearings: angular sigma must be positive [rad], got {sigma}")
        if not math.isfinite(time_s):
            raise InputError(f"bearings: time must be finite [s], got {time_s!r}")
        unit = vectors / norms[:, None]
        unit.setflags(write=False)
        sigma.setflags(write=False)
        object.__setattr__(self, "ids", id_tuple)
        object.__setattr__(self, "directions", unit)
        object.__setattr__(self, "sigma_rad", sigma)
        object.__setattr__(self, "time_s", float(time_s))

    def __len__(self) -> int:
        return len(self.ids)

    def __repr__(self) -> str:
        return f"Bearings(t = {self.time_s:g} s, {len(self)} beacons: {', '.join(self.ids)})"

    def subset(self, keep: Sequence[int] | NDArray[np.intp] | NDArray[np.bool_]) -> Bearings:
        """The bearings at the given indices (or boolean mask), in that order."""
        index = np.arange(len(self))[np.asarray(keep)]
        return Bearings([self.ids[k] for k in index], self.directions[index], self.sigma_rad[index], self.time_s)


def load_bearings(path: str | Path, sigma_rad: float | None = None) -> list[Bearings]:
    """Read a bearing CSV file (module notes) into one :class:`Bearings` per epoch.

    ``sigma_rad`` overrides the file's ``sigma_deg`` column; without either, 1 deg.

    Raises
    ------
    FileFormatError
        Naming the file and line: missing file, wrong columns, bad numbers, a duplicate id in an
        epoch, a zero or NaN direction.
    """
    file_path = Path(path)
    text = read_text(file_path)
    header: tuple[str, ...] | None = None
    epochs: dict[float, list[tuple[int, str, NDArray[np.float64], float]]] = {}
    for line, fields in csv_records(text):
        if header is None:
            header = tuple(fields)
            base = header[:-1] if header and header[-1] == "sigma_deg" else header
            if base not in (_VECTOR_COLUMNS, _ANGLE_COLUMNS):
                raise FileFormatError(
                    file_path,
                    f"line {line}",
                    f"expected the columns {','.join(_VECTOR_COLUMNS)} or {','.join(_ANGLE_COLUMNS)} "
                    f"(optionally ,sigma_deg), got {','.join(header)}",
                )
            continue
        if len(fields) != len(header):
            raise FileFormatError(file_path, f"line {line}", f"expected {len(header)} values, got {len(fields)}")
        values = dict(zip(header, fields, strict=True))
        time_s = finite_number(file_path, line, "t_s", values["t_s"])
        if "ux" in values:
            direction = np.array([finite_number(file_path, line, k, values[k]) for k in ("ux", "uy", "uz")])
            if not np.any(direction):
                raise FileFormatError(file_path, f"line {line}", "the direction (ux, uy, uz) is zero")
        else:
            azimuth = math.radians(finite_number(file_path, line, "azimuth_deg", values["azimuth_deg"]))
            polar = math.radians(finite_number(file_path, line, "polar_deg", values["polar_deg"]))
            direction = direction_from_azimuth_polar(azimuth, polar)
        sigma = sigma_rad
        if sigma is None:
            sigma = (
                math.radians(finite_number(file_path, line, "sigma_deg", values["sigma_deg"]))
                if "sigma_deg" in values
                else DEFAULT_SIGMA_RAD
            )
        if sigma <= 0.0:
            raise FileFormatError(file_path, f"line {line}", f"sigma must be positive, got {sigma!r} rad")
        rows = epochs.setdefault(time_s, [])
        if any(row[1] == values["id"] for row in rows):
            raise FileFormatError(file_path, f"line {line}", f"id {values['id']!r} appears twice at t = {time_s:g} s")
        rows.append((line, values["id"], direction, sigma))
    if header is None:
        raise FileFormatError(file_path, "", "the file is empty; expected a header such as t_s,id,ux,uy,uz")
    if not epochs:
        raise FileFormatError(file_path, "", "the file holds no bearings")
    return [
        Bearings([row[1] for row in rows], [row[2] for row in rows], [row[3] for row in rows], time_s)
        for time_s, rows in epochs.items()
    ]


def save_bearings(epochs: Iterable[Bearings], path: str | Path) -> Path:
    """Write bearings as CSV ``t_s,id,ux,uy,uz,sigma_deg``; returns the path.

    Times round-trip exactly; directions and sigma to the last bit (they are normalised, and sigma is
    converted to degrees and back).
    """
    file_path = Path(path)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow((*_VECTOR_COLUMNS, "sigma_deg"))
    for bearings in epochs:
        for beacon_id, direction, sigma in zip(bearings.ids, bearings.directions, bearings.sigma_rad, strict=True):
            writer.writerow(
                [repr(bearings.time_s), beacon_id, *map(repr, direction.tolist()), repr(math.degrees(sigma))]
            )
    return write_text(file_path, buffer.getvalue())
