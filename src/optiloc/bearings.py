"""``Bearings``: what a receiver measured in one epoch, the one interface between measuring and solving.

A bearing is the unit direction from the receiver to an identified beacon, in the receiver body frame
(+z the optical axis), with its angular standard deviation. Bearing files are read and written by
:func:`optiloc.records.load_bearings` and :func:`optiloc.records.save_bearings`.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optiloc._validate import angular_sigmas, float_array
from optiloc.errors import InputError
from optiloc.geometry import unit_vectors

__all__ = ["DEFAULT_SIGMA_RAD", "Bearings"]

DEFAULT_SIGMA_RAD = math.radians(1.0)
"""Angular standard deviation assumed when none is given: paper 001's receiver, 1 deg [rad]."""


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
        vectors = float_array(directions, "bearings")
        if vectors.size != 3 * len(id_tuple) or (vectors.ndim and vectors.shape[-1] != 3):
            raise InputError(f"bearings: {len(id_tuple)} ids but directions of shape {vectors.shape}")
        vectors = vectors.reshape(len(id_tuple), 3)
        duplicates = sorted(beacon_id for beacon_id, count in Counter(id_tuple).items() if count > 1)
        if duplicates:
            raise InputError(f"bearings: duplicate beacon ids {', '.join(duplicates)}")
        bad = ~np.isfinite(vectors).all(axis=1)
        if bad.any():
            raise InputError(f"bearings: NaN or infinite direction for {', '.join(np.asarray(id_tuple)[bad].tolist())}")
        zero = ~vectors.any(axis=1)
        if zero.any():
            raise InputError(f"bearings: zero-length direction for {', '.join(np.asarray(id_tuple)[zero].tolist())}")
        sigma = angular_sigmas(sigma_rad, (len(id_tuple),), "bearings: angular sigma [rad]")
        if not np.all(np.isfinite(sigma)):
            raise InputError(f"bearings: angular sigma must be finite [rad], got {sigma}")
        if not math.isfinite(time_s):
            raise InputError(f"bearings: time must be finite [s], got {time_s!r}")
        unit = unit_vectors(vectors, "bearings")
        unit.setflags(write=False)
        sigma.setflags(write=False)
        object.__setattr__(self, "ids", id_tuple)
        object.__setattr__(self, "directions", unit)
        object.__setattr__(self, "sigma_rad", sigma)
        object.__setattr__(self, "time_s", float(time_s))

    def __len__(self) -> int:
        return len(self.ids)

    @cached_property
    def weights(self) -> NDArray[np.float64]:
        """``1 / sigma^2`` of each bearing [1/rad^2] (read-only)."""
        weights = 1.0 / self.sigma_rad**2
        weights.setflags(write=False)
        return weights

    def __repr__(self) -> str:
        return f"Bearings(t = {self.time_s:g} s, {len(self)} beacons: {', '.join(self.ids)})"

    def subset(self, keep: Sequence[int] | NDArray[np.intp] | NDArray[np.bool_]) -> Bearings:
        """The bearings at the given indices (or boolean mask), in that order."""
        index = np.arange(len(self))[np.asarray(keep)]
        return Bearings([self.ids[k] for k in index], self.directions[index], self.sigma_rad[index], self.time_s)
