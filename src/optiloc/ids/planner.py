"""The frequency planner: identifier frequencies a camera can tell apart, and codes for a beacon map.

Constraints (paper 000 section II.B.2, taken further): every frequency at or above the flicker floor
(65 Hz: people see modulation below it) and at most a maximum; each identifier's alias lands on an FFT
bin of the analysis window (bin width ``fps / N``) at least ``guard_bins`` from DC, from ``fps/2`` and
from every other identifier's alias; for square-wave modulation, the aliases of every odd harmonic up
to ``harmonic_order`` also stay ``guard_bins`` from every other identifier's fundamental alias (a
harmonic on another identifier's bin would make a beacon look like one it is not).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np

from optiloc._validate import positive
from optiloc.beacons import BeaconMap
from optiloc.errors import InputError
from optiloc.ids.alias import alias_bin, alias_frequency
from optiloc.ids.codes import (
    COLOURS,
    SCHEMES,
    Code,
    Scheme,
    assign_codes,
    code_table,
    enumerate_codes,
    select_codes,
)

__all__ = ["DEFAULT_FLICKER_FLOOR_HZ", "Plan", "PlanError", "Waveform", "plan_frequencies"]

DEFAULT_FLICKER_FLOOR_HZ = 65.0
"""Paper 000: "users' ability to see light modulation up to 65 Hz"."""

Waveform = Literal["sine", "square"]


class PlanError(InputError):
    """The requested plan is impossible; the message says which constraint binds."""


@dataclass(frozen=True)
class Plan:
    """Identifier frequencies and codes for one camera and one analysis window.

    Attributes
    ----------
    fps : float
        Frame rate [Hz].
    frames : int
        Frames per analysis window; the bin width is ``fps / frames``.
    frequencies : tuple of float
        Identifier frequencies [Hz], ascending.
    alias_bins : tuple of int
        The FFT bin each identifier shows up in.
    colours : tuple of str
    scheme : str
        ``at-least-one`` or ``every-colour`` (:func:`optiloc.ids.codes.capacity`).
    codes : tuple of Code
        One code per beacon asked for, in the order they are assigned, ``min_distance`` apart.
    waveform, harmonic_order, guard_bins, flicker_floor_hz, max_frequency_hz
        The constraints the plan satisfies.
    """

    fps: float
    frames: int
    frequencies: tuple[float, ...]
    alias_bins: tuple[int, ...]
    colours: tuple[str, ...]
    scheme: str
    codes: tuple[Code, ...]
    waveform: str
    harmonic_order: int
    guard_bins: int
    flicker_floor_hz: float
    max_frequency_hz: float
    beacons_requested: int = 0
    min_distance: int = 2

    @property
    def bin_hz(self) -> float:
        """FFT bin width ``fps / frames`` [Hz]."""
        return self.fps / self.frames

    @property
    def window_s(self) -> float:
        """Analysis window [s]."""
        return self.frames / self.fps

    @property
    def aliases_hz(self) -> tuple[float, ...]:
        """Where each identifier shows up [Hz]."""
        return tuple(float(v) for v in alias_frequency(self.frequencies, self.fps))

    def harmonic_bins(self, frequency_hz: float) -> tuple[int, ...]:
        """Alias bins of the odd harmonics (3, 5, ...) of a square-wave identifier (none for sine)."""
        if self.waveform != "square":
            return ()
        orders = range(3, self.harmonic_order + 1, 2)
        return tuple(int(b) for b in alias_bin([h * frequency_hz for h in orders], self.fps, self.frames))

    def assign(self, beacons: BeaconMap) -> BeaconMap:
        """The beacon map with this plan's codes attached (in id order)."""
        return assign_codes(beacons, self.codes)

    def table(self, beacons: BeaconMap) -> dict[Code, str]:
        """The decoder's lookup for a coded beacon map, checked against this plan's colours and
        frequencies (:func:`optiloc.ids.codes.code_table`)."""
        return code_table(beacons, self.colours, self.frequencies)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready summary; codes as ``{"red": [...], ...}`` mappings."""
        document = asdict(self)
        document["codes"] = [code.as_mapping() for code in self.codes]
        document.update(bin_hz=self.bin_hz, window_s=self.window_s, aliases_hz=list(self.aliases_hz))
        return document


def _alias_sets(
    candidates: np.ndarray, fps: float, frames: int, waveform: str, harmonic_order: int
) -> tuple[np.ndarray, list[np.ndarray]]:
    fundamental = alias_bin(candidates, fps, frames)
    orders = range(3, harmonic_order + 1, 2) if waveform == "square" else range(0)
    harmonics = [alias_bin(candidates * h, fps, frames) for h in orders]
    return fundamental, harmonics


def plan_frequencies(
    fps: float,
    beacons: int,
    *,
    colours: int = 3,
    window_s: float = 0.5,
    flicker_floor_hz: float = DEFAULT_FLICKER_FLOOR_HZ,
    max_frequency_hz: float | None = None,
    waveform: Waveform = "sine",
    harmonic_order: int = 7,
    guard_bins: int = 2,
    scheme: Scheme = "at-least-one",
    min_distance: int = 2,
) -> Plan:
    """Choose identifier frequencies (under-sampled where it helps) and codes for ``beacons`` beacons.

    Parameters
    ----------
    fps : float
        Camera frame rate [Hz].
    beacons : int
        How many beacons need distinct codes.
    colours : int
        Colour channels used: 1 (a monochrome camera, or the luma of a colour one: ``luma``), 2 (red,
        green) or 3 (red, green, blue).
    window_s : float
        Analysis window [s]; ``frames = round(window_s * fps)``, bin width ``fps / frames``.
    flicker_floor_hz, max_frequency_hz : float
        Allowed modulation band [Hz]; the maximum defaults to ``2 fps`` (under-sampling beyond that
        loses signal to the exposure's averaging).
    waveform : {"sine", "square"}
        Square-wave drive adds odd harmonics, kept off the other identifiers up to ``harmonic_order``.
    guard_bins : int
        Smallest distance between aliases, and from DC and ``fps/2`` [bins].
    scheme : {"at-least-one", "every-colour"}
        Code counting (:func:`optiloc.ids.codes.capacity`).
    min_distance : int
        Codes differ in at least this many (colour, frequency) bins (:func:`optiloc.ids.codes.hamming`);
        with 2, one wrong bin decision can never turn a beacon into another.

    Returns
    -------
    Plan
        The fewest frequencies offering ``beacons`` codes ``min_distance`` apart (simplest codes
        first); the lowest such frequencies (least attenuated by the exposure), chosen greedily.

    Raises
    ------
    PlanError
        Saying which constraint binds: the band holds too few separable frequencies, or too many
        codes are needed.
    """
    rate = positive(fps, "frame rate fps [Hz]")
    if int(beacons) != beacons or beacons < 1:
        raise InputError(f"beacons: expected a positive integer, got {beacons!r}")
    if int(colours) != colours or not 1 <= colours <= len(COLOURS):
        raise InputError(f"colours: expected 1, 2 or 3, got {colours!r}")
    if scheme not in SCHEMES:
        raise InputError(f"unknown code scheme {scheme!r}; expected one of {', '.join(SCHEMES)}")
    if waveform not in ("sine", "square"):
        raise InputError(f"waveform: expected 'sine' or 'square', got {waveform!r}")
    if int(guard_bins) != guard_bins or guard_bins < 1:
        raise InputError(f"guard_bins: expected a positive integer, got {guard_bins!r}")
    frames = round(positive(window_s, "window_s [s]") * rate)
    if frames < 8:
        raise InputError(f"window_s = {window_s} s is only {frames} frames at {rate:g} fps; expected at least 8")
    floor = positive(flicker_floor_hz, "flicker_floor_hz [Hz]")
    ceiling = 2.0 * rate if max_frequency_hz is None else positive(max_frequency_hz, "max_frequency_hz [Hz]")
    if ceiling < floor:
        raise PlanError(f"max_frequency_hz {ceiling:g} Hz is below the flicker floor {floor:g} Hz")
    colour_names = ("luma",) if colours == 1 else COLOURS[: int(colours)]
    if int(min_distance) != min_distance or min_distance < 1:
        raise InputError(f"min_distance: expected a positive integer, got {min_distance!r}")

    def enough(count: int) -> bool:  # do `count` frequencies give `beacons` codes far enough apart?
        placeholder = [float(k + 1) for k in range(count)]
        candidates = enumerate_codes(placeholder, colour_names, scheme)
        return len(select_codes(candidates, int(beacons), int(min_distance))) >= beacons

    needed = next((n for n in range(1, 9) if enough(n)), None)
    if needed is None:
        raise PlanError(f"{beacons} beacons on {colours} colour(s) need more than 8 identifier frequencies")
    # candidates: frequencies exactly on a bin of the window (alias on a bin centre), ascending
    bin_hz = rate / frames
    candidates = np.arange(math.ceil(floor / bin_hz), math.floor(ceiling / bin_hz) + 1) * bin_hz
    fundamental, harmonics = _alias_sets(candidates, rate, frames, waveform, int(harmonic_order))
    nyquist_bin = frames // 2
    usable = (fundamental >= guard_bins) & (fundamental <= nyquist_bin - guard_bins)
    chosen: list[int] = []
    for index in np.flatnonzero(usable):
        own = fundamental[index]
        others_fundamental = fundamental[chosen]
        if chosen and np.min(np.abs(others_fundamental - own)) < guard_bins:
            continue
        clash = False
        for series in harmonics:  # its harmonics against the others' fundamentals, and the reverse
            if chosen and (
                np.min(np.abs(others_fundamental - series[index])) < guard_bins
                or np.min(np.abs(series[chosen] - own)) < guard_bins
            ):
                clash = True
                break
        if clash:
            continue
        chosen.append(int(index))
        if len(chosen) == needed:
            break
    if len(chosen) < needed:
        raise PlanError(
            f"only {len(chosen)} identifier frequencies fit between {floor:g} and {ceiling:g} Hz at {rate:g} fps "
            f"with {bin_hz:.3g} Hz bins and {guard_bins}-bin guards; {beacons} beacons on {colours} colour(s) "
            f"need {needed} ({scheme}). Lengthen the window, raise the maximum frequency, use more colours, "
            "or narrow the guard"
        )
    frequencies = tuple(float(candidates[i]) for i in chosen)
    codes = tuple(select_codes(enumerate_codes(frequencies, colour_names, scheme), int(beacons), int(min_distance)))
    return Plan(
        fps=rate,
        frames=frames,
        frequencies=frequencies,
        alias_bins=tuple(int(fundamental[i]) for i in chosen),
        colours=colour_names,
        scheme=scheme,
        codes=codes,
        waveform=waveform,
        harmonic_order=int(harmonic_order),
        guard_bins=int(guard_bins),
        flicker_floor_hz=floor,
        max_frequency_hz=ceiling,
        beacons_requested=int(beacons),
        min_distance=int(min_distance),
    )
