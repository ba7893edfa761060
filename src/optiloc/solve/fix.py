"""``Fix``: the answer of a solver, with its quality and, when it is not ok, why."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from optiloc.errors import InputError

__all__ = ["CONSISTENT_STATUSES", "Fix", "FixBatch", "FixStatus", "apply_alert_limit", "check_alert_limit", "no_fix"]


class FixStatus(StrEnum):
    """Why a fix is what it is. Only ``OK`` and ``AMBIGUOUS`` carry a position."""

    # the members' order is the status code the compiled kernels write (``code``), frozen in numba's cache
    OK = "ok"
    """Converged, residuals consistent with the bearings' sigma."""
    AMBIGUOUS = "ambiguous"
    """Several poses explain the bearings equally well; the position is the one preferred by the
    bounds or the prior, the others are in ``alternatives``."""
    OUT_OF_BOUNDS = "out_of_bounds"
    """The only solution that explains the bearings lies outside the given bounds."""
    INCONSISTENT = "inconsistent"
    """Converged, but the residuals fail the chi-square test or a bearing fails its own outlier test
    (single-epoch solvers: even after blunder rejection, or no single exclusion explains the epoch);
    the position is the least-squares answer to contradictory bearings."""
    NOT_CONVERGED = "not_converged"
    """The iteration limit was reached; the position is the last iterate."""
    TOO_FEW_BEACONS = "too_few_beacons"
    """Fewer bearings than the method needs (AOA 2, orientation-free 3); no position."""
    DEGENERATE_GEOMETRY = "degenerate_geometry"
    """The bearings do not fix a point (parallel lines of position, collinear beacons); no position."""
    UNVERIFIED = "unverified"
    """Consistent, but a blunder could hide in it: some bearing's fault would not show in the
    residuals (too little redundancy; ``protection_level_m`` is infinite)."""
    UNAVAILABLE = "unavailable"
    """Consistent, but the protection level exceeds the alert limit the user set
    (:func:`apply_alert_limit`)."""

    @property
    def code(self) -> int:
        """The status as the compiled kernels write it (``optiloc.solve._kernels.Status``): its
        position in this enum."""
        return _CODES[self]

    @property
    def consistent(self) -> bool:
        """Whether the fix is one pose that passed the consistency test (``OK``, ``UNVERIFIED``,
        ``UNAVAILABLE``): a position to use, with or without integrity."""
        return self in (FixStatus.OK, FixStatus.UNVERIFIED, FixStatus.UNAVAILABLE)

    @property
    def has_position(self) -> bool:
        """Whether a fix with this status carries a position (possibly a doubtful one)."""
        return self not in (FixStatus.TOO_FEW_BEACONS, FixStatus.DEGENERATE_GEOMETRY)


_CODES = {status: position for position, status in enumerate(FixStatus)}
CONSISTENT_STATUSES = tuple(status.value for status in FixStatus if status.consistent)
"""The values of the statuses of one pose that passed the consistency test (:attr:`FixStatus.consistent`)."""


# eq=False: a generated __eq__ would compare the array fields and fail on their ambiguous truth value
@dataclass(frozen=True, eq=False)
class Fix:
    """A position (and, for orientation-free methods, an orientation) with its stated quality.

    Attributes
    ----------
    position_m : ndarray, shape (3,)
        Receiver position in the global frame [m]; NaN when the status has no position.
    status : FixStatus
    method : str
        The solver's registry name.
    covariance_m2 : ndarray, shape (3, 3)
        ``sigma_a^2 (H^T H)^-1`` at the solution with each bearing's own sigma [m^2]; for
        orientation-free methods the position block of the 6-DoF bound. NaN without a position.
    dop : float
        ``sqrt(tr((H^T H)^-1))`` of the used beacons at the solution [m/rad], isotropic convention
        (orientation-free methods: the position block of the 6-DoF bound), for every method.
    residual_rms_rad : float
        RMS angle between the measured and the predicted bearings of the used beacons [rad].
    used_ids, rejected_ids : tuple of str
        Beacons the fix rests on, and those rejected as blunders.
    unknown_ids : tuple of str
        Bearings whose id is not in the beacon map (not used).
    iterations : int
        Iterations of the final refinement.
    orientation : Rotation or None
        Receiver body-to-global rotation: estimated by orientation-free methods, the given one for
        AOA.
    time_s : float
        Epoch time [s].
    alternatives : tuple of ndarray
        Other positions that explain the bearings as well (status ``AMBIGUOUS``).
    residual_rms_sigma : float
        RMS of the residuals over their standard deviations, for methods that measure something other
        than angles (RSS; about 1 when the noise model holds); NaN for the angle methods.
    protection_level_m : float
        The largest position error one undetected blunder could cause, at the missed-detection
        probability :data:`optiloc.solve.protection.MISSED_DETECTION` [m]
        (:func:`optiloc.solve.protection.protection_levels`); ``inf`` when a blunder could go unseen,
        NaN for the methods that do not state one (RSS, TDOA) and without a position.
    """

    position_m: NDArray[np.float64]
    status: FixStatus
    method: str
    covariance_m2: NDArray[np.float64]
    dop: float
    residual_rms_rad: float
    used_ids: tuple[str, ...]
    rejected_ids: tuple[str, ...] = ()
    unknown_ids: tuple[str, ...] = ()
    iterations: int = 0
    orientation: Rotation | None = None
    time_s: float = 0.0
    alternatives: tuple[NDArray[np.float64], ...] = field(default=())
    residual_rms_sigma: float = math.nan
    protection_level_m: float = math.nan

    @property
    def ok(self) -> bool:
        """``True`` when the status is ``OK``."""
        return self.status is FixStatus.OK

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dict: ``position_m``, ``status``, ``dop``, ``covariance_m2``, ``residual_rms_rad``,
        ``used_ids``, ``rejected_ids``, ``unknown_ids``, ``iterations``, ``time_s``, ``method`` and, with an
        orientation, ``rotation_quat`` (scalar-last x, y, z, w); ``residual_rms_sigma`` where it is
        finite (RSS); ``protection_level_m`` where one is stated (``null`` when infinite)."""
        document: dict[str, Any] = {
            "time_s": self.time_s,
            "method": self.method,
            "status": self.status.value,
            "position_m": self.position_m.tolist(),
            "dop": self.dop,
            "covariance_m2": self.covariance_m2.tolist(),
            "residual_rms_rad": self.residual_rms_rad,
            "used_ids": list(self.used_ids),
            "rejected_ids": list(self.rejected_ids),
            "unknown_ids": list(self.unknown_ids),
            "iterations": self.iterations,
        }
        if self.orientation is not None:
            document["rotation_quat"] = self.orientation.as_quat().tolist()
        if math.isfinite(self.residual_rms_sigma):
            document["residual_rms_sigma"] = self.residual_rms_sigma
        if not math.isnan(self.protection_level_m):  # JSON has no infinity: an unbounded level is null
            document["protection_level_m"] = self.protection_level_m if math.isfinite(self.protection_level_m) else None
        if self.alternatives:
            document["alternatives_m"] = [alternative.tolist() for alternative in self.alternatives]
        return document


def no_fix(
    status: FixStatus,
    method: str,
    used_ids: tuple[str, ...] = (),
    time_s: float = 0.0,
    rejected_ids: tuple[str, ...] = (),
    unknown_ids: tuple[str, ...] = (),
) -> Fix:
    """A fix without a position (``TOO_FEW_BEACONS`` or ``DEGENERATE_GEOMETRY``)."""
    nan3 = np.full(3, math.nan)
    return Fix(
        position_m=nan3,
        status=status,
        method=method,
        covariance_m2=np.full((3, 3), math.nan),
        dop=math.nan,
        residual_rms_rad=math.nan,
        used_ids=used_ids,
        rejected_ids=rejected_ids,
        unknown_ids=unknown_ids,
        time_s=time_s,
    )


@dataclass(frozen=True, eq=False)
class FixBatch:
    """Fixes of ``T`` epochs (or Monte Carlo trials) of one method over the same beacons.

    Arrays have the leading axis ``T``; :meth:`fix` returns one :class:`Fix`.

    Attributes
    ----------
    ids : tuple of str
        Beacon ids, in the column order of :attr:`used`.
    positions_m : ndarray, shape (T, 3)
    status : ndarray of FixStatus, shape (T,)
    covariance_m2 : ndarray, shape (T, 3, 3)
    dop : ndarray, shape (T,)
    residual_rms_rad : ndarray, shape (T,)
    iterations : ndarray of int, shape (T,)
    used : ndarray of bool, shape (T, n)
        Which bearings each fix rests on.
    rejected : ndarray of bool, shape (T, n)
        Which bearings were rejected as blunders.
    rotations : ndarray, shape (T, 3, 3), or None
        Body-to-global rotation matrices (estimated, or the given orientation).
    orientations : Rotation, optional
        The same as a scipy ``Rotation`` (one for all epochs, or ``T``).
    method : str
    times_s : ndarray, shape (T,)
    alternatives : tuple, optional
        Per epoch, other positions explaining the bearings as well (status ``AMBIGUOUS``).
    protection_m : ndarray, shape (T,), optional
        :attr:`Fix.protection_level_m` of each epoch.
    """

    ids: tuple[str, ...]
    positions_m: NDArray[np.float64]
    status: NDArray[np.object_]
    covariance_m2: NDArray[np.float64]
    dop: NDArray[np.float64]
    residual_rms_rad: NDArray[np.float64]
    iterations: NDArray[np.int64]
    used: NDArray[np.bool_]
    rejected: NDArray[np.bool_]
    rotations: NDArray[np.float64] | None
    method: str
    times_s: NDArray[np.float64]
    alternatives: tuple[tuple[NDArray[np.float64], ...], ...] | None = None
    orientations: Rotation | None = None
    protection_m: NDArray[np.float64] | None = None

    def __len__(self) -> int:
        return len(self.positions_m)

    @property
    def ok(self) -> NDArray[np.bool_]:
        """``True`` where the status is ``OK``."""
        return np.array([status is FixStatus.OK for status in self.status], dtype=bool)

    def _orientation(self, index: int) -> Rotation | None:
        if self.orientations is not None:
            # one rotation for all epochs: a single scipy Rotation cannot be indexed
            return self.orientations if self.orientations.single else self.orientations[index]
        return None if self.rotations is None else Rotation.from_matrix(self.rotations[index])

    def fix(self, index: int) -> Fix:
        """The ``index``-th fix."""
        status = FixStatus(self.status[index])
        used = _chosen(self.ids, self.used[index])
        rejected = _chosen(self.ids, self.rejected[index])
        if not status.has_position:
            return no_fix(status, self.method, used, float(self.times_s[index]), rejected)
        return Fix(
            position_m=self.positions_m[index].copy(),  # not a view: the fix must not share the batch's memory
            status=status,
            method=self.method,
            covariance_m2=self.covariance_m2[index].copy(),
            dop=float(self.dop[index]),
            residual_rms_rad=float(self.residual_rms_rad[index]),
            used_ids=used,
            rejected_ids=rejected,
            iterations=int(self.iterations[index]),
            orientation=self._orientation(index),
            time_s=float(self.times_s[index]),
            alternatives=() if self.alternatives is None else self.alternatives[index],
            protection_level_m=math.nan if self.protection_m is None else float(self.protection_m[index]),
        )


def check_alert_limit(alert_limit_m: float | None) -> float | None:
    """``alert_limit_m`` [m] as given (``None``: no limit), or :class:`InputError` unless positive."""
    if alert_limit_m is not None and not alert_limit_m > 0.0:  # written so that NaN fails too
        raise InputError(f"alert limit must be a positive length [m], got {alert_limit_m}")
    return alert_limit_m


def apply_alert_limit(fix: Fix, alert_limit_m: float | None) -> Fix:
    """``fix`` marked ``UNAVAILABLE`` when it is ``OK`` or ``UNVERIFIED`` and its protection level
    exceeds ``alert_limit_m`` [m] (or is not stated); unchanged without a limit.

    Raises
    ------
    InputError
        ``alert_limit_m`` is not a positive number.
    """
    if check_alert_limit(alert_limit_m) is None:
        return fix
    assert alert_limit_m is not None
    if fix.status not in (FixStatus.OK, FixStatus.UNVERIFIED):
        return fix
    if fix.protection_level_m <= alert_limit_m:
        return fix
    return replace(fix, status=FixStatus.UNAVAILABLE)


def _chosen(ids: tuple[str, ...], mask: NDArray[np.bool_]) -> tuple[str, ...]:
    """The ids where ``mask`` is true."""
    flags = mask.tolist()  # a list: a few bearings are faster in Python than in numpy reductions
    if all(flags):
        return ids
    return tuple(itertools.compress(ids, flags)) if any(flags) else ()
