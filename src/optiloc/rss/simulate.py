"""Simulated RSS readings: the model's prediction at known poses, with its noise."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from optiloc.beacons import BeaconMap
from optiloc.errors import InputError
from optiloc.rss.measurements import RssEpoch
from optiloc.rss.model import RssModel, rss_prediction

__all__ = ["simulate_rss"]


def simulate_rss(
    beacons: BeaconMap,
    positions_m: ArrayLike,
    model: RssModel | None = None,
    *,
    normals: ArrayLike | None = None,
    times_s: Sequence[float] | None = None,
    rng: int | np.random.Generator = 0,
    noise: bool = True,
) -> list[RssEpoch]:
    """One epoch of readings per receiver position, with the truth.

    Parameters
    ----------
    beacons : BeaconMap
        The LEDs (facing down) [m].
    positions_m : array_like, shape (P, 3)
        Receiver positions [m].
    model : RssModel, optional
        Gains (1 each if it has none), orders, noise, saturation; default :class:`RssModel`.
    normals : array_like, shape (P, 3) or (3,), optional
        Receiver normals (default level; stored in the epochs when given).
    times_s : sequence of float, optional
        Epoch times (default 0, 1, 2 ... s).
    rng : int or Generator
        Seed or generator of the noise.
    noise : bool
        Add the model's noise (Gaussian, ``model.sigma`` of the prediction; readings clipped at 0
        and at the saturation).

    Returns
    -------
    list of RssEpoch
        Every LED of the map in each epoch: 0 where it is out of view.
    """
    chosen = model or RssModel()
    positions = np.atleast_2d(np.asarray(positions_m, dtype=np.float64))
    if positions.ndim != 2 or positions.shape[1] != 3 or not np.all(np.isfinite(positions)):
        raise InputError(f"receiver positions must be finite (P, 3), got shape {positions.shape}")
    gains, orders = chosen.parameters(beacons.ids)
    up = np.array([0.0, 0.0, 1.0])
    given = None if normals is None else np.broadcast_to(np.asarray(normals, dtype=np.float64), positions.shape)
    unit = up if given is None else given / np.linalg.norm(given, axis=1, keepdims=True)
    predicted = rss_prediction(
        beacons.positions, positions, np.ones(len(beacons)) if gains is None else gains, orders,
        detector_order=chosen.detector_order, normals=unit, half_fov_rad=chosen.half_fov_rad,
    )  # fmt: skip
    readings = predicted
    if noise:
        generator = np.random.default_rng(rng)
        readings = np.clip(predicted + generator.standard_normal(predicted.shape) * chosen.sigma(predicted), 0.0, None)
        readings = np.where(predicted > 0.0, readings, 0.0)  # out of view stays dark: no noise floor modelled
    if chosen.saturation is not None:
        readings = np.minimum(readings, chosen.saturation)
    times = np.arange(len(positions), dtype=np.float64) if times_s is None else np.asarray(times_s, dtype=np.float64)
    return [
        RssEpoch(
            beacons.ids,
            readings[k],
            np.full(len(beacons), np.nan),
            float(times[k]),
            None if given is None else given[k],
            positions[k],
        )
        for k in range(len(positions))
    ]
