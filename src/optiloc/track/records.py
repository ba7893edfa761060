"""The track file: the tracker's state at every frame, written as it comes and read back for scoring.

Three forms (``optiloc track -o FILE --format``):

* ``csv`` (:data:`TRACK_COLUMNS`): time, status, position [m], orientation (scalar-last quaternion,
  body to global), velocity [m/s], each position's and rotation's standard deviation, the 6x6 pose
  covariance row-major (``c00`` ... ``c55``, order ``x, y, z, rx, ry, rz``, global frame, ROS's),
  the beacons used and rejected (space-separated); empty cells where a ``waiting`` frame has no pose;
* ``json``: one object per line with the same fields (``covariance`` a list of 36, ``velocity_covariance``
  of 9);
* ``ros``: one object per line with the fields of ROS 2 ``geometry_msgs/msg/PoseWithCovarianceStamped``
  (``header.stamp.sec``/``nanosec``, ``header.frame_id``, ``pose.pose.position``/``orientation``,
  ``pose.covariance`` row-major 6x6), for frames with a pose only (ROS has no "no pose").
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from optiloc._files import CsvStream, LineStream, csv_stream
from optiloc.errors import FileFormatError, InputError
from optiloc.track.state import TrackState

__all__ = ["TRACK_COLUMNS", "TRACK_FORMATS", "Track", "TrackWriter", "load_track", "ros_message", "track_row"]

FloatArray = NDArray[np.float64]
_COVARIANCE_COLUMNS = tuple(f"c{i}{j}" for i in range(6) for j in range(6))
TRACK_COLUMNS = (
    "t_s", "status", "x_m", "y_m", "z_m", "qx", "qy", "qz", "qw", "vx_m_s", "vy_m_s", "vz_m_s",
    "sigma_x_m", "sigma_y_m", "sigma_z_m", "sigma_rx_deg", "sigma_ry_deg", "sigma_rz_deg",
    *_COVARIANCE_COLUMNS, "used_ids", "rejected_ids", "latency_ms",
)  # fmt: skip
"""Columns of a track CSV, in order (``latency_ms``, the causal filter's time for the frame, may be
missing: files of earlier versions)."""
_OPTIONAL = frozenset(("latency_ms",))
TRACK_FORMATS = ("csv", "json", "ros")
_TEXT = frozenset(("status", "used_ids", "rejected_ids"))


def track_row(state: TrackState) -> dict[str, Any]:
    """A state as a flat record keyed by :data:`TRACK_COLUMNS` (NaN where a waiting frame has no pose)."""
    quat = state.rotation.as_quat() if state.rotation is not None else np.full(4, math.nan)
    sigma = np.sqrt(np.clip(np.diag(state.covariance)[:6], 0.0, None))
    values = [
        state.time_s, state.status.value, *state.position_m.tolist(), *quat.tolist(), *state.velocity_m_s.tolist(),
        *sigma[:3].tolist(), *np.degrees(sigma[3:]).tolist(), *state.covariance[:6, :6].reshape(-1).tolist(),
        " ".join(state.used_ids), " ".join(state.rejected_ids), 1e3 * state.latency_s,
    ]  # fmt: skip
    return dict(zip(TRACK_COLUMNS, values, strict=True))


def _json_record(state: TrackState) -> dict[str, Any]:
    row = track_row(state)
    pose = state.has_pose

    def numbers(values: Any) -> list[float] | None:
        return [float(v) for v in np.asarray(values).reshape(-1)] if pose else None

    return {
        "t_s": state.time_s, "status": row["status"], "position_m": numbers(state.position_m),
        "quaternion_xyzw": numbers(state.rotation.as_quat()) if state.rotation is not None else None,
        "velocity_m_s": numbers(state.velocity_m_s), "covariance": numbers(state.covariance[:6, :6]),
        "velocity_covariance": numbers(state.covariance[6:, 6:]), "used_ids": list(state.used_ids),
        "rejected_ids": list(state.rejected_ids),
        "latency_ms": None if math.isnan(row["latency_ms"]) else row["latency_ms"],
    }  # fmt: skip


def ros_message(state: TrackState, frame_id: str = "map") -> dict[str, Any]:
    """A state with a pose as the fields of ROS 2 ``geometry_msgs/msg/PoseWithCovarianceStamped``."""
    if state.rotation is None:
        raise InputError(f"frame at {state.time_s:g} s has no pose (status {state.status.value})")
    seconds, nanoseconds = divmod(round(state.time_s * 1e9), 1_000_000_000)  # never a nanosec of 1e9
    x, y, z = (float(v) for v in state.position_m)
    qx, qy, qz, qw = (float(v) for v in state.rotation.as_quat())
    return {
        "header": {"stamp": {"sec": seconds, "nanosec": nanoseconds}, "frame_id": frame_id},
        "pose": {
            "pose": {"position": {"x": x, "y": y, "z": z}, "orientation": {"x": qx, "y": qy, "z": qz, "w": qw}},
            "covariance": [float(v) for v in state.covariance[:6, :6].reshape(-1)],
        },
    }


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return "" if math.isnan(value) else f"{value:.9g}"
    return str(value)


class TrackWriter:
    """A track file in one of :data:`TRACK_FORMATS`, a state at a time, flushed as it goes; ``-`` is
    standard output.

    Raises
    ------
    InputError
        An unknown format.
    OutputError
        The path is a folder or cannot be written.
    """

    def __init__(self, path: str | Path, form: str = "csv", frame_id: str = "map") -> None:
        if form not in TRACK_FORMATS:
            raise InputError(f"--format: expected one of {', '.join(TRACK_FORMATS)}, got {form!r}")
        self.form, self.frame_id = form, frame_id
        self._stream = CsvStream(path, TRACK_COLUMNS) if form == "csv" else LineStream(path, "JSON lines")

    def write(self, state: TrackState) -> None:
        if isinstance(self._stream, CsvStream):
            self._stream.write_row(_cell(v) for v in track_row(state).values())
        elif self.form == "json" or state.has_pose:  # ROS has no message for a frame with no pose
            record = ros_message(state, self.frame_id) if self.form == "ros" else _json_record(state)
            self._stream.write_line(json.dumps(record))

    @property
    def count(self) -> int:
        """Rows or lines written."""
        return self._stream.count

    def close(self) -> None:
        self._stream.close()

    def __enter__(self) -> TrackWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass(frozen=True)
class Track:
    """A track CSV read back: per frame ``k``.

    Attributes
    ----------
    times_s : ndarray, shape (k,)
    status : tuple of str
    positions_m, velocities_m_s : ndarray, shape (k, 3)
        NaN where a frame has no pose.
    quaternions : ndarray, shape (k, 4)
        Scalar-last, body to global; NaN without a pose.
    covariance : ndarray, shape (k, 6, 6)
        Of ``x, y, z, rx, ry, rz`` (global frame).
    used_ids, rejected_ids : tuple of tuple of str
    latencies_s : ndarray, shape (k,)
        The causal filter's time per frame [s]; NaN where not recorded.
    """

    times_s: FloatArray
    status: tuple[str, ...]
    positions_m: FloatArray
    quaternions: FloatArray
    velocities_m_s: FloatArray
    covariance: FloatArray
    used_ids: tuple[tuple[str, ...], ...]
    rejected_ids: tuple[tuple[str, ...], ...]
    latencies_s: FloatArray

    def __len__(self) -> int:
        return len(self.times_s)

    @property
    def has_pose(self) -> NDArray[np.bool_]:
        return np.asarray(np.isfinite(self.positions_m).all(axis=1) & np.isfinite(self.quaternions).all(axis=1))

    def rotations(self) -> Rotation:
        """The orientations of the frames with a pose."""
        return Rotation.from_quat(self.quaternions[self.has_pose])


def is_track_file(path: Path) -> bool:
    """Whether a CSV's header is a track's (it has the velocity and covariance columns)."""
    header = next((record for _, record in csv_stream(path) if record), [])
    return "vx_m_s" in header and "c55" in header


def load_track(path: str | Path) -> Track:
    """Read a track CSV written by :class:`TrackWriter` (``csv``).

    Raises
    ------
    FileFormatError
        Missing columns (line 1), a value that is no number (its line and column), no rows.
    """
    file_path = Path(path)
    records = csv_stream(file_path)
    header = next((record for _, record in records if record), [])
    missing = [c for c in TRACK_COLUMNS if c not in header and c not in _OPTIONAL]
    if missing:
        raise FileFormatError(file_path, "line 1", f"missing column(s) {', '.join(missing[:4])}; expected a track CSV")
    index = {name: header.index(name) for name in TRACK_COLUMNS if name in header}
    numbers: list[list[float]] = []
    texts: list[tuple[str, str, str]] = []
    for line, record in records:
        if not record:
            continue
        if len(record) != len(header):
            raise FileFormatError(file_path, f"line {line}", f"expected {len(header)} values, got {len(record)}")
        row = []
        for name in TRACK_COLUMNS:
            if name in _TEXT:
                continue
            text = record[index[name]] if name in index else ""
            try:
                row.append(float(text) if text != "" else math.nan)
            except ValueError:
                raise FileFormatError(file_path, f"line {line}", f"{name}: expected a number, got {text!r}") from None
        numbers.append(row)
        texts.append((record[index["status"]], record[index["used_ids"]], record[index["rejected_ids"]]))
    if not numbers:
        raise FileFormatError(file_path, "", "no frames; expected a header and a row per frame")
    table = np.array(numbers)
    times = table[:, 0]
    if not np.all(np.isfinite(times)) or np.any(np.diff(times) <= 0):
        raise FileFormatError(file_path, "t_s", "times must be finite and increase from row to row")
    posed = np.isfinite(table[:, 1:8]).all(axis=1)
    for k in np.flatnonzero(posed):
        covariance = table[k, 17:53].reshape(6, 6)
        if not 0.5 < float(np.linalg.norm(table[k, 4:8])) < 2.0:
            raise FileFormatError(file_path, f"row {k + 1}", "qx,qy,qz,qw: expected a unit quaternion")
        if not np.all(np.isfinite(covariance)) or np.linalg.eigvalsh(0.5 * (covariance + covariance.T))[0] <= 0:
            raise FileFormatError(file_path, f"row {k + 1}", "c00-c55: expected a positive-definite covariance")
    return Track(
        times_s=times, status=tuple(t[0] for t in texts), positions_m=table[:, 1:4], quaternions=table[:, 4:8],
        velocities_m_s=table[:, 8:11], covariance=table[:, 17:53].reshape(-1, 6, 6),
        used_ids=tuple(tuple(t[1].split()) for t in texts), rejected_ids=tuple(tuple(t[2].split()) for t in texts),
        latencies_s=table[:, 53] / 1e3,
    )  # fmt: skip
