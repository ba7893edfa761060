"""Position solvers: ``Bearings`` in, ``Fix`` out.

:data:`METHODS` maps each method's name to its :class:`Method`: the single-epoch function
``(bearings, beacons, **options) -> Fix``, its batch form over a leading axis of epochs
``(beacon_positions, directions, sigma_rad, **options) -> FixBatch``, whether it needs the
receiver orientation, and what it measures: ``bearings`` (a :class:`~optiloc.bearings.Bearings`
epoch) or ``rss`` (an :class:`~optiloc.rss.RssEpoch`, whose batch form takes readings in place of
directions).

Defined behaviour, never a silent wrong answer:

=====================================================  ==========================================
case                                                   result
=====================================================  ==========================================
fewer than 2 bearings (AOA), 3 (orientation-free)      status ``too_few_beacons``, no position
all lines of position parallel (beacons in one         status ``degenerate_geometry``, no position
direction, collinear with the receiver)
receiver directly below a beacon                       ``aoa``, ``adoa``, ``pose``: normal fix; the
                                                       paper's ``aoa-gauss-newton`` drops that
                                                       beacon's azimuth, ``not_converged`` if an
                                                       iterate lands there
NaN, infinite or zero-length directions                :class:`~optiloc.errors.InputError` (from
                                                       ``Bearings`` or the batch forms)
non-unit directions                                    normalised
ids not in the beacon map                              left out, listed in ``unknown_ids``
a misidentified beacon or a reflection                 rejected by RANSAC (single-epoch forms),
                                                       listed in ``rejected_ids``; without enough
                                                       redundancy, or when another exclusion would
                                                       explain the epoch as well: ``inconsistent``
residuals failing the chi-square test, or one          status ``inconsistent``, position kept
bearing failing its own outlier test
iteration limit reached                                status ``not_converged``, last iterate
several poses fit (3-7 beacons, no orientation)        status ``ambiguous``, the others in
                                                       ``alternatives``; ``prior_m`` / ``bounds``
                                                       choose
the only fitting pose outside ``bounds``               status ``out_of_bounds``, position kept
beacons on one line (no orientation)                   status ``degenerate_geometry``, no position
consistent, but a blunder on one or two bearings       status ``unverified``, position kept,
would not show (AOA: under 4 bearings; without the     ``protection_level_m`` infinite
orientation: under 5, often 5), or no pose fits
exactly without redundancy
the protection level above the alert limit             status ``unavailable``, position kept
(:func:`~optiloc.solve.fix.apply_alert_limit`)
=====================================================  ==========================================

Every bearing fix states ``protection_level_m``: the largest error an undetected blunder on one or
two bearings could cause (:mod:`optiloc.solve.protection`)."""

from collections.abc import Callable
from dataclasses import dataclass

from optiloc.solve.adoa import adoa, adoa_batch, adoa_grid, adoa_grid_batch
from optiloc.solve.aoa import aoa, aoa_batch, aoa_gauss_newton, aoa_gauss_newton_batch
from optiloc.solve.fix import Fix, FixBatch, FixStatus
from optiloc.solve.multistart import Bounds
from optiloc.solve.pose import pose, pose_batch
from optiloc.solve.rss import rss, rss_batch

__all__ = [
    "BEARING_METHODS",
    "METHODS",
    "Bounds",
    "Fix",
    "FixBatch",
    "FixStatus",
    "Method",
    "adoa",
    "adoa_batch",
    "adoa_grid",
    "adoa_grid_batch",
    "aoa",
    "aoa_batch",
    "aoa_gauss_newton",
    "aoa_gauss_newton_batch",
    "method",
    "pose",
    "pose_batch",
    "rss",
    "rss_batch",
]


@dataclass(frozen=True)
class Method:
    """A solver in the registry."""

    name: str
    single: Callable[..., Fix]
    batch: Callable[..., FixBatch]
    needs_orientation: bool
    min_beacons: int
    summary: str
    measures: str = "bearings"
    """``bearings`` or ``rss``: what the single-epoch form takes."""


METHODS: dict[str, Method] = {
    method.name: method
    for method in (
        Method("aoa", aoa, aoa_batch, True, 2, "lines of position + maximum likelihood (default)"),
        Method(
            "aoa-gauss-newton", aoa_gauss_newton, aoa_gauss_newton_batch, True, 2,
            "paper 000: Gauss-Newton on azimuth and polar angles",
        ),
        Method("adoa", adoa, adoa_batch, False, 3, "angle differences, PnP start + Levenberg-Marquardt"),
        Method("adoa-grid", adoa_grid, adoa_grid_batch, False, 3, "paper 000: exhaustive search, 1 cm step"),
        Method("pose", pose, pose_batch, False, 3, "6-DoF pose, PnP start + Levenberg-Marquardt"),
        Method("rss", rss, rss_batch, False, 3, "RSS: Lambertian maximum likelihood, trilateration starts", "rss"),
    )
}  # fmt: skip


BEARING_METHODS: dict[str, Method] = {name: entry for name, entry in METHODS.items() if entry.measures == "bearings"}
"""The solvers that take bearings (every one but ``rss``)."""


def method(name: str) -> Method:
    """The bearing solver called ``name``, or :class:`~optiloc.errors.InputError` listing them."""
    from optiloc.errors import InputError

    if name not in BEARING_METHODS:
        raise InputError(f"unknown method {name!r}; expected one of {', '.join(BEARING_METHODS)}")
    return BEARING_METHODS[name]
