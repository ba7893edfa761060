"""The front end of one rolling-shutter photo: spots as real sensors make them, named by their stripes.

A phone photo of ceiling LEDs is not what a tracker sees in a video: each LED is a blob tens to
hundreds of pixels across, its bright stripes clipped, crossed by dark stripes as wide as half a
modulation period or more (PWM), on a background that vignetting and room light make uneven, saved
as an 8-bit JPEG; windows, screens and unmodulated lamps are as bright. Every scale here comes from
the camera and the beacon plan, none from a pixel constant:

* the background is smooth (room light times vignetting): a low-order polynomial fitted to block
  means with the bright blocks left out (:func:`photo_background`); the noise is the blocks' own;
* pixels above it by :data:`THRESHOLD_SIGMA` noise levels are bridged along the readout axis only,
  across the longest dark stretch the lowest identifier can paint (a whole period at the slowest row
  rate and LED clock allowed), so a striped LED is one blob (:func:`find_photo_spots`);
* each blob's stripe frequency (:func:`optiloc.ids.measure_stripes`), then one common row-rate scale
  for all of a photo's blobs (:func:`row_rate_scale`): a readout clock a few percent off moves every
  frequency by the same factor, while each LED's own clock error does not;
* blobs that are cut by the image edge, too small to carry the stripes that would separate the
  identifiers, unmodulated (a window), or whose frequency is no identifier's are listed with the
  reason and never used; two blobs with one identifier (a reflection) both go to the solver, whose
  blunder rejection keeps one.

The centroid is the background-subtracted intensity-weighted mean over the blob's box (other blobs
masked out); its standard deviation (:func:`blob_centroid_sigma_px`) adds the pixel noise, what the stripes
leave in a weighted mean of a blob they cut, and the pull of shading across it. Given the LEDs'
diameter, the perspective term (the image of a disc's centre is not its image's centroid) is taken
out after a first pose (:func:`perspective_offsets`), and the pose solved again.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from optiloc.beacons import BeaconMap
from optiloc.camera import CameraModel
from optiloc.errors import InputError
from optiloc.geometry import disc_rim, global_to_body, unit_vectors
from optiloc.ids import StripeMeasure, measure_stripes

__all__ = [
    "FREQUENCY_TOLERANCE",
    "ROW_RATE_TOLERANCE",
    "THRESHOLD_SIGMA",
    "PhotoSpot",
    "blob_centroid_sigma_px",
    "bridge_rows",
    "check_separable",
    "find_photo_spots",
    "name_spots",
    "perspective_offsets",
    "photo_background",
    "photo_spots",
    "row_rate_scale",
    "separable_spacing_hz",
    "stripe_frequency",
    "stripe_identifiers",
]

FloatArray = NDArray[np.float64]
THRESHOLD_SIGMA = 8.0
"""A spot's pixels stand this many background noise levels above the background."""
ROW_RATE_TOLERANCE = 0.02
"""Default largest share by which the true row rate differs from the camera file's."""
FREQUENCY_TOLERANCE = 0.03
"""Default largest share by which an LED's frequency differs from its nominal value."""
MIN_SPOT_PX = 5
"""Blobs narrower than this (in either direction) are noise, a hot pixel or a star-like glint [px]."""
_BLOCK_PX = 64
"""Side of the blocks the background is fitted to [px]."""
_BACKGROUND_DEGREE = 4
"""Degree of the background polynomial in u and v (vignetting is radial: ``r^2``, ``r^4``)."""
_J2_ENVELOPE = 1.1
"""``|J2(x)|`` stays below this times ``sqrt(2 / (pi x))`` for all ``x > 0`` (at most 1.09 near x = 3.3)."""
_EDGE_PX = 2
"""A blob this close to the image edge may be cut by it (its faint rim lies below the threshold) [px]."""
_MIN_STRIPES = 2.0
"""Fewest stripe periods across a spot for its frequency to be read at all."""


@dataclass(frozen=True)
class PhotoSpot:
    """One blob of a photo and what became of it.

    Attributes
    ----------
    box : tuple of int
        ``u0, u1, v0, v1``, inclusive [px].
    area_px : int
        Pixels above the threshold (after bridging).
    centroid_px : ndarray, shape (2,)
        Background-subtracted intensity-weighted centroid ``(u, v)`` [px].
    sigma_px : float
        Its standard deviation per axis (:func:`blob_centroid_sigma_px`) [px].
    clipped : bool
        Pixels at the image's largest value (a saturated core).
    stripes : StripeMeasure
        Its stripe frequency at the camera file's row rate.
    beacon_id : str or None
        The beacon it was named after (``None``: unidentified).
    status : str
        ``identified``, ``used``, ``rejected`` (by the solver's blunder test), or why it is not a beacon:
        ``edge``, ``small``, ``no-stripes``, ``no-identifier``, ``ambiguous``, ``unresolved``.
    reason : str
        The reason in words.
    """

    box: tuple[int, int, int, int]
    area_px: int
    centroid_px: FloatArray
    sigma_px: float
    clipped: bool
    stripes: StripeMeasure
    beacon_id: str | None = None
    status: str = "unidentified"
    reason: str = ""

    def as_dict(self) -> dict[str, object]:
        return {
            "box_px": list(self.box), "area_px": self.area_px,
            "centroid_px": [round(float(v), 3) for v in self.centroid_px], "sigma_px": round(self.sigma_px, 4),
            "clipped": self.clipped, "frequency_hz": _rounded(self.stripes.frequency_hz),
            "stripes": round(self.stripes.stripes, 2), "extent_rows": self.stripes.extent_rows,
            "beacon_id": self.beacon_id, "status": self.status, "reason": self.reason,
        }  # fmt: skip


def _rounded(value: float) -> float | None:
    return round(value, 2) if math.isfinite(value) else None


def photo_background(plane: NDArray[np.generic]) -> tuple[NDArray[np.float32], float]:
    """The smooth background of a photo ``(H, W)`` and its noise standard deviation [pixel values].

    Block means (:data:`_BLOCK_PX` square) are fitted by a polynomial of degree
    :data:`_BACKGROUND_DEGREE` in ``u, v``, first to the darker half of the blocks, then to every block
    within 3 robust deviations above the fit (spots and windows stay out), until the blocks kept
    settle. The noise is the median over the kept blocks of each block's own standard deviation (at
    least a value quantum's ``1/sqrt(12)``).
    """
    image = np.asarray(plane, dtype=np.float32)
    height, width = image.shape
    rows, cols = max(height // _BLOCK_PX, 1), max(width // _BLOCK_PX, 1)
    cropped = image[: rows * _BLOCK_PX, : cols * _BLOCK_PX] if height >= _BLOCK_PX and width >= _BLOCK_PX else image
    # about the median: E[x^2] - E[x]^2 in float32 keeps its digits at a 16-bit level too
    offset = float(np.median(cropped[:: _BLOCK_PX // 4, :: _BLOCK_PX // 4]))
    centred = cropped - np.float32(offset)
    means = cv2.resize(centred, (cols, rows), interpolation=cv2.INTER_AREA).astype(np.float64)
    squares = cv2.resize(centred * centred, (cols, rows), interpolation=cv2.INTER_AREA).astype(np.float64)
    spread = np.sqrt(np.clip(squares - means**2, 0.0, None))
    v, u = np.mgrid[0:rows, 0:cols]
    x, y = (u.ravel() + 0.5) / cols - 0.5, (v.ravel() + 0.5) / rows - 0.5
    terms = np.column_stack(
        [x**i * y**j for i in range(_BACKGROUND_DEGREE + 1) for j in range(_BACKGROUND_DEGREE + 1 - i)]
    )
    values = means.ravel()
    # start from the darker half: windows and spots can cover a good part of a photo, never most of it
    keep = values <= np.median(values)
    for _ in range(8):
        if np.count_nonzero(keep) < terms.shape[1] * 2:
            fit = np.full(len(values), float(np.median(values)))
            break
        coefficients, *_ = np.linalg.lstsq(terms[keep], values[keep], rcond=None)
        fit = terms @ coefficients
        residual = values - fit
        deviation = 1.4826 * float(np.median(np.abs(residual[keep]))) + 1e-6
        updated = residual < 3.0 * deviation  # only blocks brighter than the fit are light, not background
        if np.array_equal(updated, keep):
            break
        keep = updated
    noise = max(float(np.median(spread.ravel()[keep])) if keep.any() else 0.0, 1.0 / math.sqrt(12.0))
    # the polynomial at every pixel, in the blocks' coordinates (pixel u's is (u + 1/2) / (cols B) - 1/2):
    # sum over j of y^j times (sum over i of c_ij x^i)
    if np.count_nonzero(keep) < terms.shape[1] * 2:
        return np.full((height, width), np.float32(offset + float(fit[0]))), noise
    x_px = ((np.arange(width) + 0.5) / (cols * _BLOCK_PX) - 0.5).astype(np.float32)
    y_px = ((np.arange(height) + 0.5) / (rows * _BLOCK_PX) - 0.5).astype(np.float32)
    background = np.full((height, width), np.float32(offset))
    powers = [(i, j) for i in range(_BACKGROUND_DEGREE + 1) for j in range(_BACKGROUND_DEGREE + 1 - i)]
    for j in range(_BACKGROUND_DEGREE + 1):
        row = sum((np.float32(c) * x_px**i for (i, jj), c in zip(powers, coefficients, strict=True) if jj == j),
                  start=np.zeros(width, dtype=np.float32))  # fmt: skip
        background += np.outer(y_px**j, row)
    return background, noise


def bridge_rows(row_rate_hz: float, lowest_hz: float, rate_tolerance: float, frequency_tolerance: float) -> int:
    """The longest dark stretch along the readout axis inside one spot [rows]: a whole period of the
    lowest identifier at the slowest LED clock and the fastest row rate allowed (any duty cycle's off
    part is shorter)."""
    period = row_rate_hz * (1.0 + rate_tolerance) / (lowest_hz * (1.0 - frequency_tolerance))
    return math.ceil(period) + 1


def find_photo_spots(
    plane: NDArray[np.generic], background: NDArray[np.float32], noise: float, bridge: int, readout: str = "rows"
) -> tuple[NDArray[np.int32], FloatArray]:
    """Blobs of a photo: labels ``(H, W)`` and their statistics ``(n, 5)``: ``u0, v0, width, height,
    area`` (OpenCV's ``CC_STAT`` order), label ``k + 1`` for row ``k``.

    Pixels more than :data:`THRESHOLD_SIGMA` noise levels above the background are closed along the
    readout axis by ``bridge`` pixels (rows: a vertical line), then 8-connected; blobs narrower than
    :data:`MIN_SPOT_PX` either way are dropped.
    """
    mask = ((np.asarray(plane, dtype=np.float32) - background) > THRESHOLD_SIGMA * noise).astype(np.uint8)
    kernel = np.ones((bridge, 1) if readout == "rows" else (1, bridge), dtype=np.uint8)
    # OpenCV's default border: a blob cut by the image edge stays in touch with it after the closing
    closed = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, kernel)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(closed, connectivity=8, ltype=cv2.CV_32S)
    stats = stats[1:].astype(np.float64)  # row 0 is the background
    keep = (stats[:, 2] >= MIN_SPOT_PX) & (stats[:, 3] >= MIN_SPOT_PX)
    relabel = np.zeros(count, dtype=np.int32)
    relabel[1:][keep] = np.arange(1, np.count_nonzero(keep) + 1, dtype=np.int32)
    return relabel[np.asarray(labels, dtype=np.intp)], stats[keep, :5]


def blob_centroid_sigma_px(
    weights: FloatArray, u: FloatArray, v: FloatArray, noise: float, stripes: StripeMeasure, row_rate_hz: float,
    shading: tuple[float, float], radii_px: tuple[float, float], readout: str = "rows",
) -> float:  # fmt: skip
    """Standard deviation of a blob's weighted centroid [px] (the larger axis), three terms in quadrature.

    * Pixel noise through the weighted mean: ``sqrt(sum (x - x_c)^2) noise / sum w`` (the background's
      noise: the LED's own shot noise is left out, which the stripe term below dwarfs).
    * The stripes: a weighted mean of a blob they cut is pulled along the readout axis towards its
      brighter lines. For a round blob of radius ``R`` lines (a chord profile ``2 sqrt(R^2 - y^2)``) lit
      at ``1 + m cos(k y + phi)`` the pull is ``2 m J2(k R) / k``; over the stripes' unknown phase its
      RMS is ``sqrt(2) m |J2(k R)| / k``, taken through the envelope ``1.1 sqrt(2 / (pi x))`` of
      ``|J2(x)|`` (above it everywhere: a blob's radius is known too roughly to trust J2's zeros);
      ``m`` the measured depth, ``k = 2 pi f / row_rate``. A Gaussian blob is pulled far less
      (``exp(-k^2 s^2 / 2)``): the bound is conservative for it.
    * Shading (vignetting, uneven room light) across the blob: a relative gradient ``g`` pulls a weighted
      mean of a round blob by ``R^2 g / 4`` per axis (``shading``: the background's relative gradient
      ``(g_u, g_v)`` [1/px]; ``radii_px``: the blob's half-widths along u and v).
    """
    total = float(weights.sum())
    if not total > 0:
        return math.inf
    cu, cv = float((weights * u).sum() / total), float((weights * v).sum() / total)
    spread = max(float(((u - cu) ** 2).sum()), float(((v - cv) ** 2).sum()))
    along = max(radii_px[1] if readout == "rows" else radii_px[0], 1.0)
    pull = 0.0
    if stripes.detected and math.isfinite(stripes.depth):
        k = 2 * math.pi * stripes.frequency_hz / row_rate_hz
        pull = math.sqrt(2.0) * stripes.depth * _J2_ENVELOPE * math.sqrt(2.0 / (math.pi * k * along)) / k
    shade = math.hypot(radii_px[0] ** 2 * shading[0], radii_px[1] ** 2 * shading[1]) / 4.0
    return math.sqrt((math.sqrt(spread) * noise / total) ** 2 + pull**2 + shade**2)


def perspective_offsets(
    camera: CameraModel, centres_m: FloatArray, position_m: FloatArray, rotation: Rotation, diameter_m: float
) -> FloatArray:
    """How far ``(n, 2)`` [px] the centroid of a round LED's image (facing down, ``diameter_m`` across)
    lies from the image of its centre, seen from a pose: the perspective term a blob's centroid carries,
    of order ``f (r / d)^2`` (the area centroid of the projected rim, by the shoelace formula)."""
    rim = disc_rim(centres_m, np.broadcast_to([0.0, 0.0, -1.0], np.shape(centres_m)), diameter_m / 2.0)
    pixels = camera.model_pixels(unit_vectors(global_to_body(rotation, rim - position_m)))
    centres = camera.model_pixels(unit_vectors(global_to_body(rotation, centres_m - position_m)))
    x, y = pixels[..., 0], pixels[..., 1]
    x1, y1 = np.roll(x, -1, axis=-1), np.roll(y, -1, axis=-1)
    cross = x * y1 - x1 * y
    area = cross.sum(axis=-1) / 2.0
    centroid = np.stack([((x + x1) * cross).sum(-1), ((y + y1) * cross).sum(-1)], axis=-1) / (6.0 * area[:, None])
    return np.asarray(np.nan_to_num(centroid - centres))


def separable_spacing_hz(
    frequency_hz: float, extent_rows: float, row_rate_hz: float, frequency_tolerance: float
) -> float:
    """The smallest spacing of two identifiers near ``frequency_hz`` that a spot ``extent_rows`` long
    tells apart [Hz]: each LED may be ``frequency_tolerance`` off, and the frequency read from the spot
    is uncertain by a quarter of its spectral resolution ``row_rate / extent`` (after the common row-rate
    scale is taken out)."""
    return 2.0 * (frequency_tolerance * frequency_hz + 0.25 * row_rate_hz / max(extent_rows, 1.0))


def row_rate_scale(
    measured_hz: FloatArray, nominal_hz: FloatArray, rate_tolerance: float, frequency_tolerance: float
) -> tuple[float, int]:
    """The common factor ``s`` that maps the frequencies read at the camera file's row rate onto
    identifiers, and how many it maps: ``s`` within ``1 +- rate_tolerance`` maximising the spots
    whose ``s f`` is within ``frequency_tolerance`` of an identifier, then refined by least squares
    over those (``1.0`` with no frequency).

    Notes
    -----
    ``s`` is the true row rate over the file's: a spot of ``c`` stripes per row at ``f = c
    row_rate_file`` is really at ``c row_rate_true``.
    """
    measured = np.asarray(measured_hz, dtype=np.float64)
    nominal = np.sort(np.asarray(nominal_hz, dtype=np.float64))
    measured = measured[np.isfinite(measured)]
    if len(measured) == 0 or len(nominal) == 0:
        return 1.0, 0
    candidates = (nominal[None, :] / measured[:, None]).ravel()
    candidates = np.concatenate([[1.0], candidates[np.abs(candidates - 1.0) <= rate_tolerance]])
    best, best_count, best_cost = 1.0, -1, math.inf
    for scale in candidates:
        scaled = scale * measured
        nearest = nominal[np.argmin(np.abs(scaled[:, None] - nominal[None, :]), axis=1)]
        inside = np.abs(scaled - nearest) <= frequency_tolerance * nearest
        count = int(np.count_nonzero(inside))
        if count == 0:
            continue
        # least squares over the spots it maps: s = sum f n / sum f^2, kept inside the allowed range
        refined = float(np.clip((measured[inside] * nearest[inside]).sum() / (measured[inside] ** 2).sum(),
                                1.0 - rate_tolerance, 1.0 + rate_tolerance))  # fmt: skip
        cost = float((((refined * measured[inside] - nearest[inside]) / nearest[inside]) ** 2).sum())
        if count > best_count or (count == best_count and cost < best_cost):
            best, best_count, best_cost = refined, count, cost
    return best, max(best_count, 0)


def stripe_frequency(code: Mapping[str, Any], beacon_id: str) -> float:
    """The one identifier frequency of a stripe-identified beacon's code [Hz] (any one channel).

    Raises
    ------
    InputError
        Not exactly one frequency, or one that is not a finite positive number.
    """
    values = [f for channel in code.values() for f in channel]
    if len(values) != 1:
        raise InputError(f"beacon {beacon_id}: stripe identification needs one frequency per beacon, got {dict(code)}")
    value = values[0]
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise InputError(f"beacon {beacon_id}: a stripe frequency must be a positive number of Hz, got {value!r}")
    return float(value)


def stripe_identifiers(beacons: BeaconMap) -> dict[float, str]:
    """Identifier frequency [Hz] -> beacon id of a stripe-identified map (:func:`stripe_frequency`).

    Raises
    ------
    InputError
        A beacon without its one frequency, or two beacons with the same one.
    """
    identifiers: dict[float, str] = {}
    for beacon_id in beacons.ids:
        frequency = stripe_frequency(beacons.codes.get(beacon_id, {}), beacon_id)
        if frequency in identifiers:
            raise InputError(f"beacons {identifiers[frequency]} and {beacon_id} both have {frequency:g} Hz")
        identifiers[frequency] = beacon_id
    return identifiers


def check_separable(frequencies: Iterable[float], extent_rows: float, row_rate_hz: float, tolerance: float) -> None:
    """Refuse identifiers closer than a spot ``extent_rows`` long tells apart with LEDs ``tolerance`` off
    (:func:`separable_spacing_hz` at the higher of each pair; ``inf`` rows: the LEDs' tolerance alone).

    Raises
    ------
    InputError
        Naming the pair and the spacing needed.
    """
    ordered = sorted(frequencies)
    for low, high in itertools.pairwise(ordered):
        needed = separable_spacing_hz(high, extent_rows, row_rate_hz, tolerance)
        if high - low < needed * (1.0 - 1e-9):  # a plan spaced exactly so passes, its rounding aside
            size = f"a spot {extent_rows:.0f} rows long" if math.isfinite(extent_rows) else "the decoder"
            raise InputError(
                f"stripes: {low:g} and {high:g} Hz are closer than {size} tells apart with LEDs "
                f"{100 * tolerance:g} % off (needs {needed:.0f} Hz)"
            )


def name_spots(
    spots: list[PhotoSpot],
    identifiers: dict[float, str],
    row_rate_hz: float,
    *,
    rate_tolerance: float = ROW_RATE_TOLERANCE,
    frequency_tolerance: float | None = None,
) -> tuple[list[PhotoSpot], float]:
    """Each spot named by its stripes after one common row-rate scale (:func:`row_rate_scale`); the
    spots that cannot be named say why. Returns the spots and the scale.

    ``frequency_tolerance``: how far an LED may be off its frequency (a share); ``None``: as far as the
    identifiers' spacing lets each spot tell its neighbours apart, at most :data:`FREQUENCY_TOLERANCE`
    (a plan made for exact LEDs is read as such).
    """
    if not identifiers:
        raise InputError("identifiers: need at least one frequency")
    nominal = np.array(sorted(identifiers))
    gaps = np.concatenate([[math.inf], np.diff(nominal), [math.inf]])
    spacing = np.minimum(gaps[:-1], gaps[1:])  # each identifier's nearest neighbour
    cap = FREQUENCY_TOLERANCE if frequency_tolerance is None else frequency_tolerance
    # the joint scale counts a spot within the LEDs' share of an identifier, never beyond half a spacing
    share = min(cap, float(np.min(spacing / (2.0 * nominal)))) if len(nominal) > 1 else cap
    readable = [
        s for s in spots if s.status == "unidentified" and s.stripes.detected and s.stripes.stripes >= _MIN_STRIPES
    ]
    scale, _ = row_rate_scale(np.array([s.stripes.frequency_hz for s in readable]), nominal, rate_tolerance, share)
    alone = len(readable) < 2  # one spot alone cannot tell the row rate's error from its LED's
    if alone:
        scale = 1.0
    named = []
    for spot in spots:
        if spot.status != "unidentified":
            named.append(spot)
            continue
        found = spot.stripes
        if not found.detected:
            named.append(
                replace(spot, status="no-stripes", reason="no stripes stand out of the noise (unmodulated light)")
            )
            continue
        if found.stripes < _MIN_STRIPES:
            why = f"{found.stripes:.1f} stripes across {found.extent_rows} rows; a frequency needs {_MIN_STRIPES:g}"
            named.append(replace(spot, status="small", reason=why))
            continue
        frequency = scale * found.frequency_hz
        k = int(np.argmin(np.abs(nominal - frequency)))
        resolution = 0.25 * row_rate_hz / found.extent_rows  # the frequency read from this spot: within this
        allowed = (0.5 * spacing[k] - resolution) / nominal[k]  # the LED share its neighbours leave
        tolerance = min(cap, allowed) if frequency_tolerance is None else frequency_tolerance
        if tolerance < 0 or 0.5 * spacing[k] < tolerance * nominal[k] + resolution:
            needed = separable_spacing_hz(nominal[k], found.extent_rows, row_rate_hz, max(tolerance, 0.0))
            why = (f"{found.extent_rows} rows cannot tell {nominal[k]:g} Hz from a neighbour {spacing[k]:g} Hz away "
                   f"(needs {needed:.0f} Hz)")  # fmt: skip
            named.append(replace(spot, status="unresolved", reason=why))
            continue
        # this LED's own share, and the scale's error: fitted to the other spots, each within its share
        # (alone: the row rate's tolerance), never beyond half the spacing (no neighbour's frequency)
        spread = tolerance + (rate_tolerance if alone else tolerance)
        reach = np.minimum(spread * nominal + resolution, 0.5 * spacing)
        within = np.flatnonzero(np.abs(frequency - nominal) <= reach)
        if len(within) == 0:
            named.append(replace(spot, status="no-identifier", reason=f"{frequency:.0f} Hz is no beacon's frequency"))
            continue
        if len(within) > 1:
            why = f"{frequency:.0f} Hz could be {' or '.join(f'{nominal[w]:g}' for w in within)} Hz"
            named.append(replace(spot, status="ambiguous", reason=why))
            continue
        why = f"{frequency:.0f} Hz at the photo's row rate"
        named.append(replace(spot, status="identified", reason=why, beacon_id=identifiers[float(nominal[within[0]])]))
    return named, scale


def photo_spots(
    plane: NDArray[np.generic],
    background: NDArray[np.float32],
    noise: float,
    labels: NDArray[np.int32],
    stats: FloatArray,
    row_rate_hz: float,
    band_hz: tuple[float, float],
    margin: int,
    *,
    readout: str = "rows",
    top: float = 255.0,
) -> list[PhotoSpot]:
    """Each blob measured: its box grown by ``margin`` (its faint rim), other blobs masked out, the
    background subtracted; centroid, its sigma, stripes. A blob touching the image edge is marked
    ``edge`` (its centroid is cut)."""
    image = np.asarray(plane, dtype=np.float32)
    height, width = image.shape
    spots = []
    for k, (u0, v0, w, h, area) in enumerate(stats.astype(np.int64)):
        box = (int(u0), int(u0 + w - 1), int(v0), int(v0 + h - 1))
        a0, a1 = max(box[0] - margin, 0), min(box[1] + margin, width - 1)
        b0, b1 = max(box[2] - margin, 0), min(box[3] + margin, height - 1)
        own = labels[b0 : b1 + 1, a0 : a1 + 1]
        free = (own == 0) | (own == k + 1)
        patch = np.where(free, image[b0 : b1 + 1, a0 : a1 + 1] - background[b0 : b1 + 1, a0 : a1 + 1], 0.0)
        weights = np.clip(patch, 0.0, None).astype(np.float64)  # noise below the background would weigh negatively
        rows, cols = np.mgrid[b0 : b1 + 1, a0 : a1 + 1]
        total = float(weights.sum())
        centroid = (
            np.array([(weights * cols).sum() / total, (weights * rows).sum() / total])
            if total > 0
            else np.full(2, np.nan)
        )
        clipped = bool(np.any(image[b0 : b1 + 1, a0 : a1 + 1][own == k + 1] >= top - 0.5))
        found = measure_stripes(patch, row_rate_hz, band_hz, readout=readout)
        level = float(background[(b0 + b1) // 2, (a0 + a1) // 2])
        shading = (
            abs(float(background[(b0 + b1) // 2, a1] - background[(b0 + b1) // 2, a0])) / max(a1 - a0, 1),
            abs(float(background[b1, (a0 + a1) // 2] - background[b0, (a0 + a1) // 2])) / max(b1 - b0, 1),
        )
        sigma = blob_centroid_sigma_px(
            weights, cols.astype(np.float64), rows.astype(np.float64), noise, found, row_rate_hz,
            (shading[0] / max(level, 1e-9), shading[1] / max(level, 1e-9)), (w / 2.0, h / 2.0), readout,
        )  # fmt: skip
        spot = PhotoSpot(box, int(area), centroid, sigma, clipped, found)
        near = _EDGE_PX
        if box[0] < near or box[2] < near or box[1] > width - 1 - near or box[3] > height - 1 - near:
            spot = replace(spot, status="edge", reason="cut by the image edge: its centroid would be biased")
        spots.append(spot)
    return spots
