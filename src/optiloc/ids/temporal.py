"""The temporal decoder (global shutter, paper 000's method): a spot's intensity over a window of frames
-> which identifier aliases are present on each colour -> which beacon.

Per colour channel: remove the mean and linear trend, apply a Hann window, FFT. The noise power is
estimated from the bins that carry no identifier (nor DC, nor ``fps/2``), so the test adapts to the
spot's own noise (cell-averaging CFAR, :func:`cfar_level`). An identifier is *present* when its bin
exceeds the level noise alone crosses with probability ``false_alarm`` (1e-6), *absent* below the level
it crosses with probability 1e-3, and *uncertain* between. Uncertain bins are tried both ways against
the code table: one matching code names the beacon (not ``confident``) if at least one bin is clearly
present, several make it ``ambiguous``, none ``unknown``. A decode is ``confident`` when every bin is at
least 3 dB clear of both levels. Never a guess.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optiloc.errors import InputError
from optiloc.ids.codes import Code
from optiloc.ids.planner import Plan

__all__ = [
    "ABSENT_FALSE_ALARM",
    "DEFAULT_FALSE_ALARM",
    "Decode",
    "DecodeStatus",
    "decode_series",
    "noise_bins",
    "simulate_series",
]

DEFAULT_FALSE_ALARM = 1e-6
"""Probability that noise alone crosses the detection threshold in one bin."""
ABSENT_FALSE_ALARM = 1e-3
"""Probability that noise alone rises above the absent level (the bin is then uncertain)."""
_WINDOW_CORRELATION = 2.0
"""Hann-windowed bins are correlated with their neighbours: the noise estimate has about half as many
independent samples as bins."""

FloatArray = NDArray[np.float64]


class DecodeStatus(StrEnum):
    """Outcome of one decode."""

    OK = "ok"
    UNKNOWN = "unknown"
    AMBIGUOUS = "ambiguous"


@dataclass(frozen=True)
class Decode:
    """One decode: the beacon, or why not.

    Attributes
    ----------
    status : DecodeStatus
    beacon_id : str or None
        Set only for ``ok``.
    detected : tuple of tuple of float
        Frequencies judged present, per colour.
    margin_db : float
        Smallest distance of any identifier bin from the nearer of the two levels [dB]: how clear
        the decisions were (``confident`` at 3 dB or more, with no uncertain bin).
    snr_db : ndarray, shape (colours, identifiers)
        Bin power over noise [dB].
    """

    status: DecodeStatus
    beacon_id: str | None
    detected: tuple[tuple[float, ...], ...]
    margin_db: float
    snr_db: FloatArray

    @property
    def confident(self) -> bool:
        """An ``ok`` decode whose every bin is at least 3 dB clear of both levels (so none was
        uncertain)."""
        return self.status is DecodeStatus.OK and self.margin_db >= 3.0


def cfar_level(false_alarm: float, reference_bins: int) -> float:
    """Threshold on bin power over the estimated noise for a per-bin false-alarm probability.

    Cell-averaging CFAR: with the noise the mean of ``M`` exponential bins, ``P(ratio > a) =
    (1 + a / M)^-M``, so ``a = M (false_alarm^(-1/M) - 1)``; ``M`` is the bins over
    :data:`_WINDOW_CORRELATION`. (With the noise known exactly, ``a = -ln(false_alarm)``.)
    """
    independent = max(reference_bins / _WINDOW_CORRELATION, 1.0)
    return float(independent * (false_alarm ** (-1.0 / independent) - 1.0))


def noise_bins(plan: Plan) -> NDArray[np.intp]:
    """FFT bins the noise is estimated from: all but DC, ``fps/2`` and the identifiers (with their
    guard, and square waves' harmonics)."""
    half = plan.frames // 2
    excluded = np.zeros(half + 1, dtype=bool)
    guard = plan.guard_bins
    excluded[: guard + 1] = True
    excluded[max(half - guard, 0) :] = True
    for frequency, centre in zip(plan.frequencies, plan.alias_bins, strict=True):
        for b in (centre, *plan.harmonic_bins(frequency)):
            excluded[max(b - guard + 1, 0) : b + guard] = True
    bins = np.flatnonzero(~excluded)
    if len(bins) < 4:
        raise InputError("the plan leaves fewer than 4 bins to estimate the noise from; lengthen the window")
    return bins


def _spectrum(samples: FloatArray) -> FloatArray:
    """Power spectra ``(..., channels, bins)`` of series ``(..., frames, channels)``: detrended, Hann."""
    frames = samples.shape[-2]
    t = np.arange(frames, dtype=np.float64)
    t_centered = t - t.mean()
    mean = samples.mean(axis=-2, keepdims=True)
    slope = np.sum((samples - mean) * t_centered[:, None], axis=-2, keepdims=True) / np.sum(t_centered**2)
    residual = samples - mean - slope * t_centered[:, None]
    window = np.hanning(frames)
    transform = np.fft.rfft(residual * window[:, None], axis=-2)
    return np.asarray(np.swapaxes(np.abs(transform) ** 2, -1, -2))


def decode_series(
    samples: ArrayLike,
    plan: Plan,
    table: dict[Code, str],
    *,
    false_alarm: float = DEFAULT_FALSE_ALARM,
) -> list[Decode]:
    """Decode intensity series of spots.

    Parameters
    ----------
    samples : array_like, shape (frames, colours) or (spots, frames, colours)
        Intensity of each colour channel per frame (any units), ``plan.frames`` frames.
    plan : Plan
        The frequencies and window the beacons were planned with.
    table : dict
        Code -> beacon id (:func:`optiloc.ids.codes.code_table`).
    false_alarm : float
        Per-bin probability that noise crosses the detection threshold.

    Returns
    -------
    list of Decode
        One per spot.

    Raises
    ------
    InputError
        Wrong number of frames or colours, NaN or infinite samples (a gap in the series).
    """
    data = np.asarray(samples, dtype=np.float64)
    single = data.ndim == 2
    if single:
        data = data[None]
    if data.ndim != 3 or data.shape[1] != plan.frames or data.shape[2] != len(plan.colours):
        expected = f"([spots,] {plan.frames}, {len(plan.colours)})"
        raise InputError(f"samples: expected shape {expected} for this plan, got {np.shape(samples)}")
    if not np.all(np.isfinite(data)):
        raise InputError("samples: NaN or infinite values (a gap in the series); decode a window without gaps")
    if not 0.0 < false_alarm < 1.0:
        raise InputError(f"false_alarm must be in (0, 1), got {false_alarm!r}")
    power = _spectrum(data)  # (spots, colours, bins)
    reference = noise_bins(plan)
    noise = power[..., reference].mean(axis=-1)  # (spots, colours)
    present_level = cfar_level(false_alarm, len(reference))
    absent_level = cfar_level(max(ABSENT_FALSE_ALARM, false_alarm), len(reference))
    bins = np.array(plan.alias_bins)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = power[..., bins] / noise[..., None]  # (spots, colours, identifiers)
    ratio = np.where(np.isfinite(ratio), ratio, 0.0)  # a constant channel: nothing present
    present = ratio >= present_level
    absent = ratio < absent_level
    safe = np.maximum(ratio, 1e-300)
    margin = np.minimum(np.abs(10 * np.log10(safe / present_level)), np.abs(10 * np.log10(safe / absent_level)))
    results = []
    frequencies = np.array(plan.frequencies)
    for spot in range(len(data)):
        uncertain = ~(present[spot] | absent[spot])
        detected = tuple(tuple(float(f) for f in frequencies[present[spot, c]]) for c in range(len(plan.colours)))
        snr = 10 * np.log10(np.maximum(ratio[spot], 1e-30))
        clear = float(margin[spot].min())
        if not uncertain.any():
            code = _code_or_none(plan.colours, detected)
            beacon = table.get(code) if code is not None else None
            status = DecodeStatus.OK if beacon is not None else DecodeStatus.UNKNOWN
            results.append(Decode(status, beacon, detected, clear, snr))
            continue
        matches = {}
        cells = list(zip(*np.nonzero(uncertain), strict=True))
        for choice in itertools.product((False, True), repeat=len(cells)):
            trial = present[spot].copy()
            for (c, k), on in zip(cells, choice, strict=True):
                trial[c, k] = on
            pattern = tuple(tuple(float(f) for f in frequencies[trial[c]]) for c in range(len(plan.colours)))
            code = _code_or_none(plan.colours, pattern)
            if code is not None and code in table:
                matches[table[code]] = pattern
        if len(matches) == 1 and present[spot].any():  # no clearly present bin: no evidence of a beacon
            ((beacon, pattern),) = matches.items()
            results.append(Decode(DecodeStatus.OK, beacon, pattern, clear, snr))
        else:
            status = DecodeStatus.AMBIGUOUS if matches else DecodeStatus.UNKNOWN
            results.append(Decode(status, None, detected, clear, snr))
    return results


def _code_or_none(colours: tuple[str, ...], detected: tuple[tuple[float, ...], ...]) -> Code | None:
    if not any(detected):
        return None
    return Code(colours, detected)


def simulate_series(
    code: Code,
    plan: Plan,
    *,
    snr_db: float,
    count: int = 1,
    rng: np.random.Generator | int | None = None,
    start_s: float = 0.0,
) -> FloatArray:
    """Intensity series ``(count, frames, colours)`` of a beacon with ``code``, sampled by the plan.

    Each identifier is a sinusoid (or a square wave, per the plan) of amplitude ``A`` with a random
    phase on a DC level; white Gaussian noise of standard deviation ``sigma`` with
    ``snr_db = 10 log10(A^2 / (2 sigma^2))``: the power of one identifier's fundamental over the
    noise variance, per sample.
    """
    generator = np.random.default_rng(rng)
    times = start_s + np.arange(plan.frames) / plan.fps
    amplitude = 1.0
    sigma = amplitude / math.sqrt(2.0 * 10 ** (snr_db / 10.0))
    series = np.full((count, plan.frames, len(plan.colours)), 10.0)
    for c, frequencies in enumerate(code.frequencies):
        for f in frequencies:
            phase = generator.uniform(0, 2 * math.pi, size=(count, 1))
            argument = 2 * math.pi * f * times[None, :] + phase
            # a square wave of amplitude pi/4 has a fundamental of amplitude 1
            wave = (math.pi / 4.0) * np.sign(np.sin(argument)) if plan.waveform == "square" else np.sin(argument)
            series[:, :, c] += amplitude * wave
    return np.asarray(series + generator.normal(0.0, sigma, size=series.shape))
