"""RSS positioning: the receiver's position from the strengths of the LEDs' signals.

Maximum likelihood on the Lambertian model (:mod:`optiloc.rss.model`): the readings' weighted
squared misfit is minimised over the position, and optionally the receiver's tilt and one common
gain (when the model has none). Every epoch starts from many points, so that every solution is
found:

* the classic trilateration: each LED's distance from its reading at an assumed height below the
  ceiling, ``d = (G (m + 1) h^(m + k) / (2 pi RSS))^(1 / (m + k + 2))`` (a level receiver), then the
  circles intersected by linear least squares, and the two crossings of the two strongest LEDs'
  circles;
* the feet of the strongest LEDs and the readings' weighted centroid of all feet;

at a few heights, all refined by one compiled Levenberg-Marquardt loop (:mod:`optiloc.solve._rss_kernels`).

=====================================================  ==========================================
case                                                   result
=====================================================  ==========================================
fewer readings than unknowns                            status ``too_few_beacons``
the model's Jacobian singular at the solution           status ``degenerate_geometry``
several solutions fit equally well (two LEDs, known    status ``ambiguous``, the others in
height: two circles cross twice)                       ``alternatives``; ``prior_m`` chooses
residuals failing the chi-square test                  blunders (a blocked LED, a reflection)
                                                       searched by leaving readings out; else
                                                       ``inconsistent``
the only fitting position outside ``bounds``           status ``out_of_bounds``
readings of 0 (dark) or at the model's saturation      not used
LED ids not in the map                                 left out, listed in ``unknown_ids``
=====================================================  ==========================================
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optiloc.beacons import BeaconMap
from optiloc.errors import InputError
from optiloc.rss.measurements import RssEpoch
from optiloc.rss.model import RssModel, log_cosines, log_unit_prediction, rss_log_gradient, tilted_normals
from optiloc.solve.core import CONSISTENCY_ALPHA, chi_square_limit
from optiloc.solve.fix import Fix, FixBatch, FixStatus, no_fix
from optiloc.solve.multistart import DISTINCT_M, Bounds, check_bounds, default_search_bounds

__all__ = ["rss", "rss_batch"]

FloatArray = NDArray[np.float64]
_METHOD = "rss"
_ITERATIONS = 60
_HEIGHTS_BELOW_M = (0.3, 0.8, 1.5, 2.2, 3.0)
"""Heights below the lowest LED the starts assume [m] when the receiver's height is unknown."""
_SINGULAR = 1e12
"""Condition number of the normal matrix beyond which the geometry fixes no point."""
_MAX_DROPPED = 2
"""Most readings the blunder search leaves out."""


@dataclass(frozen=True)
class _Problem:
    """One epoch's usable readings and what is known and unknown."""

    leds: FloatArray  # (n, 3)
    rss: FloatArray  # (n,)
    sigma: FloatArray  # (n,)
    log_gains: FloatArray | None  # (n,), None: one common scale, estimated
    orders: FloatArray  # (n,)
    detector_order: float
    half_fov_rad: float
    height_m: float | None  # known receiver height, else estimated
    tilt: FloatArray | None  # (2,) known tilt, else estimated
    bounds: Bounds | None

    @property
    def free_height(self) -> bool:
        return self.height_m is None

    @property
    def unknowns(self) -> int:
        return 2 + self.free_height + 2 * (self.tilt is None) + (self.log_gains is None)


def _unpack(problem: _Problem, theta: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Positions ``(B, 3)``, tilts ``(B, 2)`` and log-scales ``(B,)`` from parameters ``(B, P)``."""
    count = len(theta)
    column = 2
    if problem.free_height:
        z = theta[:, column]
        column += 1
    else:
        z = np.full(count, problem.height_m)
    positions = np.column_stack([theta[:, 0], theta[:, 1], z])
    if problem.tilt is None:
        tilt = theta[:, column : column + 2]
        column += 2
    else:
        tilt = np.broadcast_to(problem.tilt, (count, 2))
    scale = theta[:, column] if problem.log_gains is None else np.zeros(count)
    return positions, tilt, scale


def _model(problem: _Problem, theta: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Predicted readings ``(B, n)`` and their log-gradients ``(B, n, P)`` for parameters ``(B, P)``."""
    positions, tilt, scale = _unpack(problem, theta)
    log_value, by_position, by_tilt = rss_log_gradient(
        problem.leds, positions, problem.orders, problem.detector_order, np.ascontiguousarray(tilt)
    )
    gains = scale[:, None] if problem.log_gains is None else problem.log_gains
    predicted = np.exp(np.clip(log_value + gains, -700.0, 700.0))
    parts = [by_position[..., :2]]
    if problem.free_height:
        parts.append(by_position[..., 2:3])
    if problem.tilt is None:
        parts.append(by_tilt)
    if problem.log_gains is None:
        parts.append(np.ones((*log_value.shape, 1)))
    return predicted, np.concatenate(parts, axis=-1)


def _predicted(problem: _Problem, theta: FloatArray) -> FloatArray:
    """Predicted readings ``(B, n)`` alone (no gradient: the trial steps' costs)."""
    positions, tilt, scale = _unpack(problem, theta)
    distance, _, _, _, logs = log_cosines(problem.leds, positions, tilted_normals(np.ascontiguousarray(tilt)))
    gains = scale[:, None] if problem.log_gains is None else problem.log_gains
    log_value = log_unit_prediction(problem.orders, problem.detector_order, distance, logs)
    return np.exp(np.clip(log_value + gains, -700.0, 700.0))


def _levenberg_marquardt(
    problem: _Problem, theta: FloatArray, mask: FloatArray
) -> tuple[FloatArray, FloatArray, NDArray[np.bool_], NDArray[np.int64]]:
    """Refine every start ``(B, P)``, readings weighted by ``mask`` ``(B, n)`` (0: left out), in the
    compiled loop (:func:`optiloc.solve._rss_kernels.refine_starts`).

    Returns the parameters, their costs ``sum ((RSS - prediction) / sigma)^2``, whether each
    converged, and the iterations each took.
    """
    from optiloc.solve._rss_kernels import refine_starts  # numba: loaded with the first RSS fix

    def plain(values: ArrayLike) -> FloatArray:  # writeable and contiguous: one compiled signature
        return np.array(values, dtype=np.float64, order="C")

    nan = math.nan
    return refine_starts(  # type: ignore[no-any-return]
        plain(theta), plain(mask), plain(problem.leds), plain(problem.rss), plain(problem.sigma),
        plain([nan] if problem.log_gains is None else problem.log_gains), plain(problem.orders),
        float(problem.detector_order), nan if problem.height_m is None else float(problem.height_m),
        plain([nan, nan] if problem.tilt is None else problem.tilt),
        float(problem.leds[:, 2].min() - 1e-3), _ITERATIONS,
    )  # fmt: skip


def _level_distances(problem: _Problem, below_m: float) -> FloatArray:
    """Each LED's distance [m] from its reading, for a level receiver ``below_m`` under it (the classic
    inversion of eq. (2) with ``cos psi = cos phi = h / d``)."""
    assert problem.log_gains is not None
    exponent = problem.orders + problem.detector_order
    numerator = np.exp(problem.log_gains) * (problem.orders + 1.0) * below_m**exponent
    return np.asarray((numerator / (2.0 * math.pi * problem.rss)) ** (1.0 / (exponent + 2.0)))


def _horizontal_starts(problem: _Problem, z: float) -> list[FloatArray]:
    """Horizontal start points ``(x, y)`` for a receiver at height ``z`` (module notes)."""
    feet = problem.leds[:, :2]
    order = np.argsort(-problem.rss)
    weights = problem.rss**2
    starts = [feet[i] for i in order[:3]]
    starts.append(weights @ feet / weights.sum())
    if problem.log_gains is None:
        return starts
    below = problem.leds[:, 2] - z
    distances = _level_distances(problem, float(np.mean(below)))
    radii2 = np.maximum(distances**2 - below**2, 0.0)
    if len(feet) >= 3:
        lhs = 2.0 * (feet[1:] - feet[0])
        rhs = np.sum(feet[1:] ** 2, axis=1) - np.sum(feet[0] ** 2) - radii2[1:] + radii2[0]
        solution, *_ = np.linalg.lstsq(lhs, rhs, rcond=None)
        starts.append(solution)
    first, second = order[0], order[1]
    gap = feet[second] - feet[first]
    separation = float(np.linalg.norm(gap))
    if separation > 0.0:  # the two circles' crossings (their closest points when they do not meet)
        along = (radii2[first] - radii2[second] + separation**2) / (2.0 * separation)
        across = math.sqrt(max(radii2[first] - along**2, 0.0))
        unit = gap / separation
        normal = np.array([-unit[1], unit[0]])
        centre = feet[first] + along * unit
        starts += [centre + across * normal, centre - across * normal]
    return starts


def _starts(problem: _Problem) -> FloatArray:
    """Start parameters ``(S, P)``."""
    lowest = float(problem.leds[:, 2].min())
    if problem.free_height:
        box = problem.bounds or default_search_bounds(problem.leds)
        heights = np.unique(np.clip(lowest - np.array(_HEIGHTS_BELOW_M), box[2], min(box[5], lowest - 0.05)))
    else:
        heights = np.array([problem.height_m])
    rows = []
    for z in heights:
        for xy in _horizontal_starts(problem, float(z)):
            row = [xy[0], xy[1]] + ([z] if problem.free_height else []) + ([0.0, 0.0] if problem.tilt is None else [])
            rows.append(row + ([0.0] if problem.log_gains is None else []))
    starts = np.array(rows, dtype=np.float64)
    if problem.log_gains is None:  # the common scale that matches the readings at each start (in logs)
        predicted = _predicted(problem, starts)
        ratio = np.log(problem.rss) - np.log(np.maximum(predicted, 1e-300))
        starts[:, -1] = np.median(ratio, axis=1)
    return starts


@dataclass(frozen=True)
class _Solutions:
    """Distinct minima of one subset of readings, best first."""

    theta: FloatArray  # (k, P)
    cost: FloatArray  # (k,)
    inside: NDArray[np.bool_]  # (k,)
    iterations: int
    converged: bool


def _visible(problem: _Problem, theta: FloatArray) -> NDArray[np.bool_]:
    """Whether every reading's LED is in front of the receiver and inside its field of view at ``theta``."""
    positions, tilt, _ = _unpack(problem, theta)
    offset = positions[:, None, :] - problem.leds
    unit = offset / np.linalg.norm(offset, axis=-1, keepdims=True)
    incidence = -np.einsum("bnk,bk->bn", unit, tilted_normals(tilt))
    return np.asarray(np.all((unit[..., 2] < 0.0) & (incidence >= math.cos(problem.half_fov_rad) - 1e-9), axis=1))


def _inside(bounds: Bounds | None, positions: FloatArray) -> NDArray[np.bool_]:
    if bounds is None:
        return np.ones(len(positions), dtype=bool)
    low, high = np.array(bounds[:3]) - 1e-9, np.array(bounds[3:]) + 1e-9
    return np.asarray(np.all((positions >= low) & (positions <= high), axis=1))


def _minima(problem: _Problem, masks: FloatArray) -> list[_Solutions]:
    """The distinct minima for each subset of readings ``masks`` ``(K, n)``, all starts refined at once."""
    starts = _starts(problem)
    count = len(starts)
    theta, cost, converged, iterations = _levenberg_marquardt(
        problem, np.tile(starts, (len(masks), 1)), np.repeat(masks, count, axis=0)
    )
    valid = converged & np.isfinite(cost) & _visible(problem, theta)
    positions = _unpack(problem, theta)[0]
    out = []
    for k in range(len(masks)):
        block = slice(k * count, (k + 1) * count)
        keep = np.flatnonzero(valid[block]) + k * count
        keep = keep[np.argsort(cost[keep], kind="stable")]
        distinct: list[int] = []
        for index in keep:
            if all(np.linalg.norm(positions[index] - positions[j]) >= DISTINCT_M for j in distinct):
                distinct.append(int(index))
        best = int(np.argmin(np.where(np.isfinite(cost[block]), cost[block], np.inf))) + k * count
        picked = np.array(distinct or [best], dtype=np.intp)
        out.append(
            _Solutions(
                theta[picked], cost[picked], _inside(problem.bounds, positions[picked]),
                int(iterations[picked[0]]), bool(distinct),
            )
        )  # fmt: skip
    return out


def _covariance(problem: _Problem, theta: FloatArray, mask: FloatArray, unit: bool) -> FloatArray:
    """Position covariance ``(3, 3)`` [m^2] at ``theta`` ``(P,)``: the Cramer-Rao bound, or with ``unit``
    the DOP's (each reading's sigma its own value: metres per unit relative error)."""
    predicted, gradient = _model(problem, theta[None])
    scale = np.ones_like(predicted[0]) if unit else predicted[0] / problem.sigma
    jacobian = (mask * scale)[:, None] * gradient[0]
    normal = jacobian.T @ jacobian
    out = np.full((3, 3), math.nan)
    if not np.all(np.isfinite(normal)) or np.linalg.cond(normal) > _SINGULAR:
        return out
    inverse = np.linalg.inv(normal)
    axes = 2 + problem.free_height
    out[:] = 0.0  # a known height has no variance
    out[:axes, :axes] = inverse[:axes, :axes]
    return out


def _problem(
    epoch: RssEpoch,
    beacons: BeaconMap,
    model: RssModel,
    height_m: float | None,
    estimate_tilt: bool,
    bounds: Bounds | None,
) -> tuple[_Problem, tuple[str, ...], tuple[str, ...]]:
    """The epoch's usable readings as a problem, their ids, and the ids not in the map."""
    known = [i for i, led in enumerate(epoch.ids) if led in beacons.row_of]
    unknown = tuple(led for led in epoch.ids if led not in beacons.row_of)
    usable = [i for i in known if epoch.rss[i] > 0.0 and (model.saturation is None or epoch.rss[i] < model.saturation)]
    ids = tuple(epoch.ids[i] for i in usable)
    gains, orders = model.parameters(ids)
    sigma = np.where(np.isnan(epoch.sigma[usable]), model.sigma(epoch.rss[usable]), epoch.sigma[usable])
    if np.any(sigma <= 0.0):
        raise InputError("RSS: a reading has no noise (sigma 0): give absolute_sigma in the model, or a sigma")
    tilt = None
    if not estimate_tilt:
        normal = np.array([0.0, 0.0, 1.0]) if epoch.normal is None else epoch.normal
        if normal[2] <= 0.05:
            raise InputError(f"RSS: the receiver's normal {normal.tolist()} must face the ceiling (nz > 0.05)")
        tilt = normal[:2] / normal[2]
    if height_m is not None and not math.isfinite(height_m):
        raise InputError(f"RSS: the receiver height must be finite, got {height_m!r}")
    problem = _Problem(
        leds=beacons.positions_of(ids) if ids else np.empty((0, 3)),
        rss=epoch.rss[usable],
        sigma=sigma,
        log_gains=None if gains is None else np.log(gains),
        orders=orders,
        detector_order=model.detector_order,
        half_fov_rad=model.half_fov_rad,
        height_m=height_m,
        tilt=tilt,
        bounds=check_bounds(bounds),
    )
    if height_m is not None and len(ids) and height_m >= problem.leds[:, 2].min():
        raise InputError(f"RSS: the receiver height {height_m:g} m is not below the LEDs")
    return problem, ids, unknown


def _subsets(count: int, unknowns: int, dropped: int) -> list[tuple[int, ...]]:
    """The subsets of readings leaving ``dropped`` out that keep redundancy (more readings than unknowns)."""
    if count - dropped <= unknowns:
        return []
    return list(itertools.combinations(range(count), dropped))


def _solve(
    epoch: RssEpoch,
    beacons: BeaconMap,
    model: RssModel,
    height_m: float | None,
    estimate_tilt: bool,
    bounds: Bounds | None,
    prior_m: ArrayLike | None,
    reject_blunders: bool,
    alpha: float,
) -> Fix:
    problem, ids, unknown = _problem(epoch, beacons, model, height_m, estimate_tilt, bounds)
    count, unknowns = len(ids), problem.unknowns
    if count < unknowns or count < 2:
        return no_fix(FixStatus.TOO_FEW_BEACONS, _METHOD, ids, epoch.time_s, unknown_ids=unknown)
    full = np.ones((1, count))
    solutions = _minima(problem, full)[0]
    mask, rejected = full[0], np.zeros(count, dtype=bool)
    limit = chi_square_limit(count - unknowns, alpha)
    if solutions.cost[0] > limit and reject_blunders:
        for dropped in range(1, _MAX_DROPPED + 1):
            left_out = _subsets(count, unknowns, dropped)
            if not left_out:
                break
            masks = np.ones((len(left_out), count))
            for row, subset in enumerate(left_out):
                masks[row, list(subset)] = 0.0
            tries = _minima(problem, masks)
            limits = chi_square_limit(count - dropped - unknowns, alpha)
            passing = [k for k, s in enumerate(tries) if s.converged and s.cost[0] <= limits]
            if passing:
                pick = min(passing, key=lambda k: tries[k].cost[0])
                solutions, mask = tries[pick], masks[pick]
                rejected = mask == 0.0
                limit = limits
                break
    used_ids = tuple(led for led, r in zip(ids, rejected, strict=True) if not r)
    rejected_ids = tuple(led for led, r in zip(ids, rejected, strict=True) if r)
    used_count = count - int(rejected.sum())
    # solutions that fit as well: a likelihood-ratio test at the same level cannot tell them from the best
    fits = solutions.cost <= solutions.cost[0] + chi_square_limit(1, alpha)
    candidates = np.flatnonzero(fits & solutions.inside)
    status = FixStatus.OK
    if not solutions.converged:
        status, chosen = FixStatus.NOT_CONVERGED, 0
    elif candidates.size == 0:
        status, chosen = FixStatus.OUT_OF_BOUNDS, 0
    else:
        chosen = int(candidates[0])
        if candidates.size > 1:
            status = FixStatus.AMBIGUOUS
            if prior_m is not None:
                prior = np.asarray(prior_m, dtype=np.float64).reshape(3)
                places = _unpack(problem, solutions.theta[candidates])[0]
                chosen = int(candidates[np.argmin(np.linalg.norm(places - prior, axis=1))])
        elif solutions.cost[chosen] > limit:
            status = FixStatus.INCONSISTENT
    theta = solutions.theta[chosen]
    covariance = _covariance(problem, theta, mask, unit=False)
    if not np.all(np.isfinite(covariance)):
        return no_fix(FixStatus.DEGENERATE_GEOMETRY, _METHOD, used_ids, epoch.time_s, rejected_ids, unknown)
    unit = _covariance(problem, theta, mask, unit=True)
    positions = _unpack(problem, solutions.theta)[0]
    others = candidates[candidates != chosen] if status is FixStatus.AMBIGUOUS else np.empty(0, dtype=np.intp)
    return Fix(
        position_m=positions[chosen].copy(),
        status=status,
        method=_METHOD,
        covariance_m2=covariance,
        dop=float(math.sqrt(np.trace(unit))),
        residual_rms_rad=math.nan,
        used_ids=used_ids,
        rejected_ids=rejected_ids,
        unknown_ids=unknown,
        iterations=solutions.iterations,
        time_s=epoch.time_s,
        alternatives=tuple(positions[k].copy() for k in others),
        residual_rms_sigma=float(math.sqrt(solutions.cost[chosen] / used_count)),
    )


def rss(
    measurement: RssEpoch,
    beacons: BeaconMap,
    *,
    model: RssModel | None = None,
    height_m: float | None = None,
    estimate_tilt: bool = False,
    bounds: Bounds | None = None,
    prior_m: ArrayLike | None = None,
    reject_blunders: bool = True,
    alpha: float = CONSISTENCY_ALPHA,
) -> Fix:
    """The receiver's position from one epoch of RSS readings (maximum likelihood, module notes).

    Parameters
    ----------
    measurement : RssEpoch
        The readings; the receiver's normal from it (level if it has none) unless ``estimate_tilt``.
    beacons : BeaconMap
        The LEDs' positions (facing down) [m].
    model : RssModel, optional
        Gains, orders, noise; by default Lambertian order 1 everywhere and one common gain estimated.
    height_m : float, optional
        The receiver's height, if known [m] (a desk, a cart); estimated otherwise.
    estimate_tilt : bool
        Estimate the receiver's tilt too (two more unknowns).
    bounds : (x_min, y_min, z_min, x_max, y_max, z_max), optional
        Where the receiver can be [m]; solutions outside are not answers.
    prior_m : array_like, shape (3,), optional
        Where the receiver probably is: of several solutions the nearest is the position (the status
        stays ``ambiguous``).
    reject_blunders : bool
        Search for readings to leave out when the fit fails its chi-square test.
    alpha : float
        False-alarm rate of the chi-square test.

    Returns
    -------
    Fix
        ``residual_rms_sigma`` the RMS of the residuals over their sigmas; ``covariance_m2`` the
        Cramer-Rao bound (z row and column 0 for a known height); ``dop`` metres per unit relative
        reading error; ``residual_rms_rad`` NaN.

    Notes
    -----
    The model is paper 002's [1]_ eq. (2) (:func:`optiloc.rss.rss_prediction`); the closed-form start
    inverts it for a level receiver, as RSS trilateration does [2]_. The maximum-likelihood refinement,
    the chi-square test, the blunder search and the ambiguity test (a likelihood ratio at the same
    level) are optiloc's.

    References
    ----------
    .. [1] X. Zhao and J. Lin, "An algorithm for indoor photo diode-based visible light positioning" (venue,
       year and DOI not verified).
    .. [2] J. Armstrong, Y. A. Sekercioglu, and A. Neild, "Visible light positioning: a roadmap for
       international standardization," *IEEE Commun. Mag.*, vol. 51, no. 12, pp. 68-73, Dec. 2013.
       https://doi.org/10.1109/MCOM.2013.6685759
    """
    if not 0.0 < alpha < 1.0:
        raise InputError(f"alpha must be in (0, 1), got {alpha!r}")
    return _solve(
        measurement, beacons, model or RssModel(), height_m, estimate_tilt, bounds, prior_m, reject_blunders, alpha
    )


def rss_batch(
    beacon_positions: ArrayLike,
    readings: ArrayLike,
    sigma: ArrayLike | None = None,
    *,
    ids: tuple[str, ...] | None = None,
    normals: ArrayLike | None = None,
    times_s: ArrayLike | None = None,
    **options: object,
) -> FixBatch:
    """:func:`rss` over epochs of the same LEDs.

    Parameters
    ----------
    beacon_positions : array_like, shape (n, 3)
        LED positions [m].
    readings : array_like, shape (T, n)
        Readings per epoch and LED (0: dark).
    sigma : array_like, shape (T, n), optional
        Their standard deviations; NaN or omitted: the model's.
    ids : tuple of str, optional
        LED ids (default ``B1 ... Bn``).
    normals : array_like, shape (T, 3) or (3,), optional
        Receiver normals (default level).
    times_s : array_like, shape (T,), optional
    **options
        As for :func:`rss`.
    """
    positions = np.asarray(beacon_positions, dtype=np.float64)
    values = np.atleast_2d(np.asarray(readings, dtype=np.float64))
    count, leds = values.shape
    names = ids or tuple(f"B{k + 1}" for k in range(leds))
    beacons = BeaconMap(names, positions)
    sigmas = np.broadcast_to(np.nan if sigma is None else np.asarray(sigma, dtype=np.float64), values.shape)
    normal = None if normals is None else np.broadcast_to(np.asarray(normals, dtype=np.float64), (count, 3))
    times = np.zeros(count) if times_s is None else np.asarray(times_s, dtype=np.float64).reshape(count)
    fixes = [
        rss(
            RssEpoch(names, values[t], sigmas[t], float(times[t]), None if normal is None else normal[t]),
            beacons,
            **options,  # type: ignore[arg-type]
        )
        for t in range(count)
    ]
    index = {led: k for k, led in enumerate(names)}

    def flags(chosen: tuple[str, ...]) -> NDArray[np.bool_]:
        row = np.zeros(leds, dtype=bool)
        row[[index[led] for led in chosen]] = True
        return row

    return FixBatch(
        ids=names,
        positions_m=np.array([f.position_m for f in fixes]).reshape(count, 3),
        status=np.array([f.status for f in fixes], dtype=object),
        covariance_m2=np.array([f.covariance_m2 for f in fixes]).reshape(count, 3, 3),
        dop=np.array([f.dop for f in fixes]),
        residual_rms_rad=np.full(count, math.nan),
        iterations=np.array([f.iterations for f in fixes], dtype=np.int64),
        used=np.array([flags(f.used_ids) for f in fixes]).reshape(count, leds),
        rejected=np.array([flags(f.rejected_ids) for f in fixes]).reshape(count, leds),
        rotations=None,
        method=_METHOD,
        times_s=times,
        alternatives=tuple(f.alternatives for f in fixes),
    )
