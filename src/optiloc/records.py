"""The record files of the pipeline: fixes, ground truth and bearings, each with its reader and writer.

Every file is CSV with a header row. Readers raise :class:`optiloc.errors.FileFormatError` naming the
file, the line or column, and what was expected; writers of streams (:class:`FixesWriter`,
:class:`TruthWriter`) flush every row, so the rows written survive whatever happens later.

*Fixes* (``optiloc locate -o``), a row per window (:data:`FIX_COLUMNS`)::

    t_s,window_start_s,window_end_s,status,method,x_m,y_m,z_m,sigma_x_m,sigma_y_m,sigma_z_m,dop,
    residual_deg,qx,qy,qz,qw,spots,identified,unidentified,identified_ids,used_ids,rejected_ids,
    unknown_ids,note

(numbers to 9 significant digits, an empty cell for NaN; the orientation a scalar-last quaternion;
id lists separated by spaces).

*Ground truth* (``optiloc render --truth``), a row per frame::

    frame,t_s,x_m,y_m,z_m,qx,qy,qz,qw,segment,moving,B1_u_px,B1_v_px,B1_visible,B1_signal_e,...

(pose body-to-global as a scalar-last quaternion; per beacon its true pixel centroid where drawn,
whether its whole spot is in view (:attr:`optiloc.render.FrameTruth.visible`) and its mean spot
electrons).

*Bearings* (``optiloc solve --bearings``), a row per beacon and epoch::

    t_s,id,ux,uy,uz[,sigma_deg]            or            t_s,id,azimuth_deg,polar_deg[,sigma_deg]

(directions in the receiver body frame; rows with the same ``t_s`` form one epoch, in the order they
first appear).

This module imports neither the renderer nor the runner: scoring a real recording's fixes needs
neither.
"""

from __future__ import annotations

import csv
import io
import math
from array import array
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from optiloc._files import CsvStream, csv_records, csv_stream, finite_number, write_text
from optiloc._validate import SMALLEST_SIGMA_RAD
from optiloc.bearings import DEFAULT_SIGMA_RAD, Bearings
from optiloc.errors import FileFormatError
from optiloc.geometry import direction_from_azimuth_polar

if TYPE_CHECKING:  # for annotations only: importing them would load the runner and the renderer
    from optiloc.locate import Located
    from optiloc.render import FrameTruth

__all__ = [
    "FIX_COLUMNS",
    "Fixes",
    "FixesWriter",
    "Truth",
    "TruthWriter",
    "fix_row",
    "load_bearings",
    "load_fixes",
    "load_truth",
    "save_bearings",
]

FloatArray = NDArray[np.float64]

FIX_COLUMNS = (
    "t_s", "window_start_s", "window_end_s", "status", "method",
    "x_m", "y_m", "z_m", "sigma_x_m", "sigma_y_m", "sigma_z_m", "dop", "residual_deg", "protection_m",
    "qx", "qy", "qz", "qw", "spots", "identified", "unidentified",
    "identified_ids", "used_ids", "rejected_ids", "unknown_ids", "note",
)  # fmt: skip
"""Columns of a fixes CSV, in order."""
_FIX_TEXT_COLUMNS = frozenset(("status", "method", "identified_ids", "used_ids", "rejected_ids", "unknown_ids", "note"))
_FIX_REQUIRED_COLUMNS = ("t_s", "status", "x_m", "y_m", "z_m")
"""What a fixes CSV cannot do without; the other columns, when missing, read as NaN or empty."""

_TRUTH_POSE_COLUMNS = ("frame", "t_s", "x_m", "y_m", "z_m", "qx", "qy", "qz", "qw", "segment", "moving")
_TRUTH_BEACON_COLUMNS = ("u_px", "v_px", "visible", "signal_e")

_BEARING_VECTOR_COLUMNS = ("t_s", "id", "ux", "uy", "uz")
_BEARING_ANGLE_COLUMNS = ("t_s", "id", "azimuth_deg", "polar_deg")


def fix_row(located: Located) -> dict[str, Any]:
    """A window's fix as a flat record, keyed by :data:`FIX_COLUMNS` in order.

    Parameters
    ----------
    located : Located
        One window's answer of :func:`optiloc.locate.locate_video` (or of ``locate_image``).

    Returns
    -------
    dict
        Times [s], position and per-axis standard deviations [m] (NaN without a position), DOP
        [m/rad], RMS residual [deg], protection level [m] (``inf``: a blunder could go unseen), the
        orientation quaternion (NaN without one), counts, and the
        id lists joined by spaces.
    """
    fix = located.fix
    # clipped at zero: a covariance from an ill-conditioned inverse may have a tiny negative diagonal
    sigma = np.sqrt(np.clip(np.diag(fix.covariance_m2), 0.0, None))
    quat = fix.orientation.as_quat() if fix.orientation is not None else np.full(4, math.nan)
    values = (
        fix.time_s, located.window_start_s, located.window_end_s, fix.status.value, fix.method,
        fix.position_m[0], fix.position_m[1], fix.position_m[2], sigma[0], sigma[1], sigma[2], fix.dop,
        math.degrees(fix.residual_rms_rad), fix.protection_level_m,
        quat[0], quat[1], quat[2], quat[3], located.spots, len(located.identified), located.unidentified,
        " ".join(located.identified), " ".join(fix.used_ids), " ".join(fix.rejected_ids),
        " ".join(fix.unknown_ids), located.note,
    )  # fmt: skip
    return dict(zip(FIX_COLUMNS, values, strict=True))


def _cell(value: Any) -> str:
    """A fixes CSV cell: floats to 9 significant digits (a part in 10^9, far finer than any fix's error),
    NaN as an empty cell, infinity as ``inf``; anything else as its text."""
    if isinstance(value, float | np.floating):
        if math.isnan(value):
            return ""
        return f"{float(value):.9g}"  # 'inf' for an unbounded protection level: float() reads it back
    return str(value)


class FixesWriter(CsvStream):
    """The fixes CSV (:data:`FIX_COLUMNS`), a row per window, flushed as it goes: whatever happens
    later, the fixes written so far are on disk.

    Parameters
    ----------
    path : str or Path
        The CSV file to write (its folder is created).

    Raises
    ------
    OutputError
        The path is a folder or cannot be written.
    """

    def __init__(self, path: str | Path) -> None:
        super().__init__(path, FIX_COLUMNS)

    def write(self, located: Located) -> None:
        """Append one window's row (:func:`fix_row`)."""
        self.write_row(_cell(value) for value in fix_row(located).values())

    def __enter__(self) -> FixesWriter:
        return self


@dataclass(frozen=True)
class Fixes:
    """A fixes CSV read back: one entry per window ``k``.

    Attributes
    ----------
    times_s, window_start_s, window_end_s : ndarray, shape (k,)
        Each fix's time (the window's centre) and its window's first and last frame times [s].
    status, method : tuple of str
        Each fix's :class:`optiloc.solve.FixStatus` value and solver name.
    positions_m, sigma_m : ndarray, shape (k, 3)
        Positions and their per-axis standard deviations [m]; NaN where the fix has none.
    dop : ndarray, shape (k,)
        Dilution of precision [m/rad].
    protection_m : ndarray, shape (k,)
        Protection levels [m] (``inf`` unbounded, NaN not stated).
    identified_ids, used_ids : tuple of tuple of str
        Per window, the beacons the decoder named and those the fix rests on.
    """

    times_s: FloatArray
    window_start_s: FloatArray
    window_end_s: FloatArray
    status: tuple[str, ...]
    method: tuple[str, ...]
    positions_m: FloatArray
    sigma_m: FloatArray
    dop: FloatArray
    protection_m: FloatArray
    identified_ids: tuple[tuple[str, ...], ...]
    used_ids: tuple[tuple[str, ...], ...]

    def __len__(self) -> int:
        return len(self.times_s)


def load_fixes(path: str | Path) -> Fixes:
    """Read a fixes CSV written by ``optiloc locate`` (:class:`FixesWriter`).

    Parameters
    ----------
    path : str or Path
        The CSV file.

    Returns
    -------
    Fixes
        Empty cells and missing optional columns read as NaN (numbers) or ``""`` (text).

    Raises
    ------
    FileFormatError
        A missing file, missing columns (line 1), a value that is not a number (its line and column),
        no rows.
    """
    file_path = Path(path)
    records = csv_stream(file_path)
    header = next((record for _, record in records if record), [])
    missing = [c for c in _FIX_REQUIRED_COLUMNS if c not in header]
    if missing:
        raise FileFormatError(file_path, "line 1", f"missing column(s) {', '.join(missing)}; expected a fixes CSV")
    columns: dict[str, list[Any]] = {name: [] for name in FIX_COLUMNS}
    for line, record in records:
        if not record:
            continue  # a blank line
        row = dict(zip(header, record, strict=False))  # a missing column or a short row reads as empty
        for name in FIX_COLUMNS:
            value = row.get(name, "")
            if name in _FIX_TEXT_COLUMNS:
                columns[name].append(value)
                continue
            try:
                columns[name].append(float(value) if value != "" else math.nan)
            except ValueError:
                raise FileFormatError(file_path, f"line {line}", f"{name}: expected a number, got {value!r}") from None
    if not columns["t_s"]:
        raise FileFormatError(file_path, "", "no fixes; expected a header and a row per window")
    number = {name: np.array(columns[name], dtype=np.float64) for name in FIX_COLUMNS if name not in _FIX_TEXT_COLUMNS}
    return Fixes(
        times_s=number["t_s"],
        window_start_s=number["window_start_s"],
        window_end_s=number["window_end_s"],
        status=tuple(columns["status"]),
        method=tuple(columns["method"]),
        positions_m=np.column_stack([number["x_m"], number["y_m"], number["z_m"]]),
        sigma_m=np.column_stack([number["sigma_x_m"], number["sigma_y_m"], number["sigma_z_m"]]),
        dop=number["dop"],
        protection_m=number["protection_m"],
        identified_ids=tuple(tuple(v.split()) for v in columns["identified_ids"]),
        used_ids=tuple(tuple(v.split()) for v in columns["used_ids"]),
    )


class TruthWriter(CsvStream):
    """The ground-truth CSV (module notes), a row per frame, written as frames are rendered.

    Parameters
    ----------
    path : str or Path
        The CSV file to write (its folder is created).
    beacon_ids : tuple of str
        The scene's beacons, in the order of :attr:`optiloc.render.FrameTruth.pixels_px`.

    Raises
    ------
    OutputError
        The path is a folder or cannot be written.
    """

    def __init__(self, path: str | Path, beacon_ids: tuple[str, ...]) -> None:
        super().__init__(path, [*_TRUTH_POSE_COLUMNS, *(f"{b}_{c}" for b in beacon_ids for c in _TRUTH_BEACON_COLUMNS)])

    def write(self, truth: FrameTruth) -> None:
        """Append one frame's row."""
        quat = truth.rotation.as_quat()
        # fixed decimals: nanoseconds and nanometres, a quaternion to 1e-12 (about 1e-12 rad),
        # micro-pixels and milli-electrons, all far finer than anything the truth is compared with
        row: list[object] = [truth.index, f"{truth.time_s:.9f}", *(f"{v:.9f}" for v in truth.position_m)]
        row += [f"{v:.12f}" for v in quat] + [truth.segment, int(truth.moving)]
        for (u, v), seen, drawn, signal in zip(
            truth.pixels_px, truth.visible, truth.drawn, truth.signal_e, strict=True
        ):
            row += [f"{u:.6f}" if drawn else "", f"{v:.6f}" if drawn else "", int(seen), f"{signal:.3f}"]
        self.write_row(row)

    def __enter__(self) -> TruthWriter:
        return self


@dataclass(frozen=True)
class Truth:
    """A ground-truth file read back: per frame ``T`` and beacon ``n``.

    Attributes
    ----------
    ids : tuple of str
        The beacons, ``n`` of them.
    frames : ndarray of int, shape (T,)
        Frame indices.
    times_s : ndarray, shape (T,)
        Frame times [s].
    positions_m : ndarray, shape (T, 3)
        Receiver positions in the global frame [m].
    rotations : Rotation
        ``T`` receiver orientations, body to global.
    segment : ndarray of int, shape (T,)
        The trajectory segment of each frame.
    moving : ndarray of bool, shape (T,)
        The receiver moves during the frame's segment.
    pixels_px : ndarray, shape (T, n, 2)
        True spot centroids ``u, v`` [px]; NaN where not drawn.
    visible : ndarray of bool, shape (T, n)
        The whole spot is in view.
    signal_e : ndarray, shape (T, n)
        Electrons in each spot at the mean modulation level [e-].
    """

    ids: tuple[str, ...]
    frames: NDArray[np.int64]
    times_s: FloatArray
    positions_m: FloatArray
    rotations: Rotation
    segment: NDArray[np.int64]
    moving: NDArray[np.bool_]
    pixels_px: FloatArray
    visible: NDArray[np.bool_]
    signal_e: FloatArray

    def position_at(self, times_s: FloatArray) -> FloatArray:
        """Receiver positions ``(..., 3)`` [m] at ``times_s`` [s], interpolated linearly between frames."""
        # np.interp holds the first and last positions outside the frames' time span
        return np.stack([np.interp(times_s, self.times_s, self.positions_m[:, k]) for k in range(3)], axis=-1)


def load_truth(path: str | Path) -> Truth:
    """Read a ground-truth CSV written by :class:`TruthWriter`.

    Parameters
    ----------
    path : str or Path
        The CSV file.

    Raises
    ------
    FileFormatError
        A missing file, no rows, wrong columns (line 1), a row of the wrong length or a value that is
        not a number (its line and column).
    """
    file_path = Path(path)
    records = csv_stream(file_path)
    header = next((record for _, record in records), None)
    if header is None:
        raise FileFormatError(file_path, "", "no frames; expected a header and a row per frame")
    per_beacon = len(_TRUTH_BEACON_COLUMNS)
    pose = len(_TRUTH_POSE_COLUMNS)
    # after the pose, whole groups of four columns: one group per beacon
    if tuple(header[:pose]) != _TRUTH_POSE_COLUMNS or (len(header) - pose) % per_beacon:
        raise FileFormatError(
            file_path, "line 1", f"expected the columns {','.join(_TRUTH_POSE_COLUMNS)},<id>_u_px,..."
        )
    ids = tuple(name.removesuffix("_u_px") for name in header[pose::per_beacon])  # each group's first column
    values = array("d")
    for line, row in records:
        if len(row) != len(header):
            raise FileFormatError(file_path, f"line {line}", f"expected {len(header)} values, got {len(row)}")
        for name, value in zip(header, row, strict=True):
            try:
                values.append(float(value) if value != "" else math.nan)  # empty: a spot not drawn
            except ValueError:
                raise FileFormatError(file_path, f"line {line}", f"{name}: expected a number, got {value!r}") from None
    if not values:
        raise FileFormatError(file_path, "", "no frames; expected a header and a row per frame")
    table = np.frombuffer(values, dtype=np.float64).reshape(-1, len(header))
    beacons = table[:, pose:].reshape(len(table), len(ids), per_beacon)
    return Truth(
        ids=ids,
        frames=table[:, 0].astype(np.int64),
        times_s=table[:, 1],
        positions_m=table[:, 2:5],
        rotations=Rotation.from_quat(table[:, 5:9]),  # scipy's order is scalar-last, as written
        segment=table[:, 9].astype(np.int64),
        moving=table[:, 10] > 0,
        pixels_px=beacons[..., :2],
        visible=beacons[..., 2] > 0,
        signal_e=beacons[..., 3],
    )


def load_bearings(path: str | Path, sigma_rad: float | None = None) -> list[Bearings]:
    """Read a bearings CSV (module notes) into one :class:`optiloc.bearings.Bearings` per epoch.

    Parameters
    ----------
    path : str or Path
        The CSV file; blank lines and lines starting with ``#`` are skipped.
    sigma_rad : float, optional
        Angular standard deviation of every bearing [rad], overriding the file's ``sigma_deg`` column;
        without either, 1 deg.

    Returns
    -------
    list of Bearings
        The epochs in the order their ``t_s`` first appears.

    Raises
    ------
    FileFormatError
        Naming the file and line: missing file, wrong columns, bad numbers, a duplicate id in an
        epoch, a zero or NaN direction.
    """
    file_path = Path(path)
    header: tuple[str, ...] | None = None
    # a dict keeps insertion order: the epochs come out in the order of their first row; each holds
    # its rows' indices into flat arrays (a few dozen bytes a row: a long file's text is not kept)
    epochs: dict[float, list[int]] = {}
    names: dict[str, str] = {}  # one string per id, however many rows name it
    row_ids: list[str] = []
    directions, sigmas = array("d"), array("d")
    for line, fields in csv_records(file_path):
        if header is None:
            header = tuple(fields)
            base = header[:-1] if header and header[-1] == "sigma_deg" else header
            if base not in (_BEARING_VECTOR_COLUMNS, _BEARING_ANGLE_COLUMNS):
                raise FileFormatError(
                    file_path,
                    f"line {line}",
                    f"expected the columns {','.join(_BEARING_VECTOR_COLUMNS)} or {','.join(_BEARING_ANGLE_COLUMNS)} "
                    f"(optionally ,sigma_deg), got {','.join(header)}",
                )
            continue
        if len(fields) != len(header):
            raise FileFormatError(file_path, f"line {line}", f"expected {len(header)} values, got {len(fields)}")
        values = dict(zip(header, fields, strict=True))
        time_s = finite_number(file_path, line, "t_s", values["t_s"])
        if "ux" in values:
            direction = [finite_number(file_path, line, k, values[k]) for k in ("ux", "uy", "uz")]
            if not any(direction):
                raise FileFormatError(file_path, f"line {line}", "the direction (ux, uy, uz) is zero")
        else:
            azimuth = math.radians(finite_number(file_path, line, "azimuth_deg", values["azimuth_deg"]))
            polar = math.radians(finite_number(file_path, line, "polar_deg", values["polar_deg"]))
            direction = direction_from_azimuth_polar(azimuth, polar).tolist()
        sigma = sigma_rad
        if sigma is None:
            sigma = (
                math.radians(finite_number(file_path, line, "sigma_deg", values["sigma_deg"]))
                if "sigma_deg" in values
                else DEFAULT_SIGMA_RAD
            )
        if not SMALLEST_SIGMA_RAD <= sigma <= math.pi:
            raise FileFormatError(
                file_path, f"line {line}", f"sigma must be in [{SMALLEST_SIGMA_RAD:g}, pi] rad, got {sigma!r} rad"
            )
        rows = epochs.setdefault(time_s, [])
        beacon_id = names.setdefault(values["id"], values["id"])
        if any(row_ids[row] == beacon_id for row in rows):
            raise FileFormatError(file_path, f"line {line}", f"id {beacon_id!r} appears twice at t = {time_s:g} s")
        rows.append(len(row_ids))
        row_ids.append(beacon_id)
        directions.extend(direction)
        sigmas.append(sigma)
    if header is None:
        raise FileFormatError(file_path, "", "the file is empty; expected a header such as t_s,id,ux,uy,uz")
    if not epochs:
        raise FileFormatError(file_path, "", "the file holds no bearings")
    vectors = np.frombuffer(directions, dtype=np.float64).reshape(-1, 3)
    spreads = np.frombuffer(sigmas, dtype=np.float64)
    return [
        Bearings([row_ids[row] for row in rows], vectors[rows], spreads[rows], time_s)
        for time_s, rows in epochs.items()
    ]


def save_bearings(epochs: Iterable[Bearings], path: str | Path) -> Path:
    """Write bearings as CSV ``t_s,id,ux,uy,uz,sigma_deg``.

    Parameters
    ----------
    epochs : iterable of Bearings
        Written in order, a row per beacon.
    path : str or Path
        The CSV file (its folder is created).

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    OutputError
        The path is a folder or cannot be written.

    Notes
    -----
    Times round-trip exactly; directions and sigma to the last bit (they are normalised, and sigma is
    converted to degrees and back).
    """
    file_path = Path(path)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")  # csv's default line end is \r\n
    writer.writerow((*_BEARING_VECTOR_COLUMNS, "sigma_deg"))
    for bearings in epochs:
        for beacon_id, direction, sigma in zip(bearings.ids, bearings.directions, bearings.sigma_rad, strict=True):
            # repr: the shortest text that reads back as the same float64
            writer.writerow(
                [repr(bearings.time_s), beacon_id, *map(repr, direction.tolist()), repr(math.degrees(sigma))]
            )
    return write_text(file_path, buffer.getvalue())
