"""The two-photodiode phase-TDOA receiver of paper 002 and its front end: from light to distance differences.

The receiver (:class:`TdoaReceiver`, paper 002 Fig. 1) holds two photodiodes ``R1``, ``R2`` at the
ends of a bar of length ``L`` whose azimuth ``theta`` is known (a gyro). LEDs send
``x_i(t) = P0 + P0 cos(2 pi f_i t)`` (eq. (1)); each photodiode receives the sum over LEDs with each
path's gain and delay (eq. (3)); a zero-phase band-pass filter per tone separates them (eq. (4)); the
phase difference of a tone between the two photodiodes (eq. (5)), by analytic cross-correlation or by
I/Q demodulation, gives the distance difference ``D^i = phi^i c / (2 pi f_i)`` (eq. (6)) that
:func:`optiloc.solve.tdoa.solve_tdoa` turns into a position.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal

from optiloc.channel import (
    SPEED_OF_LIGHT_M_S,
    PhotodiodeNoise,
    Room,
    lambertian_gain,
    propagation_delay,
    reflected_paths,
)
from optiloc.errors import InputError

__all__ = [
    "PhaseMethod",
    "TdoaLink",
    "TdoaReceiver",
    "band_pass",
    "check_receiver_fits",
    "measure_distance_differences",
    "measure_tone_amplitudes",
    "phase_difference",
    "receiver_ends",
    "receiver_misfit",
]

FloatArray = NDArray[np.float64]
PhaseMethod = Literal["xcorr", "iq"]
"""A phase detector: ``xcorr`` (analytic cross-correlation) or ``iq`` (I/Q demodulation)."""


@dataclass(frozen=True)
class TdoaReceiver:
    """The two-photodiode receiver of paper 002 (Fig. 1).

    Attributes
    ----------
    length_m : float
        Distance ``L`` between the photodiodes [m].
    azimuth_rad : float
        Receiver azimuth ``theta`` from the x axis, counter-clockwise [rad] (from a gyro).
    height_m : float
        Height of the receiver plane above the floor [m] (paper 002: a desk, 0.85 m).

    Notes
    -----
    Paper 002 [1]_ section 2 and Fig. 1: photodiodes ``R1`` and ``R2`` at the two ends, the azimuth
    ``theta`` counter-clockwise from the x axis (:func:`receiver_ends`).

    References
    ----------
    .. [1] X. Zhao and J. Lin, "An algorithm for indoor photo diode-based visible light positioning" (venue,
       year and DOI not verified).
    """

    length_m: float
    azimuth_rad: float
    height_m: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.length_m) and self.length_m > 0.0):
            raise InputError(f"receiver length L must be > 0 m, got {self.length_m!r}")
        for name in ("azimuth_rad", "height_m"):
            if not math.isfinite(getattr(self, name)):
                raise InputError(f"receiver {name} must be finite, got {getattr(self, name)!r}")

    @property
    def axis(self) -> FloatArray:
        """Unit vector from ``R1`` to ``R2`` in the floor plane, shape (2,)."""
        return np.array([math.cos(self.azimuth_rad), math.sin(self.azimuth_rad)])


def receiver_ends(midpoints_m: ArrayLike, receiver: TdoaReceiver) -> tuple[FloatArray, FloatArray]:
    """Photodiode positions of receivers with the given midpoints.

    Parameters
    ----------
    midpoints_m : array_like, shape (..., 2)
        Receiver midpoints ``(x, y)`` [m].
    receiver : TdoaReceiver

    Returns
    -------
    r1_m, r2_m : ndarray, shape (..., 3)
        ``R1`` and ``R2`` [m], in the receiver plane (``z`` its height).

    Notes
    -----
    Paper 002 [1]_ section 2 (Fig. 1): ``R1,2 = m -+ (L/2) (cos theta, sin theta)``.

    References
    ----------
    .. [1] X. Zhao and J. Lin, "An algorithm for indoor photo diode-based visible light positioning" (venue,
       year and DOI not verified).
    """
    mid = np.asarray(midpoints_m, dtype=np.float64)
    half = 0.5 * receiver.length_m * receiver.axis
    z = np.full((*mid.shape[:-1], 1), receiver.height_m)
    # R1 trails the midpoint along the axis, R2 leads it: D^i = d_i1 - d_i2 > 0 when R2 is nearer LED i
    return np.concatenate([mid - half, z], axis=-1), np.concatenate([mid + half, z], axis=-1)


def receiver_misfit(midpoint_m: FloatArray, receiver: TdoaReceiver, room: Room) -> str | None:
    """Why a receiver does not fit in the room's floor plan (both photodiodes must be inside).

    Parameters
    ----------
    midpoint_m : ndarray, shape (2,)
        Receiver midpoint ``(x, y)`` [m].
    receiver : TdoaReceiver
    room : Room

    Returns
    -------
    str or None
        The reason, naming the point, the room and ``L``; ``None`` when the receiver fits.
    """
    ends = np.stack(receiver_ends(midpoint_m, receiver))[:, :2]
    edge = 1e-9  # a photodiode on the wall is inside, whatever the rounding of cos and sin
    if np.all((ends >= -edge) & (ends <= np.array([room.width_m, room.depth_m]) + edge)):
        return None
    room_text = f"the {room.width_m:g} x {room.depth_m:g} m room"
    # a midpoint inside the room with an end outside: the bar crosses a wall
    outside = not (0.0 <= midpoint_m[0] <= room.width_m and 0.0 <= midpoint_m[1] <= room.depth_m)
    where = f"is outside {room_text}" if outside else f"puts a photodiode through a wall of {room_text}"
    return f"a receiver at ({midpoint_m[0]:g}, {midpoint_m[1]:g}) m {where} (L = {receiver.length_m:g} m)"


def check_receiver_fits(midpoint_m: FloatArray, receiver: TdoaReceiver, room: Room) -> None:
    """Refuse a receiver that does not fit in the room.

    Parameters
    ----------
    midpoint_m : ndarray, shape (2,)
        Receiver midpoint ``(x, y)`` [m].
    receiver : TdoaReceiver
    room : Room

    Raises
    ------
    InputError
        With :func:`receiver_misfit`'s reason, when there is one.
    """
    misfit = receiver_misfit(midpoint_m, receiver, room)
    if misfit is not None:
        raise InputError(misfit)


def _band_half_width(frequencies_hz: FloatArray) -> FloatArray:
    """Half the pass band of each tone's filter [Hz]: a fifth of the tone, at most a third of the gap to
    the nearest other tone."""
    freqs = np.asarray(frequencies_hz, dtype=np.float64)
    # the diagonal (a tone's gap to itself) is set to infinity so that the minimum is the nearest other tone
    gaps = np.abs(freqs[:, None] - freqs[None, :]) + np.diag(np.full(len(freqs), np.inf))
    nearest = gaps.min(axis=1)
    if np.any(nearest <= 0.0):
        raise InputError("every tone needs its own frequency")
    # a third of the gap on each side leaves a third of it between neighbouring pass bands
    return np.asarray(np.minimum(0.2 * freqs, nearest / 3.0))


@dataclass(frozen=True)
class TdoaLink:
    """Paper 002's transmitters, channel and sampling, for one receiver.

    Attributes
    ----------
    leds_m : ndarray, shape (n, 3)
        LED positions (ceiling, facing down) [m].
    frequencies_hz : ndarray, shape (n,)
        Each LED's tone ``f_i`` [Hz] (eq. (1)).
    receiver : TdoaReceiver
    sample_rate_hz : float
        Sampling rate of both photodiodes [Hz]; every tone's band must lie below half of it.
    duration_s : float
        Length of the sampled record [s].
    power_w : float
        ``P0`` [W]: mean and swing of each LED's optical power.
    order : float
        LEDs' Lambertian order (paper 002: 60 deg semi-angle, ``m = 1``).
    area_m2, responsivity_a_per_w : float
        Photodiode area ``A_R`` [m^2] and responsivity ``R_p`` [A/W] (eq. (2)).
    half_fov_rad : float
        Photodiode field of view (the ``rect`` of eq. (2)) [rad].
    room : Room or None
        With reflecting walls: first-order reflections added to the line of sight.
    """

    leds_m: FloatArray
    frequencies_hz: FloatArray
    receiver: TdoaReceiver
    sample_rate_hz: float = 20e6
    duration_s: float = 0.5e-3
    power_w: float = 1.0
    order: float = 1.0
    area_m2: float = 1e-4
    responsivity_a_per_w: float = 0.54
    half_fov_rad: float = math.pi / 2
    room: Room | None = None
    # the paths of the last few receiver points: with walls each is thousands of patches, and one
    # measurement asks for them several times (signals, noise, bounds)
    _recent_paths: dict[bytes, tuple[FloatArray, FloatArray]] = field(
        default_factory=dict, init=False, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        leds = np.asarray(self.leds_m, dtype=np.float64)
        freqs = np.asarray(self.frequencies_hz, dtype=np.float64).reshape(-1)
        if leds.ndim != 2 or leds.shape[1] != 3 or len(leds) != len(freqs) or len(leds) < 2:
            raise InputError("TDOA link: give (n >= 2, 3) LED positions and one frequency per LED")
        if not (np.all(np.isfinite(leds)) and np.all(np.isfinite(freqs))):
            raise InputError("TDOA link: LED positions and frequencies must be finite")
        if not (self.sample_rate_hz > 0.0 and self.duration_s > 0.0 and self.power_w > 0.0):
            raise InputError("TDOA link: sample rate, duration and power must be > 0")
        half_band = _band_half_width(freqs)
        if np.any(freqs - half_band <= 0.0) or np.any(freqs + half_band >= self.sample_rate_hz / 2.0):
            raise InputError(
                f"TDOA link: tones {', '.join(f'{f:g}' for f in freqs)} Hz and their bands must lie in "
                f"(0, {self.sample_rate_hz / 2:g}) Hz, below half the {self.sample_rate_hz:g} Hz sample rate"
            )
        # |phi| = 2 pi f |D| / c with |D| < L stays inside (-pi, pi) only for f < c / 2L
        wrap = SPEED_OF_LIGHT_M_S / (2.0 * self.receiver.length_m)
        if np.any(freqs >= wrap):
            raise InputError(
                f"TDOA link: tones at or above c / 2L = {wrap:.4g} Hz wrap their phase difference "
                f"(|D| < L = {self.receiver.length_m:g} m needs f < c / 2L)"
            )
        # the detectors drop a tenth of the record at each end (filter transients): keep enough cycles
        cycles = freqs.min() * self.duration_s
        if cycles < 50:
            raise InputError(
                f"TDOA link: {self.duration_s:g} s holds {cycles:.3g} cycles of the lowest tone; need >= 50"
            )
        if np.any(leds[:, 2] <= self.receiver.height_m):
            raise InputError("TDOA link: every LED must be above the receiver plane")
        if self.room is not None and np.any(~self.room.contains(leds)):
            raise InputError("TDOA link: an LED lies outside the room")
        # a frozen dataclass: store the checked arrays in place of what was given
        object.__setattr__(self, "leds_m", leds)
        object.__setattr__(self, "frequencies_hz", freqs)

    @property
    def times_s(self) -> FloatArray:
        """Sample times [s]."""
        return np.arange(round(self.duration_s * self.sample_rate_hz)) / self.sample_rate_hz

    def paths(self, midpoint_m: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Every path from each LED to each photodiode: the line of sight first, then (with a room) each
        wall patch's reflection.

        Parameters
        ----------
        midpoint_m : array_like, shape (2,)
            Receiver midpoint ``(x, y)`` [m].

        Returns
        -------
        gains_a_per_w : ndarray, shape (n, 2, p)
            Gain of each path [A/W] (channel gain times the responsivity ``R_p``).
        delays_s : ndarray, shape (n, 2, p)
            Delay of each path [s].

        Notes
        -----
        The line of sight is paper 002 [1]_ eq. (2) (the gains ``h`` and delays ``tau`` of its eq. (3));
        the reflections, which the paper neglects, are :func:`optiloc.channel.reflected_paths`.

        References
        ----------
        .. [1] X. Zhao and J. Lin, "An algorithm for indoor photo diode-based visible light positioning" (venue,
           year and DOI not verified).
        """
        mid = np.asarray(midpoint_m, dtype=np.float64).reshape(2)
        if self.room is not None:  # without walls any midpoint is allowed
            check_receiver_fits(mid, self.receiver, self.room)
        return self.paths_at(np.stack(receiver_ends(mid, self.receiver)))

    def paths_at(self, points_m: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """:meth:`paths` to photodiodes (level, this link's) at any points ``(m, 3)`` [m]: gains [A/W] and
        delays [s], each ``(n, m, p)``."""
        points = np.asarray(points_m, dtype=np.float64).reshape(-1, 3)
        recent = self._recent_paths
        key = points.tobytes()
        if key not in recent:
            if len(recent) >= 8:
                recent.pop(next(iter(recent)))  # the oldest
            recent[key] = self._paths_at(points)
        gains, delays = recent[key]
        return gains.copy(), delays.copy()

    def _paths_at(self, points: FloatArray) -> tuple[FloatArray, FloatArray]:
        scale = self.responsivity_a_per_w
        # LEDs (n, 1, 3) against photodiodes (1, m, 3); the last axis of length 1 is the one path of sight
        los = lambertian_gain(
            self.leds_m[:, None, :], points[None], order=self.order, area_m2=self.area_m2,
            half_fov_rad=self.half_fov_rad,
        )[..., None] * scale  # fmt: skip
        delay = propagation_delay(self.leds_m[:, None, :], points[None])[..., None]
        if self.room is None:
            return np.asarray(los), np.asarray(delay)
        gains, delays = reflected_paths(
            self.leds_m, points, self.room, order=self.order, area_m2=self.area_m2, half_fov_rad=self.half_fov_rad
        )
        return np.concatenate([los, gains * scale], axis=-1), np.concatenate([delay, delays], axis=-1)

    def amplitudes_at(self, points_m: ArrayLike) -> FloatArray:
        """Each tone's amplitude ``(n, m)`` [A] at photodiodes at ``points_m`` ``(m, 3)`` [m] (reflections
        included): ``P0`` times the modulus of its paths' phasor sum."""
        return np.asarray(self.power_w * np.abs(self._phasors(*self.paths_at(points_m))))

    def phasors(self, midpoint_m: ArrayLike) -> NDArray[np.complex128]:
        """Each tone's complex gain ``(n, 2)`` [A/W] at each photodiode: every path carries the same
        tone, so their sum is one sinusoid, the phasor sum ``sum_p g_p exp(-j 2 pi f tau_p)``.

        Notes
        -----
        The tone ``P0 cos(2 pi f_i t)`` of paper 002 [1]_ eq. (1) through the gains and delays of its
        eq. (3) (:meth:`paths`).

        References
        ----------
        .. [1] X. Zhao and J. Lin, "An algorithm for indoor photo diode-based visible light positioning" (venue,
           year and DOI not verified).
        """
        return self._phasors(*self.paths(midpoint_m))

    def _phasors(self, gains: FloatArray, delays: FloatArray) -> NDArray[np.complex128]:
        # a delay tau lags the tone's phase by 2 pi f tau, hence the minus sign
        turns = np.exp(-2j * math.pi * self.frequencies_hz[:, None, None] * delays)
        return np.asarray(np.sum(gains * turns, axis=-1))

    def amplitudes_a(self, midpoint_m: ArrayLike) -> FloatArray:
        """Each tone's amplitude ``(n, 2)`` [A] at each photodiode: ``P0`` times its phasor's modulus."""
        return np.asarray(self.power_w * np.abs(self.phasors(midpoint_m)))

    def amplitude_sigma_a(self, noise_a: float) -> FloatArray:
        """Standard deviation ``(n,)`` [A] of each tone's amplitude measured by
        :func:`measure_tone_amplitudes` under white noise ``noise_a`` [A] per sample:
        ``noise_a sqrt(2 / N)``, ``N`` the samples summed."""
        length = len(self.times_s)
        counts = np.array([_iq_count(length, self.sample_rate_hz, float(f)) for f in self.frequencies_hz])
        return np.asarray(noise_a * np.sqrt(2.0 / counts))

    def line_of_sight_gains(self) -> FloatArray:
        """Each LED's gain ``G_i`` [A m^2] in the Lambertian amplitude model: ``P0 A_R R_p``."""
        return np.full(len(self.leds_m), self.power_w * self.area_m2 * self.responsivity_a_per_w)

    def snr_db(self, midpoint_m: ArrayLike, noise_a: float) -> FloatArray:
        """Each tone's SNR ``(n, 2)`` [dB] at each photodiode: tone power ``A^2 / 2`` over the noise
        variance per sample ``noise_a^2`` (``noise_a`` [A])."""
        amplitude = self.amplitudes_a(midpoint_m)
        return np.asarray(10.0 * np.log10(amplitude**2 / 2.0 / noise_a**2))

    def signals(
        self, midpoint_m: ArrayLike, *, noise_a: float = 0.0, rng: int | np.random.Generator | None = None
    ) -> FloatArray:
        """Photocurrents ``(2, N)`` [A] of the two photodiodes (eq. (3)), with white Gaussian noise of
        ``noise_a`` [A] per sample (:meth:`noise_a` gives the shot and thermal level).

        Notes
        -----
        Paper 002 [1]_ eqs. (1)-(3): each LED's ``P0 + P0 cos(2 pi f_i t)`` through every path to each
        photodiode, summed over the LEDs.

        References
        ----------
        .. [1] X. Zhao and J. Lin, "An algorithm for indoor photo diode-based visible light positioning" (venue,
           year and DOI not verified).
        """
        if not (math.isfinite(noise_a) and 0.0 <= noise_a <= 1.0):
            raise InputError(f"noise must be in [0, 1] A per sample, got {noise_a!r}")
        # the paths once per record: with a room they are thousands of wall patches
        gains, delays = self.paths(midpoint_m)
        phasors = self._phasors(gains, delays)
        t = self.times_s
        out = np.zeros((2, len(t)))
        for i, f in enumerate(self.frequencies_hz):
            for j in range(2):
                tone = np.abs(phasors[i, j]) * np.cos(2.0 * math.pi * f * t + np.angle(phasors[i, j]))
                # eq. (1)'s constant P0 through every path's gain, plus its tone P0 cos(...)
                out[j] += self.power_w * (gains[i, j].sum() + tone)
        if noise_a > 0.0:
            out += np.random.default_rng(rng).normal(0.0, noise_a, out.shape)
        return out

    def noise_a(self, midpoint_m: ArrayLike, noise: PhotodiodeNoise | None = None) -> float:
        """Per-sample standard deviation [A] of shot and thermal noise over the sampled band (``fs / 2``)
        at the brighter photodiode's mean received power."""
        model = noise or PhotodiodeNoise(
            bandwidth_hz=self.sample_rate_hz / 2.0, responsivity_a_per_w=self.responsivity_a_per_w, area_m2=self.area_m2
        )
        gains, _ = self.paths(midpoint_m)
        # the gains hold R_p [A/W]: dividing it out gives the optical power [W] the noise model takes
        received_w = self.power_w * gains.sum(axis=(0, 2)).max() / self.responsivity_a_per_w
        return float(math.sqrt(float(model.variance_a2(received_w))))

    def phase_sigma_rad(self, midpoint_m: ArrayLike, noise_a: float) -> FloatArray:
        """Cramer-Rao bound ``(n,)`` [rad] of each tone's phase difference for white noise ``noise_a``
        [A] per sample: each photodiode's phase ``sigma^2 = 2 noise^2 / (A^2 N)`` (``A`` the tone's
        amplitude, the phasor sum of its paths), summed over the two."""
        amplitude = self.amplitudes_a(midpoint_m)  # (n, 2)
        count = len(self.times_s)
        variance = 2.0 * noise_a**2 / (amplitude**2 * count)
        # the two photodiodes' noises are independent: the variances of the two phases add
        return np.asarray(np.sqrt(variance.sum(axis=1)))


def band_pass(samples: ArrayLike, sample_rate_hz: float, centre_hz: float, half_width_hz: float) -> FloatArray:
    """Zero-phase band-pass of samples around one tone (paper 002's band-pass filter unit, eq. (4)).

    Parameters
    ----------
    samples : array_like, shape (..., N)
        Records, filtered along the last axis.
    sample_rate_hz, centre_hz, half_width_hz : float
        Sampling rate, pass-band centre and half width [Hz].

    Returns
    -------
    ndarray, shape (..., N)
        The filtered records: a 4th-order Butterworth run forwards and backwards.

    Notes
    -----
    Paper 002's [1]_ band-pass filter unit, whose outputs are its eq. (4); the paper does not say which
    filter, the zero-phase Butterworth is optiloc's.

    References
    ----------
    .. [1] X. Zhao and J. Lin, "An algorithm for indoor photo diode-based visible light positioning" (venue,
       year and DOI not verified).
    """
    low, high = centre_hz - half_width_hz, centre_hz + half_width_hz
    if not 0.0 < low < high < sample_rate_hz / 2.0:
        raise InputError(f"band {low:g}-{high:g} Hz must lie in (0, {sample_rate_hz / 2:g}) Hz")
    # second-order sections: a narrow band at a high sample rate is ill-conditioned as one polynomial
    sos = signal.butter(4, [low, high], btype="bandpass", fs=sample_rate_hz, output="sos")
    # forwards and backwards: the filter's own phase cancels, so the tone's phase passes unchanged
    return np.asarray(signal.sosfiltfilt(sos, np.asarray(samples, dtype=np.float64), axis=-1))


def phase_difference(
    first: ArrayLike, second: ArrayLike, sample_rate_hz: float, frequency_hz: float, method: PhaseMethod = "xcorr"
) -> float:
    """Phase of ``second`` minus phase of ``first`` [rad] for one tone (paper 002 eq. (5)).

    Parameters
    ----------
    first, second : array_like, shape (N,)
        The tone's band-passed records at ``R1`` and ``R2``.
    sample_rate_hz, frequency_hz : float
        Sampling rate and the tone's frequency [Hz] (``iq`` demodulates at it).
    method : {"xcorr", "iq"}
        ``xcorr``: the analytic cross-correlation at zero lag, ``arg sum z2 z1*`` with ``z`` the
        analytic signals (Hilbert transform), as in the paper's reference [16] (Marple 1999); ``iq``:
        each signal demodulated by ``exp(-j 2 pi f t)`` and averaged over whole cycles (I/Q), then the
        difference of the two phases.

    Returns
    -------
    float
        The phase difference [rad], in ``(-pi, pi]``.

    Notes
    -----
    Paper 002 [1]_ eq. (5), by the cross-correlation of its ref. [16], Marple's analytic
    cross-correlation [2]_; :func:`scipy.signal.hilbert` forms the analytic signals by Marple's FFT
    method [3]_. A tenth of the record at each end is left out (the filters' edge transients); the
    cross-correlation is Hann-weighted.

    References
    ----------
    .. [1] X. Zhao and J. Lin, "An algorithm for indoor photo diode-based visible light positioning" (venue,
       year and DOI not verified).
    .. [2] S. L. Marple, Jr., "Estimating group delay and phase delay via discrete-time 'analytic'
       cross-correlation," *IEEE Trans. Signal Process.*, vol. 47, no. 9, pp. 2604-2607, Sep. 1999 (DOI not
       verified).
    .. [3] S. L. Marple, Jr., "Computing the discrete-time 'analytic' signal via FFT,"
       *IEEE Trans. Signal Process.*, vol. 47, no. 9, pp. 2600-2603, Sep. 1999.
       https://doi.org/10.1109/78.782222
    """
    a = np.asarray(first, dtype=np.float64)
    b = np.asarray(second, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 1:
        raise InputError("phase_difference: two 1-D records of the same length")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise InputError("phase_difference: the samples hold NaN or infinite values")
    edge = len(a) // 10
    if method == "xcorr":
        za, zb = signal.hilbert(a)[edge:-edge], signal.hilbert(b)[edge:-edge]
        taper = np.hanning(len(za))  # the Hilbert transform's own edge ripple, tapered away
        # z2 z1* turns by phi_2 - phi_1: the sign of eq. (5), second minus first
        return float(np.angle(np.sum(taper * zb * np.conj(za))))
    if method == "iq":
        return float(np.angle(_iq(b, sample_rate_hz, frequency_hz) * np.conj(_iq(a, sample_rate_hz, frequency_hz))))
    raise InputError(f"unknown phase detector {method!r}; expected xcorr or iq")


def _iq(record: FloatArray, sample_rate_hz: float, frequency_hz: float) -> complex:
    """The tone's I/Q sum ``sum x exp(-j 2 pi f t)`` over whole cycles, a tenth of the record left out
    at each end (the band-pass filter's transients); its angle is the tone's phase, twice its modulus
    over the samples summed the tone's amplitude."""
    edge = len(record) // 10
    stop = edge + _iq_count(len(record), sample_rate_hz, frequency_hz)
    t = np.arange(edge, stop) / sample_rate_hz
    return complex(np.sum(record[edge:stop] * np.exp(-2j * math.pi * frequency_hz * t)))


def _iq_count(length: int, sample_rate_hz: float, frequency_hz: float) -> int:
    """How many samples :func:`_iq` sums for a record of ``length``: whole cycles only, over which the
    tone's negative-frequency image averages to zero and leaves no bias."""
    edge = length // 10
    cycles = int(((length - 2 * edge) / sample_rate_hz) * frequency_hz)
    return max(1, round(cycles * sample_rate_hz / frequency_hz))


def measure_tone_amplitudes(samples: ArrayLike, sample_rate_hz: float, frequencies_hz: ArrayLike) -> FloatArray:
    """Each tone's amplitude at each photodiode ``(n, 2)`` [A]: band-pass per tone, then I/Q over whole
    cycles (the RSS that :class:`optiloc.solve.tdoa.ToneAmplitudes` compares with the model).

    Parameters
    ----------
    samples : array_like, shape (2, N)
        Photocurrents [A], one row per photodiode.
    sample_rate_hz : float
        Sampling rate [Hz].
    frequencies_hz : array_like, shape (n,)
        The LEDs' tones [Hz].

    Notes
    -----
    The amplitude of each tone of paper 002's [1]_ eq. (3) after its band-pass filter (eq. (4)):
    ``2 |sum x exp(-j 2 pi f t)| / N``; its standard deviation under white noise ``sigma`` per sample is
    ``sigma sqrt(2 / N)`` (:meth:`TdoaLink.amplitude_sigma_a`).

    References
    ----------
    .. [1] X. Zhao and J. Lin, "An algorithm for indoor photo diode-based visible light positioning" (venue,
       year and DOI not verified).
    """
    x, freqs = _records(samples, frequencies_hz)
    out = np.empty((len(freqs), 2))
    for i, filtered in enumerate(_tones(x, sample_rate_hz, freqs)):
        count = _iq_count(x.shape[1], sample_rate_hz, float(freqs[i]))
        out[i] = [2.0 * abs(_iq(row, sample_rate_hz, float(freqs[i]))) / count for row in filtered]
    return out


def _records(samples: ArrayLike, frequencies_hz: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """The two photodiodes' records ``(2, N)`` and the tones ``(n,)``, checked."""
    x = np.asarray(samples, dtype=np.float64)
    if x.ndim != 2 or x.shape[0] != 2:
        raise InputError(f"samples must be (2, N): one row per photodiode, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise InputError("the photodiode samples hold NaN or infinite values")
    return x, np.asarray(frequencies_hz, dtype=np.float64).reshape(-1)


def _tones(x: FloatArray, sample_rate_hz: float, freqs: FloatArray) -> list[FloatArray]:
    """Each tone's band-passed records ``(2, N)`` (eq. (4))."""
    half = _band_half_width(freqs)
    return [band_pass(x, sample_rate_hz, float(f), float(w)) for f, w in zip(freqs, half, strict=True)]


def measure_distance_differences(
    samples: ArrayLike, sample_rate_hz: float, frequencies_hz: ArrayLike, method: PhaseMethod = "xcorr"
) -> FloatArray:
    """Distance differences from the two photodiodes' samples: band-pass per tone, phase difference.

    Parameters
    ----------
    samples : array_like, shape (2, N)
        Photocurrents [A], one row per photodiode (``R1``, ``R2``).
    sample_rate_hz : float
        Sampling rate [Hz].
    frequencies_hz : array_like, shape (n,)
        The LEDs' tones [Hz].
    method : {"xcorr", "iq"}
        The phase detector (:func:`phase_difference`).

    Returns
    -------
    ndarray, shape (n,)
        ``D^i = d_i1 - d_i2`` [m].

    Notes
    -----
    Paper 002 [1]_ eqs. (4)-(6): ``D^i = phi^i c / (2 pi f_i)``.

    References
    ----------
    .. [1] X. Zhao and J. Lin, "An algorithm for indoor photo diode-based visible light positioning" (venue,
       year and DOI not verified).
    """
    x, freqs = _records(samples, frequencies_hz)
    out = np.empty(len(freqs))
    for i, filtered in enumerate(_tones(x, sample_rate_hz, freqs)):
        phi = phase_difference(filtered[0], filtered[1], sample_rate_hz, float(freqs[i]), method)
        out[i] = phi * SPEED_OF_LIGHT_M_S / (2.0 * math.pi * freqs[i])  # eq. (6)
    return out
