"""Photodiode receivers: the corner-cube AOA receiver and the two-photodiode phase-TDOA front end.

**Corner cube** (paper 000 section II.B.1): three mutually orthogonal photodiodes. A beacon in
direction ``u`` (body frame) lights photodiode ``k`` in proportion to ``n_k . u`` (its cosine
response), so the three photocurrents, divided by their norm, are ``u`` itself in the cube's frame:
the AOA, independent of the beacon's power and distance. Only directions inside the cube's octant
(every ``n_k . u > 0``) are measured: ``4 pi / 8 = pi / 2`` sr. Beacons are told apart by their
modulation frequencies (the paper's 1.2 and 1.4 kHz example, its Fig. 2): the amplitude of each
frequency in each photodiode's spectrum is that beacon's photocurrent.

**Two-photodiode TDOA** (paper 002): LEDs send ``x_i(t) = P0 + P0 cos(2 pi f_i t)`` (eq. (1)); each
photodiode receives the sum over LEDs with each path's gain and delay (eq. (3)); a zero-phase
band-pass filter per tone separates them (eq. (4)); the phase difference of a tone between the two
photodiodes (eq. (5)), by analytic cross-correlation or by I/Q demodulation, gives the distance
difference ``D^i = phi^i c / (2 pi f_i)`` (eq. (6)) that :func:`optiloc.solve.tdoa.solve_tdoa` turns
into a position.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal
from scipy.spatial.transform import Rotation

from optiloc.beacons import BeaconMap
from optiloc.bearings import Bearings
from optiloc.channel import (
    DOWN,
    SPEED_OF_LIGHT_M_S,
    PhotodiodeNoise,
    Room,
    lambertian_gain,
    propagation_delay,
    reflected_paths,
)
from optiloc.errors import InputError
from optiloc.geometry import as_vectors, global_to_body, unit_vectors
from optiloc.solve.tdoa import TdoaReceiver, receiver_ends

__all__ = [
    "CORNER_CUBE_NORMALS",
    "CornerCube",
    "CornerCubeMeasurement",
    "PhaseMethod",
    "TdoaLink",
    "band_pass",
    "check_receiver_fits",
    "corner_cube_measure",
    "measure_distance_differences",
    "phase_difference",
    "receiver_misfit",
    "tone_amplitudes",
]

FloatArray = NDArray[np.float64]
PhaseMethod = Literal["xcorr", "iq"]


def _corner_normals() -> FloatArray:
    """Photodiode normals (rows) of a cube corner whose symmetry axis is body +z, the first one in
    the x-z plane."""
    tilt = math.acos(1.0 / math.sqrt(3.0))  # 54.74 deg from the axis
    azimuths = np.radians([0.0, 120.0, 240.0])
    return np.column_stack(
        [math.sin(tilt) * np.cos(azimuths), math.sin(tilt) * np.sin(azimuths), np.full(3, math.cos(tilt))]
    )


CORNER_CUBE_NORMALS = _corner_normals()
"""The three orthonormal photodiode normals of a corner cube looking up (body +z its axis)."""


@dataclass(frozen=True)
class CornerCube:
    """A corner-cube receiver: three orthogonal photodiodes, and how a real one departs from the ideal.

    Attributes
    ----------
    area_m2 : float
        Each photodiode's area [m^2].
    responsivity_a_per_w : float
        Photodiode responsivity [A/W].
    normal_errors_rad : ndarray, shape (3, 3)
        Rotation vectors [rad] turning each photodiode's real normal away from its nominal one (the
        "photodiodes at improper angles" of paper 000); zeros for an ideal cube.
    gain_errors : ndarray, shape (3,)
        Relative gain error of each photodiode's channel (the "asymmetries in the detection
        circuitry"); zeros for an ideal cube.
    """

    area_m2: float = 1e-4
    responsivity_a_per_w: float = 0.54
    normal_errors_rad: FloatArray = field(default_factory=lambda: np.zeros((3, 3)))
    gain_errors: FloatArray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        if not (self.area_m2 > 0.0 and self.responsivity_a_per_w > 0.0):
            raise InputError("corner cube: area_m2 and responsivity_a_per_w must be > 0")
        normal_errors = np.asarray(self.normal_errors_rad, dtype=np.float64)
        gain_errors = np.asarray(self.gain_errors, dtype=np.float64)
        if normal_errors.shape != (3, 3) or gain_errors.shape != (3,):
            raise InputError("corner cube: normal_errors_rad must be (3, 3) and gain_errors (3,)")
        if not (np.all(np.isfinite(normal_errors)) and np.all(np.isfinite(gain_errors)) and np.all(gain_errors > -1)):
            raise InputError("corner cube: errors must be finite and gains positive")
        object.__setattr__(self, "normal_errors_rad", normal_errors)
        object.__setattr__(self, "gain_errors", gain_errors)

    @classmethod
    def imperfect(cls, tilt_sigma_rad: float, gain_sigma: float, rng: int | np.random.Generator = 0) -> CornerCube:
        """A cube whose photodiodes are tilted by Gaussian rotation vectors of ``tilt_sigma_rad`` per axis
        and whose channel gains are off by a Gaussian ``gain_sigma`` (relative)."""
        if not (
            math.isfinite(tilt_sigma_rad) and tilt_sigma_rad >= 0.0 and math.isfinite(gain_sigma) and gain_sigma >= 0
        ):
            raise InputError(f"corner cube: tilt and gain sigmas must be >= 0, got {tilt_sigma_rad!r}, {gain_sigma!r}")
        generator = np.random.default_rng(rng)
        return cls(
            normal_errors_rad=generator.normal(0.0, tilt_sigma_rad, (3, 3)),
            gain_errors=generator.normal(0.0, gain_sigma, 3),
        )

    @property
    def true_normals(self) -> FloatArray:
        """The real photodiode normals (rows) in the body frame."""
        return np.asarray(Rotation.from_rotvec(self.normal_errors_rad).apply(CORNER_CUBE_NORMALS))

    def photocurrents(
        self,
        beacons_m: ArrayLike,
        position_m: ArrayLike,
        orientation: Rotation | None = None,
        *,
        power_w: float | ArrayLike = 1.0,
        order: float = 1.0,
        room: Room | None = None,
    ) -> FloatArray:
        """DC photocurrents ``(n_beacons, 3)`` [A] of the three photodiodes from ceiling beacons.

        Each photodiode is a receiver of paper 002's eq. (2) facing its own normal (a 90 deg half field
        of view: light from behind it gives nothing), times its gain error. With a ``room``, each
        beacon's light off the walls (first-order, :func:`optiloc.channel.reflected_paths`) adds to it:
        at kHz modulation it arrives in phase, and pulls the AOA towards the walls.
        """
        beacons = as_vectors(beacons_m, "beacon positions").reshape(-1, 3)
        position = as_vectors(position_m, "receiver position").reshape(3)
        rotation = orientation if orientation is not None else Rotation.identity()
        normals = rotation.apply(self.true_normals)  # global frame, (3, 3)
        gain = lambertian_gain(
            beacons[:, None, :], position, order=order, transmitter_normals=DOWN, receiver_normals=normals[None],
            area_m2=self.area_m2,
        )  # fmt: skip
        if room is not None:
            reflected, _ = reflected_paths(
                beacons, np.repeat(position[None], 3, axis=0), room, order=order, receiver_normals=normals,
                area_m2=self.area_m2,
            )  # fmt: skip
            gain = gain + reflected.sum(axis=-1)
        power = np.asarray(power_w, dtype=np.float64).reshape(-1, 1)
        return np.asarray(gain * power * self.responsivity_a_per_w * (1.0 + self.gain_errors))

    @staticmethod
    def directions(currents_a: ArrayLike) -> tuple[FloatArray, NDArray[np.bool_]]:
        """Body-frame unit AOAs ``(n, 3)`` from photocurrents ``(n, 3)`` (the nominal normals), and which
        are measured: all three photodiodes lit (inside the octant); NaN for the others.

        Notes
        -----
        With orthonormal normals ``N`` (rows), ``I = k N u`` for a beacon lighting all three, so
        ``u = N^T I / |I|`` whatever ``k`` (power, distance, the beacon's own Lambertian factor).
        """
        currents = np.asarray(currents_a, dtype=np.float64).reshape(-1, 3)
        lit = np.all(currents > 0.0, axis=1)
        directions = np.full(currents.shape, math.nan)
        if lit.any():
            directions[lit] = unit_vectors(currents[lit] @ CORNER_CUBE_NORMALS)
        return directions, lit

    @staticmethod
    def in_view(directions_body: ArrayLike) -> NDArray[np.bool_]:
        """Whether body-frame directions ``(..., 3)`` lie inside the cube's octant (``pi/2`` sr)."""
        d = unit_vectors(directions_body)
        return np.asarray(np.all(d @ CORNER_CUBE_NORMALS.T > 0.0, axis=-1))

    @staticmethod
    def true_directions(beacons_m: ArrayLike, position_m: ArrayLike, orientation: Rotation | None) -> FloatArray:
        """Exact body-frame unit directions ``(n, 3)`` from the receiver to the beacons."""
        offsets = as_vectors(beacons_m, "beacon positions").reshape(-1, 3) - as_vectors(position_m).reshape(3)
        rotation = orientation if orientation is not None else Rotation.identity()
        return np.asarray(unit_vectors(global_to_body(rotation, offsets)))


def tone_amplitudes(
    samples: ArrayLike, sample_rate_hz: float, frequencies_hz: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Amplitude of each tone in each channel, by a Hann-windowed FFT (frequency identification).

    Parameters
    ----------
    samples : array_like, shape (channels, N)
        Photocurrents sampled at ``sample_rate_hz``.
    frequencies_hz : array_like, shape (n,)
        The beacons' modulation frequencies.

    Returns
    -------
    amplitudes : ndarray, shape (n, channels)
        Peak amplitude of each tone [units of the samples], from the Hann-window peak bin and its
        larger neighbour (the tone's offset from the bin, then the window's droop there).
    spectrum_frequencies_hz, spectrum : ndarray
        The one-sided amplitude spectrum ``(channels, N // 2 + 1)`` for a plot (like paper 000 Fig. 2).
    """
    x = np.asarray(samples, dtype=np.float64)
    x = x.reshape(-1, x.shape[-1])
    count = x.shape[-1]
    freqs = np.asarray(frequencies_hz, dtype=np.float64).reshape(-1)
    if np.any(freqs >= sample_rate_hz / 2.0) or np.any(freqs <= 0.0):
        raise InputError(f"tone frequencies must be in (0, {sample_rate_hz / 2:g}) Hz (Nyquist) at this sample rate")
    window = np.hanning(count)
    spectrum = np.abs(np.fft.rfft((x - x.mean(axis=1, keepdims=True)) * window, axis=1)) * 2.0 / window.sum()
    grid = np.fft.rfftfreq(count, 1.0 / sample_rate_hz)
    resolution = sample_rate_hz / count
    amplitudes = np.empty((len(freqs), len(x)))
    for i, f in enumerate(freqs):
        k = round(f / resolution)
        if not 1 <= k < len(grid) - 1:
            raise InputError(f"{f:g} Hz is not resolved by {count} samples at {sample_rate_hz:g} Hz")
        below, peak, above = spectrum[:, k - 1], spectrum[:, k], spectrum[:, k + 1]
        ratio = np.maximum(below, above) / np.maximum(peak, 1e-300)  # Hann (Grandke 1983): bin offset
        offset = np.clip((2.0 * ratio - 1.0) / (ratio + 1.0), 0.0, 0.5)
        amplitudes[i] = peak / (np.sinc(offset) / (1.0 - offset**2))  # the Hann main lobe's droop
    return amplitudes, np.asarray(grid, dtype=np.float64), np.asarray(spectrum, dtype=np.float64)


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
        wrap = SPEED_OF_LIGHT_M_S / (2.0 * self.receiver.length_m)
        if np.any(freqs >= wrap):
            raise InputError(
                f"TDOA link: tones at or above c / 2L = {wrap:.4g} Hz wrap their phase difference "
                f"(|D| < L = {self.receiver.length_m:g} m needs f < c / 2L)"
            )
        cycles = freqs.min() * self.duration_s
        if cycles < 50:
            raise InputError(
                f"TDOA link: {self.duration_s:g} s holds {cycles:.3g} cycles of the lowest tone; need >= 50"
            )
        if np.any(leds[:, 2] <= self.receiver.height_m):
            raise InputError("TDOA link: every LED must be above the receiver plane")
        if self.room is not None and np.any(~self.room.contains(leds)):
            raise InputError("TDOA link: an LED lies outside the room")
        object.__setattr__(self, "leds_m", leds)
        object.__setattr__(self, "frequencies_hz", freqs)

    @property
    def times_s(self) -> FloatArray:
        """Sample times [s]."""
        return np.arange(round(self.duration_s * self.sample_rate_hz)) / self.sample_rate_hz

    def paths(self, midpoint_m: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Gains ``(n, 2, p)`` [A/W] and delays ``(n, 2, p)`` [s] of every path from each LED to each
        photodiode: the line of sight first, then (with a room) each wall patch's reflection."""
        mid = np.asarray(midpoint_m, dtype=np.float64).reshape(2)
        if self.room is not None:
            check_receiver_fits(mid, self.receiver, self.room)
        ends = np.stack(receiver_ends(mid, self.receiver))  # (2, 3)
        scale = self.responsivity_a_per_w
        los = lambertian_gain(
            self.leds_m[:, None, :], ends[None], order=self.order, area_m2=self.area_m2, half_fov_rad=self.half_fov_rad
        )[..., None] * scale  # fmt: skip
        delay = propagation_delay(self.leds_m[:, None, :], ends[None])[..., None]
        if self.room is None:
            return np.asarray(los), np.asarray(delay)
        gains, delays = reflected_paths(
            self.leds_m, ends, self.room, order=self.order, area_m2=self.area_m2, half_fov_rad=self.half_fov_rad
        )
        return np.concatenate([los, gains * scale], axis=-1), np.concatenate([delay, delays], axis=-1)

    def phasors(self, midpoint_m: ArrayLike) -> NDArray[np.complex128]:
        """Each tone's complex gain ``(n, 2)`` [A/W] at each photodiode: every path carries the same
        tone, so their sum is one sinusoid, the phasor sum ``sum_p g_p exp(-j 2 pi f tau_p)``."""
        return self._phasors(*self.paths(midpoint_m))

    def _phasors(self, gains: FloatArray, delays: FloatArray) -> NDArray[np.complex128]:
        turns = np.exp(-2j * math.pi * self.frequencies_hz[:, None, None] * delays)
        return np.asarray(np.sum(gains * turns, axis=-1))

    def snr_db(self, midpoint_m: ArrayLike, noise_a: float) -> FloatArray:
        """Each tone's SNR ``(n, 2)`` [dB] at each photodiode: tone power ``A^2 / 2`` over the noise
        variance per sample ``noise_a^2``."""
        amplitude = self.power_w * np.abs(self.phasors(midpoint_m))
        return np.asarray(10.0 * np.log10(amplitude**2 / 2.0 / noise_a**2))

    def signals(
        self, midpoint_m: ArrayLike, *, noise_a: float = 0.0, rng: int | np.random.Generator | None = None
    ) -> FloatArray:
        """Photocurrents ``(2, N)`` [A] of the two photodiodes (eq. (3)), with white Gaussian noise of
        ``noise_a`` [A] per sample (:meth:`noise_a` gives the shot and thermal level)."""
        if not (math.isfinite(noise_a) and 0.0 <= noise_a <= 1.0):
            raise InputError(f"noise must be in [0, 1] A per sample, got {noise_a!r}")
        gains, delays = self.paths(midpoint_m)
        phasors = self._phasors(gains, delays)
        t = self.times_s
        out = np.zeros((2, len(t)))
        for i, f in enumerate(self.frequencies_hz):
            for j in range(2):
                tone = np.abs(phasors[i, j]) * np.cos(2.0 * math.pi * f * t + np.angle(phasors[i, j]))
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
        received_w = self.power_w * gains.sum(axis=(0, 2)).max() / self.responsivity_a_per_w
        return float(math.sqrt(float(model.variance_a2(received_w))))

    def phase_sigma_rad(self, midpoint_m: ArrayLike, noise_a: float) -> FloatArray:
        """Cramer-Rao bound ``(n,)`` [rad] of each tone's phase difference for white noise ``noise_a``
        [A] per sample: each photodiode's phase ``sigma^2 = 2 noise^2 / (A^2 N)`` (``A`` the tone's
        amplitude, the phasor sum of its paths), summed over the two."""
        amplitude = self.power_w * np.abs(self.phasors(midpoint_m))  # (n, 2)
        count = len(self.times_s)
        variance = 2.0 * noise_a**2 / (amplitude**2 * count)
        return np.asarray(np.sqrt(variance.sum(axis=1)))


def receiver_misfit(midpoint_m: FloatArray, receiver: TdoaReceiver, room: Room) -> str | None:
    """Why a receiver at ``midpoint_m`` (x, y) does not fit in the room's floor plan (both photodiodes
    must be inside), or ``None`` when it does."""
    ends = np.stack(receiver_ends(midpoint_m, receiver))[:, :2]
    edge = 1e-9
    if np.all((ends >= -edge) & (ends <= np.array([room.width_m, room.depth_m]) + edge)):
        return None
    room_text = f"the {room.width_m:g} x {room.depth_m:g} m room"
    outside = not (0.0 <= midpoint_m[0] <= room.width_m and 0.0 <= midpoint_m[1] <= room.depth_m)
    where = f"is outside {room_text}" if outside else f"puts a photodiode through a wall of {room_text}"
    return f"a receiver at ({midpoint_m[0]:g}, {midpoint_m[1]:g}) m {where} (L = {receiver.length_m:g} m)"


def check_receiver_fits(midpoint_m: FloatArray, receiver: TdoaReceiver, room: Room) -> None:
    """Raise :class:`~optiloc.errors.InputError` with :func:`receiver_misfit`'s reason, if any."""
    misfit = receiver_misfit(midpoint_m, receiver, room)
    if misfit is not None:
        raise InputError(misfit)


def _band_half_width(frequencies_hz: FloatArray) -> FloatArray:
    """Half the pass band of each tone's filter [Hz]: a fifth of the tone, at most a third of the gap to
    the nearest other tone."""
    freqs = np.asarray(frequencies_hz, dtype=np.float64)
    gaps = np.abs(freqs[:, None] - freqs[None, :]) + np.diag(np.full(len(freqs), np.inf))
    nearest = gaps.min(axis=1)
    if np.any(nearest <= 0.0):
        raise InputError("every tone needs its own frequency")
    return np.asarray(np.minimum(0.2 * freqs, nearest / 3.0))


def band_pass(samples: ArrayLike, sample_rate_hz: float, centre_hz: float, half_width_hz: float) -> FloatArray:
    """Zero-phase band-pass (4th-order Butterworth, forwards and backwards) of ``(..., N)`` samples
    around ``centre_hz`` (paper 002's band-pass filter unit, eq. (4))."""
    low, high = centre_hz - half_width_hz, centre_hz + half_width_hz
    if not 0.0 < low < high < sample_rate_hz / 2.0:
        raise InputError(f"band {low:g}-{high:g} Hz must lie in (0, {sample_rate_hz / 2:g}) Hz")
    sos = signal.butter(4, [low, high], btype="bandpass", fs=sample_rate_hz, output="sos")
    return np.asarray(signal.sosfiltfilt(sos, np.asarray(samples, dtype=np.float64), axis=-1))


def phase_difference(
    first: ArrayLike, second: ArrayLike, sample_rate_hz: float, frequency_hz: float, method: PhaseMethod = "xcorr"
) -> float:
    """Phase of ``second`` minus phase of ``first`` [rad] for one tone (paper 002 eq. (5)).

    ``xcorr``: the analytic cross-correlation at zero lag, ``arg sum z2 z1*`` with ``z`` the analytic
    signals (Hilbert transform), as in the paper's reference [16] (Marple 1999); ``iq``: each signal
    demodulated by ``exp(-j 2 pi f t)`` and averaged over whole cycles (I/Q), then the difference of
    the two phases. A tenth of the record at each end is left out (the filters' edge transients); the
    cross-correlation is Hann-weighted.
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
        return float(np.angle(np.sum(taper * zb * np.conj(za))))
    if method == "iq":
        t = np.arange(len(a)) / sample_rate_hz
        cycles = int(((len(a) - 2 * edge) / sample_rate_hz) * frequency_hz)  # whole cycles only
        stop = edge + max(1, round(cycles * sample_rate_hz / frequency_hz))
        carrier = np.exp(-2j * math.pi * frequency_hz * t[edge:stop])
        return float(np.angle(np.sum(b[edge:stop] * carrier) * np.conj(np.sum(a[edge:stop] * carrier))))
    raise InputError(f"unknown phase detector {method!r}; expected xcorr or iq")


def measure_distance_differences(
    samples: ArrayLike, sample_rate_hz: float, frequencies_hz: ArrayLike, method: PhaseMethod = "xcorr"
) -> FloatArray:
    """Distance differences ``D^i = phi^i c / (2 pi f_i)`` ``(n,)`` [m] from the two photodiodes'
    samples ``(2, N)``: band-pass per tone, phase difference, eq. (6)."""
    x = np.asarray(samples, dtype=np.float64)
    if x.ndim != 2 or x.shape[0] != 2:
        raise InputError(f"samples must be (2, N): one row per photodiode, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise InputError("the photodiode samples hold NaN or infinite values")
    freqs = np.asarray(frequencies_hz, dtype=np.float64).reshape(-1)
    half = _band_half_width(freqs)
    out = np.empty(len(freqs))
    for i, (f, width) in enumerate(zip(freqs, half, strict=True)):
        filtered = band_pass(x, sample_rate_hz, float(f), float(width))
        phi = phase_difference(filtered[0], filtered[1], sample_rate_hz, float(f), method)
        out[i] = phi * SPEED_OF_LIGHT_M_S / (2.0 * math.pi * f)
    return out


@dataclass(frozen=True)
class CornerCubeMeasurement:
    """One record of a corner cube: what it measured, and the bearings it gives."""

    bearings: Bearings
    """Body-frame AOAs of the beacons identified in all three photodiodes."""
    currents_a: FloatArray
    """``(n, 3)`` each beacon's mean photocurrent in each photodiode, measured: its tone's amplitude
    over the modulation depth [A] (what :meth:`CornerCube.photocurrents` gives, plus noise)."""
    threshold_a: float
    """A beacon's ``currents_a`` must exceed this in all three photodiodes for it to be used [A]."""
    detected: NDArray[np.bool_]
    """``(n,)`` which beacons were detected in all three photodiodes (used)."""
    spectrum_frequencies_hz: FloatArray
    spectrum_a: FloatArray
    """``(3, K)`` one-sided amplitude spectra (paper 000 Fig. 2)."""


def corner_cube_measure(
    cube: CornerCube,
    beacons: BeaconMap,
    frequencies_hz: ArrayLike,
    position_m: ArrayLike,
    orientation: Rotation | None = None,
    *,
    power_w: float = 1.0,
    depth: float = 0.5,
    order: float = 1.0,
    sample_rate_hz: float = 20e3,
    duration_s: float = 0.1,
    noise: PhotodiodeNoise | None = None,
    sigma_floor_rad: float = math.radians(2.4),
    room: Room | None = None,
    rng: int | np.random.Generator | None = None,
) -> CornerCubeMeasurement:
    """Sample the three photocurrents, identify the beacons by frequency, and measure their AOAs.

    Each beacon's power is ``power_w (1 + depth cos(2 pi f_b t + phase_b))`` (its own frequency, a
    random phase); each photodiode adds shot and thermal noise (``noise``, by default
    :class:`optiloc.channel.PhotodiodeNoise` over the sampled band ``fs / 2`` with the cube's area and
    responsivity). A beacon is used when its tone's amplitude exceeds 6 times the noise's own
    amplitude per bin (the Hann-windowed RMS ``sigma sqrt(2 * 1.5 / N)``; about 3.6 times the RMS of
    the noise amplitude a bin shows) in all
    three photodiodes (inside the octant); its AOA is :meth:`CornerCube.directions` of the three
    amplitudes (paper 000 section II.B.1, with frequency identification by FFT). The bearings' stated
    sigma is the amplitude noise turned into angle, at least ``sigma_floor_rad`` (by default the
    2.4 deg paper 000 reports for a real corner cube: misalignment and gain errors dominate). With a
    ``room`` the walls' reflections add to the photocurrents.
    """
    freqs = np.asarray(frequencies_hz, dtype=np.float64).reshape(-1)
    if len(freqs) != len(beacons):
        raise InputError(f"{len(freqs)} frequencies for {len(beacons)} beacons")
    if len(np.unique(freqs)) != len(freqs):
        raise InputError("corner cube: every beacon needs its own frequency (a photodiode sees them all)")
    if not 0.0 < depth <= 1.0:
        raise InputError(f"modulation depth must be in (0, 1], got {depth!r}")
    generator = np.random.default_rng(rng)
    count = round(sample_rate_hz * duration_s)
    t = np.arange(count) / sample_rate_hz
    currents = cube.photocurrents(beacons.positions, position_m, orientation, power_w=power_w, order=order, room=room)
    phases = generator.uniform(0.0, 2.0 * math.pi, len(freqs))
    drive = 1.0 + depth * np.cos(2.0 * math.pi * freqs[:, None] * t[None, :] + phases[:, None])  # (n, N)
    samples = currents.T @ drive  # (3, N)
    model = noise or PhotodiodeNoise(
        bandwidth_hz=sample_rate_hz / 2.0, responsivity_a_per_w=cube.responsivity_a_per_w, area_m2=cube.area_m2
    )
    sigma = np.sqrt(model.variance_a2(samples.mean(axis=1) / cube.responsivity_a_per_w))  # (3,)
    samples = samples + generator.normal(0.0, 1.0, samples.shape) * sigma[:, None]
    amplitudes, grid, spectrum = tone_amplitudes(samples, sample_rate_hz, freqs)
    threshold = float(6.0 * sigma.max() * math.sqrt(2.0 * 1.5 / count))  # Hann-windowed noise amplitude
    seen = np.all(amplitudes > threshold, axis=1)
    directions, lit = CornerCube.directions(np.where(seen[:, None], amplitudes, 0.0))
    noise_angle = threshold / 6.0 / float(amplitudes[seen].min()) if seen.any() else 0.0
    stated = max(sigma_floor_rad, noise_angle)
    ids = [beacons.ids[k] for k in np.flatnonzero(lit)]
    bearings = Bearings(ids, directions[lit], stated) if ids else Bearings([], np.empty((0, 3)), stated)
    return CornerCubeMeasurement(bearings, amplitudes / depth, threshold / depth, lit, grid, spectrum)
