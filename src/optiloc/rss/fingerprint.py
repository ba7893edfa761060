"""Fingerprinting: the baseline that needs no model, only a survey of readings at known points.

A survey (readings with truth, the same file formats as any RSS measurement) is a table of
fingerprints; an epoch is placed at the weighted mean of its ``k`` nearest fingerprints in the
space of the readings' logarithms (weighted k-nearest neighbours). It needs no gains, orders or
heights, and cannot be better than the survey's spacing; the model-based solver beside it shows
what a model buys.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from optiloc.errors import InputError
from optiloc.rss.measurements import RssEpoch
from optiloc.solve.fix import Fix, FixStatus, no_fix

if TYPE_CHECKING:
    from scipy.spatial import cKDTree

__all__ = ["Fingerprints", "fingerprint_locate", "fingerprints_from_survey"]

FloatArray = NDArray[np.float64]
_METHOD = "fingerprint"
_DARK_FLOOR = 0.1
"""A dark or missing reading counts as this share of the survey's faintest reading (its log is finite)."""


@dataclass(frozen=True, eq=False)
class Fingerprints:
    """A surveyed table of readings.

    Attributes
    ----------
    ids : tuple of str
        The LEDs, one column each.
    positions_m : ndarray, shape (S, 3)
        The surveyed points [m].
    log_rss : ndarray, shape (S, n)
        The readings' logarithms (dark or missing ones at the floor).
    floor : float
        The reading a dark or missing one counts as [reading unit].
    tree : cKDTree
        Over ``log_rss``.
    """

    ids: tuple[str, ...]
    positions_m: FloatArray
    log_rss: FloatArray
    floor: float
    tree: cKDTree

    def vector(self, epoch: RssEpoch) -> FloatArray:
        """The epoch's readings as a fingerprint (its LEDs in :attr:`ids` order; others ignored)."""
        return _fingerprint(self.ids, self.floor, epoch)


def _fingerprint(ids: tuple[str, ...], floor: float, epoch: RssEpoch) -> FloatArray:
    values = dict(zip(epoch.ids, epoch.rss.tolist(), strict=True))
    return np.log([max(values.get(led, 0.0), floor) for led in ids])


def fingerprints_from_survey(epochs: Sequence[RssEpoch]) -> Fingerprints:
    """The fingerprint table of a survey (every epoch with truth).

    Raises
    ------
    InputError
        A survey epoch without truth, or no reading above 0.
    """
    if not epochs:
        raise InputError("the survey holds no epochs")
    missing = [k + 1 for k, e in enumerate(epochs) if e.truth_m is None]
    if missing:
        raise InputError(f"survey epoch {missing[0]} has no truth x_m,y_m,z_m: a survey needs every position")
    ids = tuple(dict.fromkeys(led for e in epochs for led in e.ids))
    positive = np.concatenate([e.rss[e.rss > 0.0] for e in epochs])
    if positive.size == 0:
        raise InputError("the survey holds no reading above 0")
    floor = _DARK_FLOOR * float(positive.min())
    from scipy.spatial import cKDTree  # here: importing optiloc.solve should not load the k-d tree

    table = np.array([_fingerprint(ids, floor, e) for e in epochs])
    positions = np.array([e.truth_m for e in epochs])
    return Fingerprints(ids, positions, table, floor, cKDTree(table))


def fingerprint_locate(fingerprints: Fingerprints, epoch: RssEpoch, k: int = 4) -> Fix:
    """Weighted k-nearest-neighbour position of one epoch.

    Parameters
    ----------
    fingerprints : Fingerprints
    epoch : RssEpoch
    k : int
        Neighbours averaged, weighted by the inverse of their distance in log-reading space.

    Returns
    -------
    Fix
        Method ``fingerprint``; ``covariance_m2`` the neighbours' weighted spread (not a bound);
        ``residual_rms_sigma`` NaN; ``too_few_beacons`` when the epoch shares no LED with the survey.

    Notes
    -----
    Weighted k-nearest neighbours in signal space, the classic RSS fingerprinting of RADAR [1]_.

    References
    ----------
    .. [1] P. Bahl and V. N. Padmanabhan, "RADAR: an in-building RF-based user location and tracking
       system," in *Proc. IEEE INFOCOM 2000*, vol. 2, pp. 775-784. https://doi.org/10.1109/INFCOM.2000.832252
    """
    if k < 1:
        raise InputError(f"k must be >= 1, got {k}")
    shared = tuple(led for led in epoch.ids if led in fingerprints.ids)
    unknown = tuple(led for led in epoch.ids if led not in fingerprints.ids)
    if not shared:
        return no_fix(FixStatus.TOO_FEW_BEACONS, _METHOD, (), epoch.time_s, unknown_ids=unknown)
    count = min(k, len(fingerprints.positions_m))
    distances, rows = fingerprints.tree.query(fingerprints.vector(epoch), k=count)
    distances, rows = np.atleast_1d(distances), np.atleast_1d(rows)
    weights = 1.0 / np.maximum(distances, 1e-12)
    weights /= weights.sum()
    neighbours = fingerprints.positions_m[rows]
    position = weights @ neighbours
    spread = neighbours - position
    covariance = np.einsum("k,ki,kj->ij", weights, spread, spread)
    return Fix(
        position_m=position,
        status=FixStatus.OK,
        method=_METHOD,
        covariance_m2=covariance,
        dop=math.nan,
        residual_rms_rad=math.nan,
        used_ids=shared,
        unknown_ids=unknown,
        time_s=epoch.time_s,
    )
