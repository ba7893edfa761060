"""Three photodiode methods side by side in paper 002's room: RSS, phase TDOA (with and without the
tones' amplitudes) and the corner cube's AOA.

Every method is simulated at the centre of every floor cell, through its own signal chain, under
the same photodiode noise model (:class:`optiloc.channel.PhotodiodeNoise`: shot and thermal noise
over each receiver's sampled band) and, optionally, first-order reflections off the walls:

``tdoa``         paper 002's two photodiodes (12.7 cm, level, azimuth known): phase differences of
                 the 1 and 2 MHz tones (eqs. (4)-(6)), hyperbolas intersected; two crossings in the
                 room are ``ambiguous``
``tdoa+rss``     the same records, the tones' amplitudes choosing between crossings
                 (:class:`optiloc.solve.tdoa.ToneAmplitudes`)
``rss``          one photodiode at the bar's midpoint, the two tones' amplitudes (the same front
                 end), the calibrated Lambertian model, the height known (:func:`optiloc.solve.rss`)
``corner cube``  paper 000's corner cube at the same point, its beacons identified by kHz tones,
                 AOA with the orientation known (:func:`optiloc.solve.aoa`): it estimates the
                 height too

With the paper's two LEDs, RSS has as many readings as unknowns: two circles, two crossings,
mirror images across the line through the LEDs' feet, so ``ambiguous`` wherever both lie in the
room. Each method's Cramer-Rao bound under the same noise is mapped beside its errors.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from optiloc.beacons import BeaconMap
from optiloc.dop import dop
from optiloc.photodiode.corner_cube import CornerCube, corner_cube_measure
from optiloc.photodiode.tdoa_study import NoiseSpec, Scenario, distance_sigma_m, measured_fixes
from optiloc.rss import RssEpoch, RssModel, rss_crb
from optiloc.solve import Fix, aoa, rss
from optiloc.solve.fix import CONSISTENT_STATUSES
from optiloc.solve.tdoa import TdoaFix, tdoa_covariance

__all__ = ["METHOD_NAMES", "MethodComparison", "MethodMap", "compare_methods"]

FloatArray = NDArray[np.float64]
METHOD_NAMES = ("tdoa", "tdoa+rss", "rss", "corner cube")
_CORNER_TONES_HZ = (1200.0, 1400.0)
"""The corner cube's beacon tones (paper 000 Fig. 2), within its 20 kHz sampling."""
_CORNER_SIGMA_RAD = math.radians(2.4)
"""The corner cube's stated angular error (paper 000: a real cube's misalignment and gain errors)."""


@dataclass(frozen=True)
class MethodMap:
    """One method's fixes over the floor.

    Attributes
    ----------
    name : str
    status : ndarray of str, shape (ny, nx)
        Each fix's status (``does_not_fit`` where the receiver does not fit in the room).
    errors_m : ndarray, shape (ny, nx)
        Horizontal error of the fix [m]; NaN without a position.
    nearest_errors_m : ndarray, shape (ny, nx)
        Horizontal error of the solution nearest the truth (what a tracker's prior would pick) [m].
    crb_m : ndarray, shape (ny, nx)
        ``sqrt(tr(CRB))`` of the position under the same noise [m] (the corner cube's: 3D).
    """

    name: str
    status: NDArray[np.str_]
    errors_m: FloatArray
    nearest_errors_m: FloatArray
    crb_m: FloatArray

    def summary(self) -> dict[str, Any]:
        """JSON-ready: status counts, the share of the floor with a consistent fix (``coverage_ok``:
        ``ok``, or ``unverified`` as the corner cube's two bearings always are), the errors of those
        fixes (mean, median, 95th percentile), the mean error of the nearest solution over every fix
        with a position, and the median bound [m]."""
        fits = self.status != "does_not_fit"
        ok = np.isin(self.status, CONSISTENT_STATUSES)
        errors = self.errors_m[ok]
        nearest = self.nearest_errors_m[np.isfinite(self.nearest_errors_m)]
        values, counts = np.unique(self.status[fits], return_counts=True)
        bound = self.crb_m[fits & np.isfinite(self.crb_m)]
        ratios = errors / self.crb_m[ok]
        return {
            "method": self.name,
            "points": int(fits.sum()),
            "statuses": {str(v): int(c) for v, c in zip(values, counts, strict=True)},
            "coverage_ok": float(ok.sum() / max(fits.sum(), 1)),
            "mean_error_m": float(errors.mean()) if errors.size else math.nan,
            "median_error_m": float(np.median(errors)) if errors.size else math.nan,
            "p95_error_m": float(np.percentile(errors, 95)) if errors.size else math.nan,
            "mean_error_nearest_m": float(nearest.mean()) if nearest.size else math.nan,
            "median_crb_m": float(np.median(bound)) if bound.size else math.nan,
            "median_error_over_crb": float(np.median(ratios)) if ratios.size else math.nan,
        }


@dataclass(frozen=True)
class MethodComparison:
    """The methods over paper 002's floor."""

    xs_m: FloatArray
    """``(nx,)`` the cells' centres along x [m]."""
    ys_m: FloatArray
    """``(ny,)`` the cells' centres along y [m]."""
    height_m: float
    """The receivers' height [m]."""
    reflectivity: float | None
    """The walls' reflectivity, or ``None`` without reflections."""
    methods: tuple[MethodMap, ...]

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: the grid, the reflectivity and each method's :meth:`MethodMap.summary`."""
        return {
            "spacing_m": float(self.xs_m[1] - self.xs_m[0]) if len(self.xs_m) > 1 else math.nan,
            "points": int(len(self.xs_m) * len(self.ys_m)),
            "height_m": self.height_m,
            "reflectivity": self.reflectivity,
            "methods": [method.summary() for method in self.methods],
        }


def compare_methods(
    scenario: Scenario,
    spacing_m: float = 0.2,
    *,
    rng: int = 0,
    progress: Callable[[int, int], None] | None = None,
) -> MethodComparison:
    """RSS, TDOA (with and without amplitudes) and the corner cube at the centre of every floor cell.

    Parameters
    ----------
    scenario : Scenario
        Paper 002's room, LEDs and receiver (:func:`optiloc.photodiode.paper_scenario`), with or
        without reflecting walls (:func:`optiloc.photodiode.with_reflections`).
    spacing_m : float
        Side of the floor cells [m].
    rng : int
        Seed of every noise and of the corner cube's imperfections (1.5 deg, 3 %).
    progress : callable, optional
        Called as ``progress(done, total)`` after each row of cells.

    Returns
    -------
    MethodComparison

    Notes
    -----
    Paper 002's [1]_ scenario (section 4) and TDOA (eqs. (1)-(13)); RSS on its eq. (2); the corner cube
    of paper 000 [2]_ (section II.B.1). Putting them side by side under one noise model is optiloc's.

    References
    ----------
    .. [1] X. Zhao and J. Lin, "An algorithm for indoor photo diode-based visible light positioning" (venue,
       year and DOI not verified).
    .. [2] M. H. Bergen, F. S. Schaal, R. Klukas, J. Cheng, and J. F. Holzman, "Towards the implementation
       of a universal angle-based optical indoor positioning system," UBC Faculty Research and Publications
       (cIRcle), item 1.0396427 (journal, volume, pages, year and DOI not verified).
       https://open.library.ubc.ca/soa/cIRcle/collections/facultyresearchandpublications/52383/items/1.0396427
    """
    room, link, receiver = scenario.room, scenario.link, scenario.receiver
    xs = np.arange(spacing_m / 2.0, room.width_m, spacing_m)
    ys = np.arange(spacing_m / 2.0, room.depth_m, spacing_m)
    generator = np.random.default_rng(rng)
    shape = (len(ys), len(xs))
    status = {name: np.full(shape, "does_not_fit", dtype="<U20") for name in METHOD_NAMES}
    errors = {name: np.full(shape, math.nan) for name in METHOD_NAMES}
    nearest = {name: np.full(shape, math.nan) for name in METHOD_NAMES}
    crb = {name: np.full(shape, math.nan) for name in METHOD_NAMES}
    ids = tuple(f"LED{k + 1}" for k in range(len(link.leds_m)))
    beacons = BeaconMap(ids, link.leds_m)
    gains = link.line_of_sight_gains()
    orders = np.full(len(ids), link.order)
    model = RssModel(gains=dict(zip(ids, gains, strict=True)), orders=dict(zip(ids, orders, strict=True)))
    box = (0.0, 0.0, 0.0, room.width_m, room.depth_m, room.height_m)
    cube = CornerCube.imperfect(math.radians(1.5), 0.03, rng=rng)
    photodiode_noise = NoiseSpec("photodiode", 1.0)

    def record(name: str, iy: int, ix: int, fix: Fix | TdoaFix, point: FloatArray) -> None:
        status[name][iy, ix] = fix.status.value
        if fix.status.has_position:
            candidates = [fix.position_m, *fix.alternatives]
            errors[name][iy, ix] = np.linalg.norm(fix.position_m[:2] - point)
            nearest[name][iy, ix] = min(float(np.linalg.norm(c[:2] - point)) for c in candidates)

    for iy, y in enumerate(ys):
        for ix, x in enumerate(xs):
            point = np.array([x, y])
            if not scenario.fits(point):
                continue
            where = np.array([x, y, receiver.height_m])
            # TDOA, with and without the amplitudes, from the same records
            phases_only, aided = measured_fixes(scenario, point, photodiode_noise, generator)
            record("tdoa", iy, ix, phases_only, point)
            record("tdoa+rss", iy, ix, aided, point)
            sigma_d = distance_sigma_m(photodiode_noise, scenario, point)
            crb["tdoa"][iy, ix] = crb["tdoa+rss"][iy, ix] = math.sqrt(
                max(float(np.trace(tdoa_covariance(point, link.leds_m, receiver, sigma_d))), 0.0)
            )
            # RSS: one photodiode at the midpoint, the same front end's amplitudes
            exact = link.amplitudes_at(where[None])[:, 0]
            sigma_a = link.amplitude_sigma_a(link.noise_a(point))
            readings = np.clip(exact + generator.normal(0.0, 1.0, exact.shape) * sigma_a, 0.0, None)
            epoch = RssEpoch(ids, readings, sigma_a)
            record("rss", iy, ix, rss(epoch, beacons, model=model, height_m=receiver.height_m, bounds=box), point)
            # the corner cube: its own tones and sampling, the same noise model
            measured = corner_cube_measure(
                cube, beacons, _CORNER_TONES_HZ, where, power_w=link.power_w, room=room if link.room else None,
                rng=generator,
            )  # fmt: skip
            record("corner cube", iy, ix, aoa(measured.bearings, beacons), point)
            bound = rss_crb(link.leds_m, where, gains, orders, sigma_a, known_height=True)
            crb["rss"][iy, ix] = math.sqrt(float(np.trace(bound)))
            aoa_dop = float(dop(where, link.leds_m, convention="isotropic").dop)
            crb["corner cube"][iy, ix] = _CORNER_SIGMA_RAD * aoa_dop
        if progress is not None:
            progress((iy + 1) * len(xs), len(xs) * len(ys))
    maps = tuple(MethodMap(name, status[name], errors[name], nearest[name], crb[name]) for name in METHOD_NAMES)
    return MethodComparison(xs, ys, receiver.height_m, room.reflectivity if link.room else None, maps)
