"""Calibrating the RSS model from reference points: readings taken where the receiver's position is known.

Each LED's gain ``G_i`` and Lambertian order ``m_i``, and the receiver's own order ``k``, are fitted
by least squares on the readings' logarithms (the noise of a photodiode's tone amplitude is close to
a fixed share of it indoors, where shot noise of the ambient light dominates), with their standard
errors from the fit's Jacobian and its residuals. A parameter the reference points do not
constrain is named, not guessed: with level receivers under LEDs facing down ``cos psi = cos phi``
at every point, so the LEDs' orders and the detector's order are seen only as their sums.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from optiloc.beacons import BeaconMap
from optiloc.errors import InputError
from optiloc.rss.measurements import RssEpoch
from optiloc.rss.model import RssModel, log_cosines, log_unit_prediction, tilted_normals

__all__ = ["CALIBRATION_PARAMETERS", "Calibration", "calibrate_model"]

FloatArray = NDArray[np.float64]
CALIBRATION_PARAMETERS = ("gain", "order", "detector_order")
"""What :func:`calibrate_model` can fit: each LED's gain and order, the receiver's order."""
_UNCONSTRAINED = 1e-7
"""Singular value, relative to the largest of the column-normalised Jacobian, below which a direction
in parameter space is not constrained by the points."""


@dataclass(frozen=True)
class Calibration:
    """A fitted RSS model and how well it fits.

    Attributes
    ----------
    model : RssModel
        Gains, orders and their standard errors; ``relative_sigma`` the fit's residual scatter.
    ids : tuple of str
        The LEDs calibrated.
    readings : int
        Readings used.
    residual_rms : float
        RMS of ``log(RSS / prediction)`` (a relative error).
    residual_rms_per_led : dict of str to float
        The same per LED.
    max_residual : float
        Largest ``|log(RSS / prediction)|``.
    uncalibrated : tuple of str
        LEDs of the map without a usable reading (not in the model).
    """

    model: RssModel
    ids: tuple[str, ...]
    readings: int
    residual_rms: float
    residual_rms_per_led: dict[str, float]
    max_residual: float
    uncalibrated: tuple[str, ...] = ()

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: per LED its gain, order, their standard errors and residual RMS; the detector
        order, the readings and the residuals."""
        model = self.model
        gains = model.gains or {}
        return {
            "readings": self.readings,
            "residual_rms_relative": self.residual_rms,
            "max_residual_relative": self.max_residual,
            "detector_order": model.detector_order,
            "detector_order_sigma": model.detector_order_sigma,
            "uncalibrated": list(self.uncalibrated),
            "leds": [
                {
                    "id": led,
                    "gain": gains.get(led, math.nan),
                    "gain_sigma": model.gain_sigmas.get(led, math.nan),
                    "order": model.orders.get(led, model.default_order),
                    "order_sigma": model.order_sigmas.get(led, math.nan),
                    "residual_rms_relative": self.residual_rms_per_led[led],
                }
                for led in self.ids
            ],
        }


def _names(ids: Sequence[str], fit: Sequence[str]) -> list[str]:
    names = [f"gain of {led}" for led in ids]
    if "order" in fit:
        names += [f"order of {led}" for led in ids]
    if "detector_order" in fit:
        names.append("detector order")
    return names


def calibrate_model(
    epochs: Sequence[RssEpoch],
    beacons: BeaconMap,
    *,
    fit: Sequence[str] = ("gain", "order"),
    start: RssModel | None = None,
) -> Calibration:
    """Fit the RSS model to readings at known positions.

    Parameters
    ----------
    epochs : sequence of RssEpoch
        Reference readings, each with ``truth_m`` (and its normal, level if none).
    beacons : BeaconMap
        The LEDs' positions [m]; readings of LEDs not in it are an error.
    fit : sequence of {"gain", "order", "detector_order"}
        What to fit (``gain`` always); the rest is taken from ``start``.
    start : RssModel, optional
        Starting values and the parameters not fitted (default: order 1, detector order 1).

    Returns
    -------
    Calibration

    Raises
    ------
    InputError
        A reference without truth, an LED without readings, readings of 0 only, or parameters the
        points do not constrain (naming them, with what would).

    Notes
    -----
    Least squares on ``log RSS_ij - log(G_i (m_i + 1) / (2 pi d^2) cos^m_i(psi) cos^k(phi))`` over the
    readings (paper 002 [1]_ eq. (2) with a detector order, :func:`optiloc.rss.rss_prediction`), by
    :func:`scipy.optimize.least_squares`; the standard errors are ``s^2 (J^T J)^-1`` with ``s^2`` the
    residuals' variance. Weighting each reading by its own ``sigma``, where the file gives one,
    turns the relative residual into ``log`` units with ``sigma / RSS``.

    References
    ----------
    .. [1] X. Zhao and J. Lin, "An algorithm for indoor photo diode-based visible light positioning" (venue,
       year and DOI not verified).
    """
    from scipy.optimize import least_squares  # here: importing optiloc.solve should not load scipy.optimize

    unknown = sorted(set(fit) - set(CALIBRATION_PARAMETERS))
    if unknown or "gain" not in fit:
        raise InputError(f"fit: expected gain plus any of order, detector_order; got {', '.join(fit)}")
    base = start or RssModel()
    rows: list[tuple[int, int, FloatArray, FloatArray, float, float]] = []  # epoch, LED row, truth, normal, rss, w
    for number, epoch in enumerate(epochs):
        if epoch.truth_m is None:
            raise InputError(f"reference epoch {number + 1} (t = {epoch.time_s:g} s) has no truth x_m,y_m,z_m")
        normal = np.array([0.0, 0.0, 1.0]) if epoch.normal is None else epoch.normal
        for led, value, sigma in zip(epoch.ids, epoch.rss, epoch.sigma, strict=True):
            if led not in beacons.row_of:
                raise InputError(f"reference epoch {number + 1}: LED {led!r} is not in the beacon map")
            if value <= 0.0 or (base.saturation is not None and value >= base.saturation):
                continue  # dark or clipped: no information on the gain
            weight = value / sigma if np.isfinite(sigma) else 1.0  # 1 / (relative sigma); 1 unweighted
            rows.append((number, beacons.row_of[led], epoch.truth_m, normal, float(value), float(weight)))
    if not rows:
        raise InputError("no usable reference readings (all dark, saturated or none)")
    led_rows = sorted({row[1] for row in rows})
    ids = tuple(beacons.ids[r] for r in led_rows)
    column = {r: k for k, r in enumerate(led_rows)}
    index = np.array([column[row[1]] for row in rows])
    truth = np.array([row[2] for row in rows])
    normals = np.array([row[3] for row in rows])
    if np.any(normals[:, 2] <= 0.05):
        raise InputError("a reference receiver's normal must face the ceiling (nz > 0.05)")
    tilt = normals[:, :2] / normals[:, 2:3]
    log_rss = np.log([row[4] for row in rows])
    weights = np.array([row[5] for row in rows])
    count = len(ids)
    fit_orders, fit_detector = "order" in fit, "detector_order" in fit
    names = _names(ids, fit)

    fixed_orders = np.array([base.orders.get(i, base.default_order) for i in ids])

    def unpack(theta: FloatArray) -> tuple[FloatArray, FloatArray, float]:
        log_gain = theta[:count]
        orders = theta[count : 2 * count] if fit_orders else fixed_orders
        detector = float(theta[-1]) if fit_detector else base.detector_order
        return log_gain, orders, detector

    # every reading's geometry against every LED once (the positions are known), then its own LED's
    distance, _, _, _, logs = log_cosines(beacons.positions[led_rows], truth, tilted_normals(tilt))
    pick = (np.arange(len(rows)), index)
    distance, logs = distance[pick], logs[(slice(None), *pick)]

    def terms(theta: FloatArray) -> tuple[FloatArray, FloatArray]:
        log_gain, orders, detector = unpack(theta)
        m = orders[index]
        predicted = log_gain[index] + log_unit_prediction(m, detector, distance, logs)
        residual = (log_rss - predicted) * weights
        jacobian = np.zeros((len(rows), len(theta)))
        jacobian[pick] = -weights
        if fit_orders:
            jacobian[np.arange(len(rows)), count + index] = -(1.0 / (m + 1.0) + logs[0]) * weights
        if fit_detector:
            jacobian[:, -1] = -logs[1] * weights
        return residual, jacobian

    readings_per_led = np.bincount(index, minlength=count)
    per_led = 1 + fit_orders
    short = [ids[k] for k in range(count) if readings_per_led[k] < per_led]
    if short:
        raise InputError(f"LED {', '.join(short)}: {per_led} or more readings needed to fit {', '.join(fit)}")
    theta0 = np.concatenate(
        [
            np.zeros(count),
            fixed_orders if fit_orders else np.empty(0),
            np.array([base.detector_order]) if fit_detector else np.empty(0),
        ]
    )
    # each gain's start: the median of its readings over the unit-gain prediction (in logs)
    residual0, _ = terms(theta0)
    theta0[:count] = [np.median(residual0[index == k] / weights[index == k]) for k in range(count)]
    _check_constrained(terms(theta0)[1], names)
    lower = np.concatenate([np.full(count, -np.inf), np.zeros(len(theta0) - count)])
    upper = np.concatenate([np.full(count, np.inf), np.full(len(theta0) - count, 100.0)])

    def residuals(theta: FloatArray) -> FloatArray:
        return terms(theta)[0]

    def jacobian_of(theta: FloatArray) -> FloatArray:
        return terms(theta)[1]

    result = least_squares(residuals, theta0, jac=jacobian_of, bounds=(lower, upper), x_scale="jac")
    residual, jacobian = terms(result.x)
    _check_constrained(jacobian, names)
    dof = len(rows) - len(result.x)
    variance = float(residual @ residual) / dof if dof > 0 else math.nan
    covariance = np.linalg.inv(jacobian.T @ jacobian) * variance
    errors = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    log_gain, orders, detector = unpack(result.x)
    gains = np.exp(log_gain)
    relative = residual / weights  # log(RSS / prediction): the relative error of each reading
    model = RssModel(
        gains=dict(zip(ids, gains.tolist(), strict=True)),
        orders=dict(zip(ids, orders.tolist(), strict=True)),
        default_order=base.default_order,
        detector_order=detector,
        half_fov_rad=base.half_fov_rad,
        relative_sigma=float(math.sqrt(variance)) if math.isfinite(variance) else base.relative_sigma,
        absolute_sigma=base.absolute_sigma,
        saturation=base.saturation,
        gain_sigmas=dict(zip(ids, (gains * errors[:count]).tolist(), strict=True)),  # d G = G d log G
        order_sigmas=dict(zip(ids, errors[count : 2 * count].tolist(), strict=True)) if fit_orders else {},
        detector_order_sigma=float(errors[-1]) if fit_detector else math.nan,
    )
    per_led_rms = {ids[k]: float(np.sqrt(np.mean(relative[index == k] ** 2))) for k in range(count)}
    return Calibration(
        model, ids, len(rows), float(np.sqrt(np.mean(relative**2))), per_led_rms, float(np.max(np.abs(relative))),
        tuple(led for led in beacons.ids if led not in ids),
    )  # fmt: skip


def _check_constrained(jacobian: FloatArray, names: Sequence[str]) -> None:
    """:class:`InputError` naming the parameters the readings do not separate, with what would."""
    if len(jacobian) < jacobian.shape[1]:
        raise InputError(f"{len(jacobian)} readings for {jacobian.shape[1]} parameters: take more reference points")
    norms = np.linalg.norm(jacobian, axis=0)
    dead = [names[int(k)] for k in np.flatnonzero(norms == 0.0)]
    if dead:
        raise InputError(f"the reference points do not constrain the {', '.join(dead)}")
    _, singular, right = np.linalg.svd(jacobian / norms, full_matrices=False)
    if singular[-1] > _UNCONSTRAINED * singular[0]:
        return
    direction = right[-1]
    involved = [names[int(k)] for k in np.flatnonzero(np.abs(direction) > 0.1 * np.abs(direction).max())]
    hint = (
        " (level receivers see the orders only as sums: tilt some, or fit fewer parameters)"
        if any("order" in name for name in involved)
        else " (spread the reference points)"
    )
    raise InputError(f"the reference points do not constrain {_listing(involved)} separately{hint}")


def _listing(names: Sequence[str]) -> str:
    """Parameter names, those of many LEDs counted: ``the gains of 6 LEDs and the detector order``."""
    groups: dict[str, list[str]] = {}
    for name in names:
        kind, _, led = name.partition(" of ")
        groups.setdefault(kind, []).append(led)
    parts = []
    for kind, leds in groups.items():
        if not leds[0]:
            parts.append(f"the {kind}")
        elif len(leds) <= 2:
            parts.append(f"the {kind} of {' and '.join(leds)}")
        else:
            parts.append(f"the {kind}s of {len(leds)} LEDs")
    return ", ".join(parts[:-1]) + (" and " if len(parts) > 1 else "") + parts[-1]
