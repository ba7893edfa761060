"""Paper 002's simulation, reproduced: one point, the floor grid, the room-size sweep, the noise study.

The scenario (paper 002 section 4): a 5 x 5 x 3 m room, LEDs at (2, 4, 3) and (4, 2, 3) m modulated
at 1 and 2 MHz, a 12.7 cm receiver on a 0.85 m desk at azimuth 30 deg. The paper adds "Gaussian, zero
mean, standard deviation 1e-3" measurement noise without saying to what; :class:`NoiseSpec` offers
the physically meaningful readings:

``distance``  on each distance difference ``D^i`` [m];
``phase``     on each phase difference ``phi^i`` [rad], ``sigma_D = sigma c / (2 pi f_i)``;
``time``      on each time difference [s], ``sigma_D = c sigma``;
``signal``    white noise on every photocurrent sample [A], through the whole receiver chain
              (sampling, band-pass, phase detector; :class:`optiloc.photodiode.TdoaLink`);
``photodiode`` the same with the shot and thermal noise of the photodiodes at each point
              (:class:`optiloc.channel.PhotodiodeNoise` over the sampled band) times SIGMA (1: as
              modelled).

Each has its Cramer-Rao bound (:func:`distance_sigma_m`, then
:func:`optiloc.solve.tdoa.tdoa_covariance`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from optiloc.channel import SPEED_OF_LIGHT_M_S, Room
from optiloc.errors import InputError
from optiloc.evaluate import error_stats
from optiloc.photodiode.tdoa_link import (
    PhaseMethod,
    TdoaLink,
    TdoaReceiver,
    check_receiver_fits,
    measure_distance_differences,
    measure_tone_amplitudes,
    receiver_misfit,
)
from optiloc.solve.fix import FixStatus
from optiloc.solve.tdoa import TdoaFix, ToneAmplitudes, distance_differences, solve_tdoa, tdoa_covariance

__all__ = [
    "NOISE_KINDS",
    "GridResult",
    "NoiseSpec",
    "PointResult",
    "Scenario",
    "distance_sigma_m",
    "error_grid",
    "measured_fixes",
    "paper_scenario",
    "parse_noise",
    "room_sweep",
    "simulate_point",
    "with_reflections",
]

FloatArray = NDArray[np.float64]
NoiseKind = Literal["distance", "phase", "time", "signal", "photodiode"]
NOISE_KINDS: tuple[NoiseKind, ...] = ("distance", "phase", "time", "signal", "photodiode")


@dataclass(frozen=True)
class NoiseSpec:
    """Gaussian measurement noise: its kind (what it is added to) and standard deviation.

    Attributes
    ----------
    kind : {"distance", "phase", "time", "signal", "photodiode"}
        What the noise is added to (the module's table).
    sigma : float
        Its standard deviation, in the kind's unit (:attr:`unit`): [m], [rad], [s], [A] per sample, or
        a multiple of the modelled photodiode noise.
    """

    kind: NoiseKind
    sigma: float

    def __post_init__(self) -> None:
        if self.kind not in NOISE_KINDS:
            raise InputError(f"unknown noise kind {self.kind!r}; expected one of {', '.join(NOISE_KINDS)}")
        if not (math.isfinite(self.sigma) and self.sigma >= 0.0):
            raise InputError(f"noise sigma must be >= 0, got {self.sigma!r}")
        # no photodiode carries an ampere of noise per sample; the other kinds are only kept from absurd values
        largest = 1.0 if self.kind == "signal" else 1e6
        if self.sigma > largest:
            raise InputError(f"noise {self.kind}: sigma {self.sigma:g} is beyond any receiver (at most {largest:g})")

    @property
    def unit(self) -> str:
        """The unit of :attr:`sigma`, for labels."""
        return {"distance": "m", "phase": "rad", "time": "s", "signal": "A", "photodiode": "x modelled"}[self.kind]

    def sample_noise_a(self, scenario: Scenario, point_m: FloatArray) -> float:
        """White noise per photocurrent sample [A] of the ``signal`` and ``photodiode`` kinds (else 0),
        for a receiver at ``point_m`` ``(x, y)`` [m]."""
        if self.kind == "signal":
            return self.sigma
        if self.kind == "photodiode":
            return self.sigma * scenario.link.noise_a(point_m)
        return 0.0


def parse_noise(text: str) -> NoiseSpec:
    """``KIND:SIGMA`` (e.g. ``distance:1e-3``) as a :class:`NoiseSpec`."""
    kind, sep, value = text.partition(":")
    try:
        sigma = float(value)
    except ValueError:
        sigma = math.nan
    if not sep or not math.isfinite(sigma):
        raise InputError(f"--noise: expected KIND:SIGMA with KIND one of {', '.join(NOISE_KINDS)}, got {text!r}")
    return NoiseSpec(kind, sigma)  # type: ignore[arg-type]  # NoiseSpec itself refuses an unknown kind


@dataclass(frozen=True)
class Scenario:
    """A room, its LEDs and tones, and the receiver: everything a TDOA simulation needs."""

    room: Room
    link: TdoaLink

    @property
    def leds_m(self) -> FloatArray:
        """``(n, 3)`` the LEDs' positions [m]."""
        return self.link.leds_m

    @property
    def receiver(self) -> TdoaReceiver:
        """The two-photodiode receiver."""
        return self.link.receiver

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """The floor ``(x_min, y_min, x_max, y_max)`` [m], as :func:`~optiloc.solve.tdoa.solve_tdoa` takes it."""
        return (0.0, 0.0, self.room.width_m, self.room.depth_m)

    def check_point(self, point_m: FloatArray) -> None:
        """Refuse a midpoint ``(x, y)`` [m] whose receiver does not fit in the room (both photodiodes
        inside)."""
        check_receiver_fits(point_m, self.receiver, self.room)

    def fits(self, point_m: FloatArray) -> bool:
        """Whether a receiver at ``point_m`` ``(x, y)`` [m] fits in the room."""
        return receiver_misfit(point_m, self.receiver, self.room) is None


def paper_scenario(
    size_m: float | None = None, *, azimuth_deg: float = 30.0, length_m: float = 0.127, reflections: bool = False
) -> Scenario:
    """Paper 002's scenario (section 4), or a room of another size with its layout scaled.

    Parameters
    ----------
    size_m : float, optional
        The side [m] of an ``s x s x s`` room with the LEDs and the desk scaled with it (the room-size
        sweep of Fig. 5: our reading, the paper gives no layout); paper 002's 5 x 5 x 3 m room if omitted.
    azimuth_deg : float
        Receiver azimuth ``theta`` [deg].
    length_m : float
        Receiver length ``L`` [m].
    reflections : bool
        The room's walls reflect (with :class:`~optiloc.channel.Room`'s default reflectivity).

    Returns
    -------
    Scenario

    Notes
    -----
    Paper 002 [1]_ section 4: the scenario of its Figs. 3, 4 and 6; the scaled rooms are for its Fig. 5.

    References
    ----------
    .. [1] X. Zhao and J. Lin, "An algorithm for indoor photo diode-based visible light positioning" (venue,
       year and DOI not verified).
    """
    if size_m is None:
        room = Room(5.0, 5.0, 3.0)
        leds, desk = np.array([[2.0, 4.0, 3.0], [4.0, 2.0, 3.0]]), 0.85
    else:
        if not (math.isfinite(size_m) and size_m > 0.0):
            raise InputError(f"room size must be > 0 m, got {size_m!r}")
        room = Room(size_m, size_m, size_m)
        # the paper's (2, 4, 3) and (4, 2, 3) m as fractions of its 5 m floor and 3 m ceiling
        leds = np.array([[0.4, 0.8, 1.0], [0.8, 0.4, 1.0]]) * size_m
        desk = 0.85 / 3.0 * size_m
    receiver = TdoaReceiver(length_m, math.radians(azimuth_deg), desk)
    link = TdoaLink(leds, np.array([1e6, 2e6]), receiver, room=room if reflections else None)
    if receiver.length_m >= min(room.width_m, room.depth_m):
        raise InputError(f"receiver length {length_m:g} m does not fit in the room")
    return Scenario(room, link)


def distance_sigma_m(noise: NoiseSpec, scenario: Scenario, point_m: FloatArray) -> FloatArray:
    """Standard deviation of each distance difference ``(n,)`` [m] under ``noise`` at ``point_m``
    ``(x, y)`` [m] (its CRB for ``signal`` and ``photodiode``:
    :meth:`optiloc.photodiode.TdoaLink.phase_sigma_rad`).

    Notes
    -----
    Paper 002 [1]_ eq. (6): a phase error ``sigma`` [rad] on the tone at ``f_i`` is ``sigma c / (2 pi f_i)``
    of distance difference, a time-difference error ``sigma`` [s] is ``c sigma``.

    References
    ----------
    .. [1] X. Zhao and J. Lin, "An algorithm for indoor photo diode-based visible light positioning" (venue,
       year and DOI not verified).
    """
    freqs = scenario.link.frequencies_hz
    scale = SPEED_OF_LIGHT_M_S / (2.0 * math.pi * freqs)  # metres of D per radian of phase (eq. (6))
    if noise.kind == "distance":
        return np.full(len(freqs), noise.sigma)
    if noise.kind == "time":
        return np.full(len(freqs), SPEED_OF_LIGHT_M_S * noise.sigma)
    if noise.kind == "phase":
        return np.asarray(noise.sigma * scale)
    return np.asarray(scenario.link.phase_sigma_rad(point_m, noise.sample_noise_a(scenario, point_m)) * scale)


def _measure(
    scenario: Scenario,
    point_m: FloatArray,
    noise: NoiseSpec | None,
    rng: np.random.Generator,
    method: PhaseMethod,
    amplitudes: bool = False,
) -> tuple[FloatArray, FloatArray]:
    """Measured distance differences ``(n,)`` and tone amplitudes ``(n, 2)`` at ``point_m``: exact plus
    noise, or through the signal chain. Off the chain the amplitudes' noise is the modelled photodiode
    noise, drawn only when ``amplitudes`` are wanted (so that the phases' noise draws stay as they were)."""
    on_samples = noise is not None and noise.kind in ("signal", "photodiode")
    # reflections exist only in the signals: with walls even distance-kind noise starts from the chain's D
    if on_samples or scenario.link.room is not None:
        sigma_a = noise.sample_noise_a(scenario, point_m) if noise is not None else 0.0
        samples = scenario.link.signals(point_m, noise_a=sigma_a, rng=rng)
        rate, tones = scenario.link.sample_rate_hz, scenario.link.frequencies_hz
        measured = measure_distance_differences(samples, rate, tones, method)
        exact_a = measure_tone_amplitudes(samples, rate, tones)
        if noise is None or on_samples:
            return measured, exact_a
    else:
        measured = distance_differences(point_m, scenario.leds_m, scenario.receiver)
        exact_a = scenario.link.amplitudes_a(point_m)
    if noise is None or noise.sigma == 0.0:
        return measured, exact_a
    noisy = measured + rng.normal(0.0, 1.0, measured.shape) * distance_sigma_m(noise, scenario, point_m)
    if amplitudes:
        exact_a = exact_a + rng.normal(0.0, 1.0, exact_a.shape) * _amplitude_sigma_a(scenario, point_m, noise)
    return np.asarray(noisy), np.asarray(np.clip(exact_a, 0.0, None))


def _amplitude_sigma_a(scenario: Scenario, point_m: FloatArray, noise: NoiseSpec | None) -> FloatArray:
    """Each tone's amplitude sigma ``(n, 2)`` [A]: from the samples' noise, or (other kinds, noise-free)
    the modelled photodiode noise."""
    if noise is not None and noise.kind in ("signal", "photodiode") and noise.sigma > 0.0:
        noise_a = noise.sample_noise_a(scenario, point_m)
    else:
        noise_a = scenario.link.noise_a(point_m)
    return np.repeat(scenario.link.amplitude_sigma_a(noise_a)[:, None], 2, axis=1)


def _fix(
    scenario: Scenario,
    point_m: FloatArray,
    noise: NoiseSpec | None,
    rng: np.random.Generator,
    method: PhaseMethod,
    prior: FloatArray | None = None,
    amplitudes: bool = False,
) -> TdoaFix:
    """One measurement at ``point_m`` and its fix (with ``amplitudes`` the tones' amplitudes choose
    among crossings)."""
    measured = _measure(scenario, point_m, noise, rng, method, amplitudes)
    return _solve(scenario, point_m, noise, measured, prior, amplitudes)


def _solve(
    scenario: Scenario,
    point_m: FloatArray,
    noise: NoiseSpec | None,
    measured: tuple[FloatArray, FloatArray],
    prior: FloatArray | None,
    amplitudes: bool,
) -> TdoaFix:
    """The fix of measured distance differences and amplitudes (the solver weighted by the noise's
    sigma, 1 mm if none)."""
    # noise-free the weights only scale the fit and the covariance: the solver's own default, 1 mm
    sigma = distance_sigma_m(noise, scenario, point_m) if noise is not None and noise.sigma > 0.0 else np.full(2, 1e-3)
    differences, measured_a = measured
    tones = None
    if amplitudes:
        link = scenario.link
        tones = ToneAmplitudes(
            measured_a, _amplitude_sigma_a(scenario, point_m, noise), link.line_of_sight_gains(),
            np.full(len(link.leds_m), link.order), half_fov_rad=link.half_fov_rad,
        )  # fmt: skip
    return solve_tdoa(
        differences, scenario.leds_m, scenario.receiver, room_m=scenario.bounds, sigma_m=sigma, prior_m=prior,
        amplitudes=tones,
    )  # fmt: skip


def measured_fixes(
    scenario: Scenario,
    point_m: FloatArray,
    noise: NoiseSpec | None,
    rng: np.random.Generator,
    method: PhaseMethod = "xcorr",
) -> tuple[TdoaFix, TdoaFix]:
    """One measurement at ``point_m`` (``(x, y)`` [m]) and its two fixes: by the phases alone, and with
    the tones' amplitudes choosing among crossings (RSS-aided)."""
    measured = _measure(scenario, point_m, noise, rng, method, amplitudes=True)
    return (
        _solve(scenario, point_m, noise, measured, None, False),
        _solve(scenario, point_m, noise, measured, None, True),
    )


@dataclass(frozen=True)
class PointResult:
    """Fixes of one point over noise trials."""

    point_m: FloatArray
    """``(2,)`` the true midpoint ``(x, y)`` [m]."""
    fixes: tuple[TdoaFix, ...]
    crb_rms_m: float
    """``sqrt(tr(CRB))`` of the horizontal position [m] (NaN noise-free)."""
    snr_db: FloatArray
    """``(n, 2)`` each tone's SNR at each photodiode under the modelled shot and thermal noise [dB]."""

    @property
    def estimates_m(self) -> FloatArray:
        """``(trials, 2)`` each fix's midpoint ``(x, y)`` [m]; NaN without a position."""
        return np.array([f.position_m[:2] for f in self.fixes])

    @property
    def errors_m(self) -> FloatArray:
        """``(trials,)`` each fix's horizontal error [m]; NaN without a position."""
        return np.asarray(np.linalg.norm(self.estimates_m - self.point_m, axis=1))

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: the point, trials, status counts, CRB, SNRs and error statistics [m] of the fixes
        with a position; with one trial, that fix's own fields (:meth:`TdoaFix.as_dict`) too."""
        offsets = self.estimates_m - self.point_m
        offsets = offsets[np.all(np.isfinite(offsets), axis=1)]  # fixes without a position have no error
        # horizontal errors: the receiver's height is known, so z contributes nothing
        stats = error_stats(np.column_stack([offsets, np.zeros(len(offsets))]))
        statuses: dict[str, int] = {}
        for fix in self.fixes:
            statuses[fix.status.value] = statuses.get(fix.status.value, 0) + 1
        document: dict[str, Any] = {
            "point_m": self.point_m.tolist(),
            "trials": len(self.fixes),
            "statuses": statuses,
            "crb_rms_m": self.crb_rms_m,
            "photodiode_snr_db": self.snr_db.tolist(),
            "mean_error_m": stats.mean_m,
            "median_error_m": stats.median_m,
            "rms_error_m": stats.rms_m,
            "max_error_m": stats.max_m,
        }
        if len(self.fixes) == 1:
            document |= self.fixes[0].as_dict()
        return document


def simulate_point(
    scenario: Scenario,
    point_m: Any,
    noise: NoiseSpec | None = None,
    *,
    trials: int = 1,
    rng: int | np.random.Generator = 0,
    method: PhaseMethod = "xcorr",
    prior: bool = False,
    amplitudes: bool = False,
) -> PointResult:
    """Fixes of a receiver at one point over noise draws (paper 002 Figs. 3, 4).

    Parameters
    ----------
    scenario : Scenario
    point_m : array_like, shape (2,)
        The receiver's midpoint ``(x, y)`` [m].
    noise : NoiseSpec, optional
        Measurement noise; none if omitted.
    trials : int
        Noise draws.
    rng : int or Generator
        Seed or generator of the noise.
    method : {"xcorr", "iq"}
        The phase detector, where the signal chain runs (signal noise, reflections).
    prior : bool
        Of several intersections in the room take the one nearest the true point (as a tracker's
        previous fix would).
    amplitudes : bool
        Measure the tones' amplitudes too, and let them choose among the intersections (RSS-aided TDOA).

    Returns
    -------
    PointResult

    Notes
    -----
    Paper 002 [1]_ section 4, Figs. 3 and 4: the fix at one point (the paper's (2.5, 2) m), without
    and with measurement noise.

    References
    ----------
    .. [1] X. Zhao and J. Lin, "An algorithm for indoor photo diode-based visible light positioning" (venue,
       year and DOI not verified).
    """
    point = np.asarray(point_m, dtype=np.float64).reshape(2)
    scenario.check_point(point)
    if trials < 1:
        raise InputError(f"trials must be >= 1, got {trials}")
    generator = np.random.default_rng(rng)
    fixes = tuple(
        _fix(scenario, point, noise, generator, method, point if prior else None, amplitudes) for _ in range(trials)
    )
    crb = math.nan
    if noise is not None and noise.sigma > 0:
        sigma = distance_sigma_m(noise, scenario, point)
        crb = float(math.sqrt(np.trace(tdoa_covariance(point, scenario.leds_m, scenario.receiver, sigma))))
    return PointResult(point, fixes, crb, scenario.link.snr_db(point, scenario.link.noise_a(point)))


@dataclass(frozen=True)
class GridResult:
    """The error profile over the floor (paper 002 Fig. 6)."""

    xs_m: FloatArray
    """``(nx,)`` the cells' centres along x [m]."""
    ys_m: FloatArray
    """``(ny,)`` the cells' centres along y [m]."""
    errors_m: FloatArray
    """``(ny, nx)`` horizontal error of the fix [m]; NaN where there is none."""
    nearest_errors_m: FloatArray
    """``(ny, nx)`` error of the intersection nearest the truth (what a prior would pick) [m]."""
    status: NDArray[np.str_]
    """``(ny, nx)`` each fix's status (:class:`~optiloc.solve.FixStatus` values, or ``does_not_fit``)."""
    dop: FloatArray
    """``(ny, nx)`` metres of position per metre of distance-difference error at the true point."""
    choice: NDArray[np.str_] | None = None
    """``(ny, nx)`` with amplitudes, where several crossings lay in the room: ``right`` (they chose the one
    nearest the truth), ``wrong``, or ``undecided`` (still ambiguous); empty elsewhere."""

    def summary(self) -> dict[str, Any]:
        """JSON-ready: point and status counts, mean and maximum errors [m] of the fix as chosen and of
        the intersection nearest the truth, median and maximum DOP."""
        finite = self.errors_m[np.isfinite(self.errors_m)]
        nearest = self.nearest_errors_m[np.isfinite(self.nearest_errors_m)]
        values, counts = np.unique(self.status, return_counts=True)
        choices: dict[str, int] | None = None
        if self.choice is not None:
            choices = {kind: int(np.sum(self.choice == kind)) for kind in ("right", "wrong", "undecided")}
        return {
            "points": int(self.errors_m.size),
            "statuses": {str(v): int(c) for v, c in zip(values, counts, strict=True)},
            "max_error_m": float(finite.max()) if finite.size else math.nan,
            "mean_error_m": float(finite.mean()) if finite.size else math.nan,
            "max_error_nearest_m": float(nearest.max()) if nearest.size else math.nan,
            "mean_error_nearest_m": float(nearest.mean()) if nearest.size else math.nan,
            "median_dop": float(np.median(self.dop)),
            "max_dop": float(np.max(self.dop)),
            "amplitude_choices": choices,
        }


def error_grid(
    scenario: Scenario,
    spacing_m: float = 0.2,
    noise: NoiseSpec | None = None,
    *,
    rng: int | np.random.Generator = 0,
    method: PhaseMethod = "xcorr",
    progress: Callable[[int, int], None] | None = None,
    amplitudes: bool = False,
) -> GridResult:
    """One fix at the centre of every cell of the floor (paper 002 Fig. 6).

    Parameters
    ----------
    scenario : Scenario
    spacing_m : float
        Side of the square cells [m] (the paper: 0.2).
    noise : NoiseSpec, optional
        Measurement noise; none if omitted.
    rng : int or Generator
        Seed or generator of the noise.
    method : {"xcorr", "iq"}
        The phase detector, where the signal chain runs.
    progress : callable, optional
        Called as ``progress(done, total)`` with the points done so far after each row of cells.
    amplitudes : bool
        Let the tones' amplitudes choose among crossings (RSS-aided TDOA), and say how they chose.

    Returns
    -------
    GridResult

    Notes
    -----
    Paper 002 [1]_ section 4, Fig. 6: the receiver at the centre of every cell of a 0.2 m grid on the
    floor.

    References
    ----------
    .. [1] X. Zhao and J. Lin, "An algorithm for indoor photo diode-based visible light positioning" (venue,
       year and DOI not verified).
    """
    if not (math.isfinite(spacing_m) and 0.0 < spacing_m <= min(scenario.room.width_m, scenario.room.depth_m)):
        raise InputError(f"grid spacing must be in (0, room side] m, got {spacing_m!r}")
    xs = np.arange(spacing_m / 2.0, scenario.room.width_m, spacing_m)  # the cells' centres
    ys = np.arange(spacing_m / 2.0, scenario.room.depth_m, spacing_m)
    generator = np.random.default_rng(rng)
    errors = np.full((len(ys), len(xs)), math.nan)
    nearest = np.full_like(errors, math.nan)
    status = np.empty(errors.shape, dtype="<U20")  # room for the longest status, "degenerate_geometry"
    choice = np.full(errors.shape, "", dtype="<U9")
    points = np.stack(np.meshgrid(xs, ys, indexing="xy"), axis=-1)
    unit = tdoa_covariance(points, scenario.leds_m, scenario.receiver, 1.0)
    dop = np.sqrt(np.clip(unit[..., 0, 0] + unit[..., 1, 1], 0.0, None))
    for iy in range(len(ys)):
        for ix in range(len(xs)):
            point = points[iy, ix]
            if not scenario.fits(point):  # a photodiode would be through the wall
                status[iy, ix] = "does_not_fit"
                continue
            fix = _fix(scenario, point, noise, generator, method, amplitudes=amplitudes)
            status[iy, ix] = fix.status.value
            if fix.status.has_position:
                errors[iy, ix] = np.linalg.norm(fix.position_m[:2] - point)
                # what a prior would pick: the intersection nearest the truth, chosen or not
                candidates = [fix.position_m, *fix.alternatives]
                distances = [float(np.linalg.norm(c[:2] - point)) for c in candidates]
                nearest[iy, ix] = min(distances)
                if len(fix.amplitude_misfits) > 1:  # several crossings in the room: the amplitudes chose
                    right = distances[0] == min(distances[: len(fix.amplitude_misfits)])
                    choice[iy, ix] = (
                        "undecided" if fix.status is FixStatus.AMBIGUOUS else ("right" if right else "wrong")
                    )
        if progress is not None:
            progress((iy + 1) * len(xs), errors.size)
    return GridResult(xs, ys, errors, nearest, status, dop, choice if amplitudes else None)


def room_sweep(
    sizes_m: Any,
    noise: NoiseSpec | None,
    *,
    points_per_side: int = 25,
    azimuth_deg: float = 30.0,
    length_m: float = 0.127,
    reflectivity: float | None = None,
    rng: int = 0,
    method: PhaseMethod = "xcorr",
    progress: Callable[[int, int], None] | None = None,
) -> list[dict[str, Any]]:
    """Mean and maximum error over the floor of ``s x s x s`` rooms (paper 002 Fig. 5).

    Parameters
    ----------
    sizes_m : array_like
        The rooms' sides [m]; the layout is scaled with the room (:func:`paper_scenario`).
    noise : NoiseSpec or None
        Measurement noise.
    points_per_side : int
        Grid cells along each wall.
    azimuth_deg, length_m : float
        The receiver's azimuth [deg] and length [m].
    reflectivity : float, optional
        The walls reflect this fraction (first-order, diffuse); they do not if omitted.
    rng : int
        Noise seed, the same for every room.
    method : {"xcorr", "iq"}
        The phase detector, where the signal chain runs.
    progress : callable, optional
        Called as ``progress(done, total)`` with the points done so far in all the rooms.

    Returns
    -------
    list of dict
        Per room its ``size_m`` and :meth:`GridResult.summary`.

    Notes
    -----
    Paper 002 [1]_ section 4, Fig. 5 (rooms from 1 x 1 x 1 to 5 x 5 x 5 m^3); the layout scaled with
    the room is optiloc's reading (:func:`paper_scenario`).

    References
    ----------
    .. [1] X. Zhao and J. Lin, "An algorithm for indoor photo diode-based visible light positioning" (venue,
       year and DOI not verified).
    """
    sizes = np.asarray(sizes_m, dtype=np.float64).reshape(-1)
    # each room's grid has points_per_side cells a side: its centres run from s / 2n to s - s / 2n
    per_room = points_per_side**2
    total = per_room * len(sizes)
    rows = []
    for index, size in enumerate(sizes):
        scenario = paper_scenario(float(size), azimuth_deg=azimuth_deg, length_m=length_m)
        if reflectivity is not None:
            scenario = with_reflections(scenario, reflectivity)

        def advance(done: int, _room_total: int, before: int = index * per_room) -> None:
            if progress is not None:  # this room's count, after the rooms before it
                progress(before + done, total)

        result = error_grid(scenario, float(size) / points_per_side, noise, rng=rng, method=method, progress=advance)
        rows.append({"size_m": float(size), **result.summary()})
    return rows


def with_reflections(scenario: Scenario, reflectivity: float) -> Scenario:
    """The same scenario with walls reflecting ``reflectivity`` (a fraction in [0, 1]; first-order
    diffuse reflections reach the photodiodes)."""
    room = replace(scenario.room, reflectivity=reflectivity)
    return Scenario(room, replace(scenario.link, room=room))
