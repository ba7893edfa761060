"""The rolling-shutter decoder (beyond the papers; what smartphone systems use): one photo is enough.

A rolling shutter reads the sensor row by row, ``row_rate`` rows per second, so a beacon modulated at
``f`` paints stripes across its spot with a spatial frequency of ``f / row_rate`` cycles per row. The
decoder takes the spot's profile along the readout direction, divides out the spot's own brightness
envelope (a Gaussian fitted to the profile), finds the stripe frequency by a zero-padded FFT with
parabolic interpolation of the peak, and names the nearest identifier within a tolerance. With fewer
than ``min_stripes`` periods across the spot the frequency cannot be measured well enough and the
answer is ``unknown``; so it is when the stripe peak does not stand out of the spectrum's noise (a
CFAR test on the profile's spectrum: noise alone, or an unmodulated spot, never names a beacon but
with probability ``false_alarm``). It reports the frequency, the residual to the identifier, the
number of stripes it saw and the peak's SNR.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optiloc._validate import positive
from optiloc.errors import InputError
from optiloc.ids.temporal import DecodeStatus

__all__ = ["StripeDecode", "StripeMeasure", "decode_stripes", "measure_stripes", "stripe_profile", "stripe_spot"]

FloatArray = NDArray[np.float64]
_PAD = 16
"""Zero-padding factor of the stripe FFT."""
MIN_STRIPE_DEPTH = 0.02
"""Shallowest stripes read as a beacon's: 2 % of the spot's brightness (identifiers swing 20-100 %)."""
_SUBHARMONIC_POWER = 0.25
"""A peak at a half or a third of the strongest is the fundamental only with at least this share of its
power (a square wave's fundamental has more than its harmonics: ``sin(pi d)`` against ``sin(2 pi d) / 2``)."""
_IN_BAND_NOISE = 2.0
"""In the stripe band the envelope-normalised profile's spectrum is about twice as noisy as its median
says (measured on noise-only patches and unmodulated spots: 99.9th percentile of the peak ratio 11.3
to 11.7 dB); the detection threshold scales by it."""


def stripe_profile(patch: ArrayLike, readout: str = "rows") -> FloatArray:
    """The spot's brightness along the readout direction: rows (summed over columns) or columns."""
    image = np.asarray(patch, dtype=np.float64)
    if image.ndim == 3:
        image = image.sum(axis=-1)
    if image.ndim != 2:
        raise InputError(f"patch: expected a 2-D image (or image x colours), got shape {np.shape(patch)}")
    if readout not in ("rows", "columns"):
        raise InputError(f"readout: expected 'rows' or 'columns', got {readout!r}")
    return np.asarray(image.sum(axis=1) if readout == "rows" else image.sum(axis=0))


@dataclass(frozen=True)
class StripeDecode:
    """One rolling-shutter decode."""

    status: DecodeStatus
    beacon_id: str | None
    frequency_hz: float
    """Measured modulation frequency [Hz] (NaN without stripes)."""
    residual_hz: float
    """Measured minus the named identifier's frequency [Hz] (NaN without a name)."""
    stripes: float
    """Stripe periods across the spot (its width at 10 % of the peak)."""
    snr_db: float = math.nan
    """Stripe peak over the mean noise of the profile's spectrum [dB]."""


@dataclass(frozen=True)
class StripeMeasure:
    """The stripe frequency of one spot, before it is named."""

    detected: bool
    """A stripe peak stands out of the profile's noise (the CFAR test)."""
    frequency_hz: float
    """Measured modulation frequency at the given row rate [Hz] (NaN without a profile to measure)."""
    stripes: float
    """Stripe periods across the spot (its extent at 10 % of the peak)."""
    extent_rows: int
    """The spot's extent along the readout direction [rows]."""
    snr_db: float = math.nan
    depth: float = math.nan
    """Amplitude of the stripe tone relative to the spot's envelope (1: a full sine swing)."""


def measure_stripes(
    patch: ArrayLike,
    row_rate_hz: float,
    band_hz: tuple[float, float],
    *,
    readout: str = "rows",
    background: float = 0.0,
    false_alarm: float = 1e-3,
    min_depth: float = MIN_STRIPE_DEPTH,
) -> StripeMeasure:
    """The stripe frequency of a spot, searched in ``band_hz`` [Hz].

    The profile along the readout direction is divided by its brightness envelope (a Gaussian fitted to
    its log); the strongest peak of its zero-padded spectrum in the band is refined by a parabola. A
    square wave (PWM) also puts harmonics in the band: the fundamental is the lowest frequency whose
    peak passes the detection test at a half or a third of the strongest, so a harmonic is never read
    as another beacon. Stripes shallower than ``min_depth`` (relative to the envelope) are not a beacon's:
    the edges of a flat, clipped window leak a faint tone into any band, far below an LED's modulation.
    """
    rate = positive(row_rate_hz, "row_rate_hz [1/s]")
    if not 0.0 < false_alarm < 1.0:
        raise InputError(f"false_alarm must be in (0, 1), got {false_alarm!r}")
    low, high = (float(v) for v in band_hz)
    if not 0 < low < high:
        raise InputError(f"band_hz: expected 0 < low < high, got {band_hz}")
    profile = stripe_profile(np.asarray(patch, dtype=np.float64) - background, readout)
    if not np.all(np.isfinite(profile)):
        raise InputError("patch: NaN or infinite pixels")
    peak = float(profile.max())
    support = np.flatnonzero(profile > 0.1 * peak) if peak > 0 else np.array([], dtype=np.intp)
    if len(support) < 6:
        return StripeMeasure(False, math.nan, 0.0, len(support))
    rows = np.arange(support[0], support[-1] + 1)
    values = profile[rows]
    # envelope: a Gaussian, by a weighted quadratic fit of the log profile
    weights = np.clip(values, 1e-12, None)
    coefficients = np.polyfit(rows, np.log(weights), 2, w=np.sqrt(weights / weights.max()))
    envelope = np.exp(np.polyval(coefficients, rows))
    modulation = values / envelope - 1.0  # relative: the stripes' depth, whatever the spot's brightness
    modulation = (modulation - modulation.mean()) * np.hanning(len(rows))
    size = _PAD * max(len(rows), 64)  # a fine frequency grid even for small spots
    spectrum = np.abs(np.fft.rfft(modulation, n=size)) ** 2
    cycles = np.fft.rfftfreq(size)  # cycles per row
    usable = cycles >= 1.0 / len(rows)  # at least one stripe period across the spot
    band = usable & (cycles * rate >= low) & (cycles * rate <= high)
    extent = len(rows)
    if not band.any():
        return StripeMeasure(False, math.nan, 0.0, extent)
    index = int(np.flatnonzero(band)[np.argmax(spectrum[band])])
    # the noise: the spectrum's median away from the peak (an exponential's median is ln 2 of its mean)
    reference = usable & (np.abs(np.arange(len(spectrum)) - index) > 2 * _PAD)
    if np.count_nonzero(reference) < 4 * _PAD:
        return StripeMeasure(False, math.nan, 0.0, extent)
    noise = float(np.median(spectrum[reference])) / math.log(2.0)
    independent = max(np.count_nonzero(band) / _PAD, 1.0)  # zero padding: _PAD bins per independent one
    level = _IN_BAND_NOISE * -math.log(false_alarm / independent) * noise
    snr = float(spectrum[index] / noise) if noise > 0 else math.inf
    if not spectrum[index] >= level:  # no stripes stand out of the noise
        return StripeMeasure(False, math.nan, 0.0, extent, _db(snr))
    for divisor in (3, 2):  # the lowest sub-harmonic that passes the test is the fundamental
        centre = round(index / divisor)
        lo, hi = max(centre - _PAD, 0), min(centre + _PAD + 1, len(spectrum))
        candidate = lo + int(np.argmax(spectrum[lo:hi]))
        # a PWM's fundamental is stronger than any harmonic at duty cycles of 20-80 %: a sub-harmonic
        # far weaker than the peak is the envelope's leakage, not a fundamental
        strong = spectrum[candidate] >= max(level, _SUBHARMONIC_POWER * spectrum[index])
        if band[candidate] and strong and lo < candidate < hi - 1:
            index = candidate
            break
    if 0 < index < len(spectrum) - 1:
        # a parabola through the log powers: exact for a Gaussian peak, close for the Hann main lobe
        left, middle, right = np.log(spectrum[index - 1 : index + 2] + 1e-300)
        offset = 0.5 * (left - right) / (left - 2 * middle + right) if left - 2 * middle + right < 0 else 0.0
    else:
        offset = 0.0
    measured = (index + offset) / size * rate
    depth = 2.0 * math.sqrt(float(spectrum[index])) / float(np.hanning(len(rows)).sum())
    return StripeMeasure(
        depth >= min_depth, measured, measured / rate * extent, extent, _db(float(spectrum[index] / noise)), depth
    )


def decode_stripes(
    patch: ArrayLike,
    row_rate_hz: float,
    identifiers: dict[float, str],
    *,
    readout: str = "rows",
    tolerance_hz: float | None = None,
    min_stripes: float = 2.0,
    background: float = 0.0,
    false_alarm: float = 1e-3,
) -> StripeDecode:
    """Identify a beacon from the stripes in its spot.

    Parameters
    ----------
    patch : array_like, shape (rows, columns) or (rows, columns, colours)
        The spot and a margin around it.
    row_rate_hz : float
        Rows (or columns) read per second [1/s].
    identifiers : dict
        Identifier frequency [Hz] -> beacon id.
    tolerance_hz : float, optional
        Largest accepted distance to an identifier; default a third of the closest spacing of two
        identifiers.
    min_stripes : float
        Fewest stripe periods across the spot (its 10 %-of-peak extent) for a decision.
    background : float
        Level to subtract from the patch before profiling.
    false_alarm : float
        Probability that a patch without stripes (noise only, or an unmodulated spot) shows a peak
        above the detection threshold; below it the answer is ``unknown``.

    Notes
    -----
    Beyond the papers. The frequency is :func:`measure_stripes`' over half the lowest to 1.5 times the
    highest identifier. The stripe test is a CFAR test in the spirit of Finn and Johnson [1]_: the noise
    level comes from the profile's own spectrum (its median away from the peak), the threshold from the
    exponential tail of a noise bin, ``-ln(false_alarm / bins)``, scaled by :data:`_IN_BAND_NOISE`. The
    profile is Hann-windowed (Harris [2]_) before the zero-padded FFT.

    References
    ----------
    .. [1] H. M. Finn and R. S. Johnson, "Adaptive detection mode with threshold control as a function of
       spatially sampled clutter-level estimates," *RCA Rev.*, vol. 29, no. 3, pp. 414-464, 1968.
    .. [2] F. J. Harris, "On the use of windows for harmonic analysis with the discrete Fourier transform,"
       *Proc. IEEE*, vol. 66, no. 1, pp. 51-83, Jan. 1978. https://doi.org/10.1109/PROC.1978.10837
    """
    if not identifiers:
        raise InputError("identifiers: need at least one frequency")
    frequencies = np.array(sorted(identifiers))
    spacing = float(np.min(np.diff(frequencies))) if len(frequencies) > 1 else float(frequencies[0])
    tolerance = spacing / 3.0 if tolerance_hz is None else positive(tolerance_hz, "tolerance_hz [Hz]")
    found = measure_stripes(
        patch, row_rate_hz, (0.5 * frequencies.min(), 1.5 * frequencies.max()), readout=readout,
        background=background, false_alarm=false_alarm,
    )  # fmt: skip
    if not found.detected:
        return StripeDecode(DecodeStatus.UNKNOWN, None, math.nan, math.nan, 0.0, found.snr_db)
    measured, stripes = found.frequency_hz, found.stripes
    close = np.flatnonzero(np.abs(frequencies - measured) <= tolerance)
    if stripes < min_stripes or len(close) == 0:  # too few periods to measure a frequency, or no identifier
        return StripeDecode(DecodeStatus.UNKNOWN, None, measured, math.nan, stripes, found.snr_db)
    if len(close) > 1:
        return StripeDecode(DecodeStatus.AMBIGUOUS, None, measured, math.nan, stripes, found.snr_db)
    nearest = float(frequencies[close[0]])
    return StripeDecode(DecodeStatus.OK, identifiers[nearest], measured, measured - nearest, stripes, found.snr_db)


def _db(ratio: float) -> float:
    return 10.0 * math.log10(ratio) if ratio > 0 else -math.inf


def stripe_spot(
    shape: tuple[int, int],
    centre_px: tuple[float, float],
    sigma_px: float,
    frequency_hz: float,
    row_rate_hz: float,
    *,
    modulation: float = 0.8,
    peak: float = 200.0,
    noise_sigma: float = 2.0,
    phase_rad: float = 0.0,
    rng: np.random.Generator | int | None = None,
) -> FloatArray:
    """A synthetic rolling-shutter spot: a Gaussian PSF whose rows are lit at ``1 + m cos(2 pi f t_row +
    phase)``, ``t_row = row / row_rate``, plus Gaussian noise (for tests and the ROC analysis; the
    scene renderer draws the real thing)."""
    generator = np.random.default_rng(rng)
    rows, columns = np.mgrid[0 : shape[0], 0 : shape[1]].astype(np.float64)
    u0, v0 = centre_px
    envelope = np.exp(-((columns - u0) ** 2 + (rows - v0) ** 2) / (2.0 * sigma_px**2))
    light = 1.0 + modulation * np.cos(2.0 * math.pi * frequency_hz * rows / row_rate_hz + phase_rad)
    # / (1 + m): the brightest stripe at the spot's centre reaches ``peak``
    return np.asarray(peak * envelope * light / (1.0 + modulation) + generator.normal(0.0, noise_sigma, size=shape))
