"""Camera calibration from spots of beacons with known positions seen from known poses.

Observation files are CSV, one row per spot::

    pose,x_m,y_m,z_m,qx,qy,qz,qw,id,u_px,v_px

``pose`` groups the rows taken from one receiver pose (position ``x, y, z`` [m], body-to-global
quaternion ``qx, qy, qz, qw``); ``id`` names the beacon; ``u_px, v_px`` is the spot centroid.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from optiloc._files import csv_records, finite_number, write_text
from optiloc.beacons import BeaconMap
from optiloc.camera.model import CameraModel
from optiloc.errors import FieldError, FileFormatError, InputError
from optiloc.geometry import global_to_body

__all__ = [
    "DEFAULT_FIT",
    "OBSERVATION_COLUMNS",
    "Calibration",
    "Observations",
    "calibrate",
    "load_observations",
    "save_observations",
]

OBSERVATION_COLUMNS = ("pose", "x_m", "y_m", "z_m", "qx", "qy", "qz", "qw", "id", "u_px", "v_px")
FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Observations:
    """Spots of known beacons from known poses: one row each."""

    positions_m: FloatArray
    """(m, 3) receiver position of each spot's pose [m]"""
    rotations: Rotation
    """m body-to-global rotations"""
    ids: tuple[str, ...]
    """beacon id of each spot"""
    pixels: FloatArray
    """(m, 2) observed centroid [px]"""

    def __len__(self) -> int:
        return len(self.ids)

    def directions(self, beacons: BeaconMap) -> FloatArray:
        """Exact body-frame directions ``(m, 3)`` to the beacons (unit length)."""
        offsets = beacons.positions_of(self.ids) - self.positions_m
        body = global_to_body(self.rotations, offsets[:, None, :])[:, 0, :]
        return np.asarray(body / np.linalg.norm(body, axis=1, keepdims=True))


def load_observations(path: str | Path) -> Observations:
    """Read an observation CSV file (module notes).

    Raises
    ------
    FileFormatError
        Wrong columns, non-numeric values, a zero quaternion, or no rows; naming the line.
    """
    file_path = Path(path)
    header = None
    rows: list[list[float]] = []
    ids: list[str] = []
    for line, fields in csv_records(file_path):
        if header is None:
            header = tuple(fields)
            if header != OBSERVATION_COLUMNS:
                raise FileFormatError(
                    file_path, f"line {line}", f"expected the columns {','.join(OBSERVATION_COLUMNS)}"
                )
            continue
        if len(fields) != len(OBSERVATION_COLUMNS):
            raise FileFormatError(
                file_path, f"line {line}", f"expected {len(OBSERVATION_COLUMNS)} values, got {len(fields)}"
            )
        values = [
            finite_number(file_path, line, name, text)
            for name, text in zip(OBSERVATION_COLUMNS, fields, strict=True)
            if name not in ("pose", "id")
        ]
        # ``values`` leaves out pose and id: [3:7] is qx, qy, qz, qw
        largest = max(abs(v) for v in values[3:7])
        if largest == 0.0:
            raise FileFormatError(file_path, f"line {line}", "the quaternion qx,qy,qz,qw is zero")
        # scaled to its largest component first: a quaternion of 1e-320s is a rotation, but its norm underflows
        values[3:7] = [v / largest for v in values[3:7]]
        rows.append(values)
        ids.append(fields[8])
    if not rows:
        raise FileFormatError(file_path, "", "no observations")
    table = np.array(rows)
    return Observations(table[:, 0:3], Rotation.from_quat(table[:, 3:7]), tuple(ids), table[:, 7:9])


def save_observations(observations: Observations, path: str | Path, poses: NDArray[np.int64] | None = None) -> Path:
    """Write observations as CSV; ``poses`` labels the rows (default: one pose per distinct position)."""
    labels = poses if poses is not None else np.unique(observations.positions_m, axis=0, return_inverse=True)[1].ravel()
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(OBSERVATION_COLUMNS)
    quaternions = observations.rotations.as_quat()
    for k in range(len(observations)):
        position = map(repr, observations.positions_m[k].tolist())
        quaternion = map(repr, quaternions[k].tolist())
        pixel = map(repr, observations.pixels[k].tolist())
        writer.writerow([int(labels[k]), *position, *quaternion, observations.ids[k], *pixel])
    return write_text(Path(path), buffer.getvalue())


_FITTABLE = {
    "thin-lens": ("k", "principal_point"),
    "linear": ("k", "principal_point"),
    "opencv": ("focal_length", "principal_point", "distortion"),
    "fisheye": ("focal_length", "principal_point", "distortion"),
}

DEFAULT_FIT = {model: tuple(name for name in names if name != "distortion") for model, names in _FITTABLE.items()}
"""What :func:`calibrate` fits unless told: each model's scale (``k``, or the focal lengths ``fx, fy``
[px] of the OpenCV models, which play its part) and the principal point; distortion only on request."""


def _unpack(camera: CameraModel, fit: tuple[str, ...], vector: FloatArray) -> CameraModel:
    """The camera with the fitted parameters from ``vector`` (in the order of ``fit``)."""
    changes: dict[str, Any] = {}
    cursor = 0
    matrix = None if camera.camera_matrix is None else camera.matrix  # a fresh array: the camera is not changed
    for name in fit:
        if name == "k":
            key = "k" if camera.model == "thin-lens" else "k_rad_per_m"
            changes[key] = float(vector[cursor])
            cursor += 1
        elif name == "principal_point":
            if matrix is not None:
                matrix[0, 2], matrix[1, 2] = vector[cursor], vector[cursor + 1]
            else:
                changes["principal_point_px"] = (float(vector[cursor]), float(vector[cursor + 1]))
            cursor += 2
        elif name == "focal_length":
            assert matrix is not None
            matrix[0, 0], matrix[1, 1] = vector[cursor], vector[cursor + 1]
            cursor += 2
        else:  # distortion
            # none given: OpenCV's default sets, k1 k2 p1 p2 k3 (opencv) and k1..k4 (fisheye)
            count = len(camera.distortion_coefficients) or (5 if camera.model == "opencv" else 4)
            changes["distortion"] = tuple(float(v) for v in vector[cursor : cursor + count])
            cursor += count
    if matrix is not None:
        changes["camera_matrix"] = matrix
    return camera.with_changes(**changes)


def _pack(camera: CameraModel, fit: tuple[str, ...]) -> FloatArray:
    values: list[float] = []
    for name in fit:
        if name == "k":
            scale = camera.k if camera.model == "thin-lens" else camera.k_rad_per_m
            values.append(float(scale if scale is not None else 1.0))
        elif name == "principal_point":
            values.extend(camera.principal_point)
        elif name == "focal_length":
            values.extend([camera.matrix[0, 0], camera.matrix[1, 1]])
        else:
            count = len(camera.distortion_coefficients) or (5 if camera.model == "opencv" else 4)
            values.extend(camera.distortion_coefficients or (0.0,) * count)
    return np.array(values, dtype=np.float64)


@dataclass(frozen=True)
class Calibration:
    """The calibrated camera and how well it explains the spots."""

    camera: CameraModel
    fitted: tuple[str, ...]
    rms_px: float
    """RMS reprojection error [px]."""
    parameter_sigma: FloatArray
    """Standard deviation of each fitted parameter, from the Jacobian at the solution and the RMS."""
    used: int
    """Spots used (every one whose direction the projection model can represent)."""


def calibrate(
    camera: CameraModel,
    beacons: BeaconMap,
    observations: Observations,
    fit: tuple[str, ...] | None = None,
) -> Calibration:
    """Fit camera parameters to observed spots by least squares on the reprojection error [px].

    Parameters
    ----------
    camera : CameraModel
        The starting guess (its model, resolution and the parameters not fitted).
    beacons : BeaconMap
        Beacon positions; every observation's id must be in it.
    observations : Observations
        Spots with their known receiver poses.
    fit : tuple of str, optional
        Which parameters: ``k`` (thin-lens, linear), ``principal_point``, ``focal_length`` (opencv,
        fisheye: ``fx, fy``), ``distortion`` (opencv, fisheye). For the thin lens, ``k`` and the focal
        length only ever appear as ``k / f``, so only ``k`` is fitted. Default: the model's
        :data:`DEFAULT_FIT` (``k, principal_point`` for thin-lens and linear, ``focal_length,
        principal_point`` for opencv and fisheye).

    Raises
    ------
    InputError
        Unknown ids, a parameter the model does not have, or too few spots for the parameters.
    """
    allowed = _FITTABLE[camera.model]
    if fit is None:
        fit = DEFAULT_FIT[camera.model]
    wrong = [name for name in fit if name not in allowed]
    if wrong or not fit:
        asked = ", ".join(wrong) or "nothing"
        raise InputError(f"calibration of a {camera.model} camera fits some of {', '.join(allowed)}, not {asked}")
    repeated = sorted({name for name in fit if fit.count(name) > 1})
    if repeated:
        raise InputError(f"calibration: {', '.join(repeated)} named more than once")
    off = np.flatnonzero(~camera.in_image(observations.pixels))
    if len(off):
        raise FieldError(
            "observations",
            f"{len(off)} spot(s) off the {camera.width_px} x {camera.height_px} sensor "
            f"(the first is spot {off[0] + 1}, at {observations.pixels[off[0]].tolist()} px)",
        )
    directions = observations.directions(beacons)
    start = _pack(camera, fit)
    # every spot the model can represent counts, even outside the starting guess's field of view
    visible = np.arccos(np.clip(directions[:, 2], -1.0, 1.0)) <= camera.model_limit_rad
    if 2 * int(visible.sum()) < len(start) + 1:
        count = 2 * int(visible.sum())
        raise FieldError(
            "observations", f"calibration needs more than {len(start)} coordinates of spots in view, got {count}"
        )
    seen, pixels = directions[visible], observations.pixels[visible]
    # no view limits while fitting: a spot must not drop out of the residuals as the parameters move
    unlimited = camera.with_changes(fov_deg=None, min_polar_deg=0.0)

    def residuals(vector: FloatArray) -> FloatArray:
        try:
            projected = _unpack(unlimited, fit, vector).model_pixels(seen)
        except InputError:  # parameters the model refuses: a huge residual sends the solver back
            return np.full(2 * len(seen), 1e6)
        # NaN for a direction the trial parameters cannot project: a huge residual rather than a failed fit
        return np.nan_to_num((projected - pixels).ravel(), nan=1e6)

    # x_scale="jac": pixels, focal lengths and distortion coefficients differ by orders of magnitude
    result = least_squares(residuals, start, x_scale="jac", method="lm")
    fitted = _unpack(camera, fit, result.x)
    rms = math.sqrt(float(np.mean(result.fun**2)))
    dof = max(2 * len(seen) - len(start), 1)
    jacobian = np.asarray(result.jac, dtype=np.float64)
    information = jacobian.T @ jacobian
    if not np.all(np.isfinite(information)) or np.linalg.cond(information) > 1e14:
        raise FieldError(
            "observations",
            f"calibration: the {len(seen)} spots do not constrain {', '.join(fit)} (a degenerate geometry: spread "
            "the spots over the image, or fit fewer parameters)",
        )
    # (J^T J)^-1 scaled by the residual variance estimated from the fit itself, RSS / dof
    sigma = np.sqrt(np.diag(np.linalg.inv(information) * float(result.fun @ result.fun) / dof))
    return Calibration(fitted, fit, rms, sigma, int(visible.sum()))
