"""Two-photodiode phase TDOA: a receiver of known length and azimuth, positioned by hyperbolas.

Paper 002: two photodiodes ``R1``, ``R2`` at the ends of a receiver of length ``L`` whose azimuth
``theta`` is known (a gyro) and whose plane is ``H`` below the LEDs' ceiling
(:class:`optiloc.photodiode.TdoaReceiver`). For each LED ``i`` the
distance difference ``D^i = d_i1 - d_i2`` (from the phase difference of its tone at the two
photodiodes, eq. (6)) puts the receiver's midpoint on a conic: a hyperbola for ``D^i != 0``
(eqs. (10)-(12)), a straight line for ``D^i = 0`` (eq. (13)). Two LEDs give two conics; their
intersection is the position.

This module solves that intersection exactly: each conic as a 3x3 matrix, the two eliminated into a
quartic (all its real roots), each candidate polished by Gauss-Newton on the unsquared distance
differences (eq. (7)). Squaring (eq. (10)) merges the ``+D`` and ``-D`` branches; the polish and the
sign test of eq. (8) discard the wrong branch. What survives inside the room is the answer; more
than one survivor is reported as ambiguous, none inside the room as out of bounds.

=====================================================  ==========================================
case                                                   result
=====================================================  ==========================================
``|D^i| >= L`` (no hyperbola: a triangle's sides)       status ``inconsistent``, no position
the conics do not meet (noise moved them apart)        status ``inconsistent``, no position
several intersections inside the room                  status ``ambiguous``, the others in
                                                       ``alternatives``; with the tones' amplitudes
                                                       (:class:`ToneAmplitudes`) the one they fit
                                                       best, ``ok``, when a likelihood-ratio test
                                                       tells them apart
intersections only outside the room                    status ``out_of_bounds``, the nearest kept
singular geometry (the two gradients parallel)         status ``degenerate_geometry``
NaN distance differences, ``L <= 0``, ``H <= 0``        :class:`~optiloc.errors.InputError`
=====================================================  ==========================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.polynomial import Polynomial
from numpy.polynomial import polynomial as poly
from numpy.typing import ArrayLike, NDArray

from optiloc.errors import InputError
from optiloc.rss.model import rss_prediction
from optiloc.solve.core import CONSISTENCY_ALPHA, chi_square_limit
from optiloc.solve.fix import FixStatus

if TYPE_CHECKING:
    # only its attributes are read here; importing optiloc.photodiode at run time would import its
    # study, which imports this module: a cycle
    from optiloc.photodiode import TdoaReceiver

__all__ = [
    "TdoaFix",
    "ToneAmplitudes",
    "distance_differences",
    "intersect_conics",
    "solve_tdoa",
    "tdoa_conic",
    "tdoa_covariance",
    "tdoa_jacobian",
]

FloatArray = NDArray[np.float64]
_ROTATION = 0.6154797087
"""A generic turn of the plane before elimination, so no conic is aligned with the elimination axis."""
_NEAR_LINE = 1e-2
"""``|D| / L`` below which a conic is nearly eq. (13)'s double line."""
_DEGENERATE_DOP = 1e7
"""Position error per metre of distance-difference error beyond which the geometry is singular."""


@dataclass(frozen=True, eq=False)
class TdoaFix:
    """The receiver's midpoint from distance differences, with its quality.

    Attributes
    ----------
    position_m : ndarray, shape (3,)
        Midpoint of the receiver (``z`` its plane's height) [m]; NaN without a position.
    status : FixStatus
    covariance_m2 : ndarray, shape (2, 2)
        Horizontal covariance for the given ``sigma_m`` (:func:`tdoa_covariance`) [m^2]; NaN without.
    dop : float
        ``sqrt(tr((J^T J)^-1))``: metres of position per metre of distance-difference error.
    residual_m : float
        RMS of measured minus predicted distance differences at the position [m].
    alternatives : tuple of ndarray
        Other intersections that fit (``ambiguous``) or lie outside the room.
    note : str
        Why a fix without status ``ok`` is what it is, and how amplitudes chose among crossings.
    amplitude_misfits : tuple of float
        With amplitudes, each in-room crossing's chi-square misfit to them, the position's first.
    """

    position_m: FloatArray
    status: FixStatus
    covariance_m2: FloatArray
    dop: float
    residual_m: float
    alternatives: tuple[FloatArray, ...] = field(default=())
    note: str = ""
    amplitude_misfits: tuple[float, ...] = field(default=())

    @property
    def ok(self) -> bool:
        """``True`` when the status is ``OK``."""
        return self.status is FixStatus.OK

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: ``estimate_m`` (x, y, z), ``status``, ``dop``, ``covariance_m2``, ``residual_m``,
        ``alternatives_m``, ``note``."""
        return {
            "estimate_m": self.position_m.tolist(),
            "status": self.status.value,
            "dop": self.dop,
            "covariance_m2": self.covariance_m2.tolist(),
            "residual_m": self.residual_m,
            "alternatives_m": [a.tolist() for a in self.alternatives],
            "note": self.note,
            "amplitude_misfits": list(self.amplitude_misfits),
        }


@dataclass(frozen=True, eq=False)
class ToneAmplitudes:
    """Each LED's tone amplitude at the two photodiodes, with the Lambertian model that predicts them:
    what RSS adds to phase TDOA.

    Attributes
    ----------
    measured_a : ndarray, shape (n, 2)
        Amplitude of each LED's tone at ``R1`` and ``R2`` [A] (or any linear unit).
    sigma_a : ndarray, shape (n, 2)
        Their standard deviations [same unit].
    gains : ndarray, shape (n,), or None
        Each LED's gain ``G_i`` [unit x m^2] (power x area x responsivity); ``None``: one common scale,
        fitted at each crossing (then only the amplitudes' ratios tell).
    orders : ndarray, shape (n,)
        The LEDs' Lambertian orders.
    detector_order : float
        The photodiodes' order (1: bare, level).
    half_fov_rad : float
        The photodiodes' field of view [rad].
    """

    measured_a: FloatArray
    sigma_a: FloatArray
    gains: FloatArray | None
    orders: FloatArray
    detector_order: float = 1.0
    half_fov_rad: float = math.pi / 2

    def __post_init__(self) -> None:
        measured = np.asarray(self.measured_a, dtype=np.float64)
        sigma = np.broadcast_to(np.asarray(self.sigma_a, dtype=np.float64), measured.shape)
        if measured.ndim != 2 or measured.shape[1] != 2:
            raise InputError(f"tone amplitudes must be (n, 2): one row per LED, got shape {measured.shape}")
        if not (np.all(np.isfinite(measured) & (measured >= 0.0)) and np.all(np.isfinite(sigma) & (sigma > 0.0))):
            raise InputError("tone amplitudes must be finite and >= 0, their sigmas finite and > 0")
        object.__setattr__(self, "measured_a", measured)
        object.__setattr__(self, "sigma_a", np.array(sigma))

    def misfit(self, midpoint_m: FloatArray, leds_m: FloatArray, receiver: TdoaReceiver) -> float:
        """``sum ((A - A_predicted) / sigma)^2`` for a receiver at ``midpoint_m`` ``(x, y)`` [m], the common
        scale fitted where the gains are unknown.

        Notes
        -----
        The amplitudes are paper 002's [1]_ eq. (2) gains of each LED to each photodiode
        (:func:`optiloc.rss.rss_prediction`); using them to choose a crossing is optiloc's.

        References
        ----------
        .. [1] X. Zhao and J. Lin, "An algorithm for indoor photo diode-based visible light positioning"
           (venue, year and DOI not verified).
        """
        half = 0.5 * receiver.length_m * receiver.axis
        ends = np.array([[*(midpoint_m - half), receiver.height_m], [*(midpoint_m + half), receiver.height_m]])
        unit_gains = np.ones(len(leds_m)) if self.gains is None else self.gains
        predicted = rss_prediction(
            leds_m, ends, unit_gains, self.orders, detector_order=self.detector_order, half_fov_rad=self.half_fov_rad
        ).T  # (n, 2): LEDs down, photodiodes across
        weight = 1.0 / self.sigma_a**2
        if self.gains is None:  # the least-squares scale of the predictions, in closed form
            denominator = float(np.sum(weight * predicted**2))
            predicted = predicted * (
                float(np.sum(weight * predicted * self.measured_a)) / denominator if denominator else 0.0
            )
        return float(np.sum(weight * (self.measured_a - predicted) ** 2))


def _leds(leds_m: ArrayLike) -> FloatArray:
    leds = np.asarray(leds_m, dtype=np.float64)
    if leds.ndim != 2 or leds.shape[1] != 3 or len(leds) < 2:
        raise InputError(f"LED positions must be (n >= 2, 3), got shape {leds.shape}")
    if not np.all(np.isfinite(leds)):
        raise InputError("LED positions must be finite")
    return leds


def distance_differences(midpoints_m: ArrayLike, leds_m: ArrayLike, receiver: TdoaReceiver) -> FloatArray:
    """``D^i = d_i1 - d_i2`` ``(..., n)`` [m] for receivers at ``midpoints_m`` ``(..., 2)``.

    Notes
    -----
    Paper 002 [1]_ eqs. (6)-(7), ``d_ij`` the distance from LED ``i`` to photodiode ``j``.

    References
    ----------
    .. [1] X. Zhao and J. Lin, "An algorithm for indoor photo diode-based visible light positioning" (venue,
       year and DOI not verified).
    """
    return _differences(np.asarray(midpoints_m, dtype=np.float64), _leds(leds_m), receiver)[0]


def tdoa_jacobian(midpoints_m: ArrayLike, leds_m: ArrayLike, receiver: TdoaReceiver) -> FloatArray:
    """``dD^i / d(x, y)`` ``(..., n, 2)``: how the distance differences change with the midpoint.

    Notes
    -----
    The gradient of paper 002's [1]_ eqs. (6)-(7) (:func:`distance_differences`): the derivative of each
    distance with respect to the midpoint is the unit vector from the LED to the photodiode.

    References
    ----------
    .. [1] X. Zhao and J. Lin, "An algorithm for indoor photo diode-based visible light positioning" (venue,
       year and DOI not verified).
    """
    return _differences(np.asarray(midpoints_m, dtype=np.float64), _leds(leds_m), receiver)[1]


def _differences(mid: FloatArray, leds: FloatArray, receiver: TdoaReceiver) -> tuple[FloatArray, FloatArray]:
    """Distance differences ``(..., n)`` and their gradients ``(..., n, 2)`` at midpoints ``(..., 2)``
    (unchecked inputs: the solver's inner loop)."""
    half = 0.5 * receiver.length_m * receiver.axis
    height2 = (leds[:, 2] - receiver.height_m) ** 2
    r1 = mid[..., None, :] - half - leds[:, :2]
    r2 = mid[..., None, :] + half - leds[:, :2]
    d1 = np.sqrt(np.sum(r1 * r1, axis=-1) + height2)
    d2 = np.sqrt(np.sum(r2 * r2, axis=-1) + height2)
    # the gradient of a distance |r| with respect to the midpoint is the unit vector r / |r|
    return d1 - d2, r1 / d1[..., None] - r2 / d2[..., None]


def tdoa_covariance(
    midpoints_m: ArrayLike, leds_m: ArrayLike, receiver: TdoaReceiver, sigma_m: ArrayLike
) -> FloatArray:
    """Cramer-Rao bound ``(J^T W J)^-1`` ``(..., 2, 2)`` [m^2] of the midpoint for independent Gaussian
    distance-difference errors of standard deviations ``sigma_m`` (one, or one per LED) [m].

    Notes
    -----
    Phase noise ``sigma_phi`` [rad] on the tone at ``f_i`` is ``sigma_D = sigma_phi c / (2 pi f_i)``
    (paper 002 [1]_ eq. (6)); a time-difference error ``sigma_t`` [s] is ``sigma_D = c sigma_t``. ``J``
    is :func:`tdoa_jacobian` of the paper's eqs. (6)-(7); the Cramer-Rao bound is optiloc's, not the
    paper's.

    References
    ----------
    .. [1] X. Zhao and J. Lin, "An algorithm for indoor photo diode-based visible light positioning" (venue,
       year and DOI not verified).
    """
    jac = tdoa_jacobian(midpoints_m, leds_m, receiver)
    sigma = np.broadcast_to(np.asarray(sigma_m, dtype=np.float64), jac.shape[:-1])
    weighted = jac / sigma[..., None]
    normal = np.einsum("...ni,...nj->...ij", weighted, weighted)
    # the 2x2 inverse as adjugate / determinant: vectorised over the leading axes, singular cells kept apart
    det = normal[..., 0, 0] * normal[..., 1, 1] - normal[..., 0, 1] ** 2
    adjugate = np.empty_like(normal)
    adjugate[..., 0, 0], adjugate[..., 1, 1] = normal[..., 1, 1], normal[..., 0, 0]
    adjugate[..., 0, 1] = adjugate[..., 1, 0] = -normal[..., 0, 1]
    singular = det <= 1e-300
    return np.asarray(
        np.where(singular[..., None, None], np.inf, adjugate / np.where(singular, 1.0, det)[..., None, None])
    )


def tdoa_conic(led_m: ArrayLike, difference_m: float, receiver: TdoaReceiver) -> FloatArray:
    """The conic of midpoints ``(x, y)`` with distance difference ``D`` to one LED, as the symmetric 3x3
    matrix ``M`` of ``[x, y, 1] M [x, y, 1]^T = 0``.

    Notes
    -----
    Paper 002 [1]_ eq. (10) in ``x_i = X_i - x``, ``y_i = Y_i - y``, ``H`` the LED's height above the
    receiver plane: ``x_i^2 (4 L^2 cos^2 theta - 4 D^2) + y_i^2 (4 L^2 sin^2 theta - 4 D^2) +
    8 L^2 x_i y_i sin theta cos theta = D^2 (L^2 - D^2 + 4 H^2)``; a hyperbola (eqs. (11)-(12)) for
    ``D != 0``, the double line ``x_i cos theta + y_i sin theta = 0`` (eq. (13)) for ``D = 0``. It
    holds both branches, ``+D`` and ``-D``.

    References
    ----------
    .. [1] X. Zhao and J. Lin, "An algorithm for indoor photo diode-based visible light positioning" (venue,
       year and DOI not verified).
    """
    x0, y0, z0 = np.asarray(led_m, dtype=np.float64)
    height = z0 - receiver.height_m
    length, d = receiver.length_m, float(difference_m)
    c, s = math.cos(receiver.azimuth_rad), math.sin(receiver.azimuth_rad)
    a = 4.0 * length**2 * c * c - 4.0 * d * d
    b = 8.0 * length**2 * s * c
    cc = 4.0 * length**2 * s * s - 4.0 * d * d
    right = d * d * (length**2 - d * d + 4.0 * height**2)
    # in the LED-centred coordinates (x_i, y_i), then moved: x_i = x0 - x, y_i = y0 - y
    local = np.array([[a, b / 2.0, 0.0], [b / 2.0, cc, 0.0], [0.0, 0.0, -right]])
    move = np.array([[-1.0, 0.0, x0], [0.0, -1.0, y0], [0.0, 0.0, 1.0]])
    return np.asarray(move.T @ local @ move)


def intersect_conics(first: ArrayLike, second: ArrayLike) -> FloatArray:
    """The real intersection points ``(k, 2)`` (k <= 4) of two conics given as 3x3 symmetric matrices.

    The plane is turned by a generic angle, ``y`` eliminated (the resultant of the two quadratics in
    ``y`` is a quartic in ``x``: every root is found), and each point recovered from the two conics'
    common ``y``. Points are approximate where the conics meet at a small angle; polish them on the
    equations the conics came from.

    Notes
    -----
    Paper 002 [1]_ section 3 takes the crossing point of its conics, eqs. (10)-(13) (:func:`tdoa_conic`),
    as the position without saying how to find it; this elimination is optiloc's.

    References
    ----------
    .. [1] X. Zhao and J. Lin, "An algorithm for indoor photo diode-based visible light positioning" (venue,
       year and DOI not verified).
    """
    turn = np.array(
        [[math.cos(_ROTATION), -math.sin(_ROTATION), 0.0], [math.sin(_ROTATION), math.cos(_ROTATION), 0.0], [0, 0, 1.0]]
    )
    m1 = turn.T @ np.asarray(first, dtype=np.float64) @ turn
    m2 = turn.T @ np.asarray(second, dtype=np.float64) @ turn

    # each conic as alpha y^2 + beta(x) y + gamma(x): coefficient arrays, lowest power first
    a1, b1, g1 = m1[1, 1], np.array([2.0 * m1[1, 2], 2.0 * m1[0, 1]]), np.array([m1[2, 2], 2.0 * m1[0, 2], m1[0, 0]])
    a2, b2, g2 = m2[1, 1], np.array([2.0 * m2[1, 2], 2.0 * m2[0, 1]]), np.array([m2[2, 2], 2.0 * m2[0, 2], m2[0, 0]])
    # the resultant of the two quadratics in y, (a1 g2 - a2 g1)^2 - (a1 b2 - a2 b1)(b1 g2 - b2 g1)
    p = a1 * g2 - a2 * g1
    q = a1 * b2 - a2 * b1
    resultant = (
        Polynomial(p) ** 2 - Polynomial(q) * (Polynomial(b1) * Polynomial(g2) - Polynomial(b2) * Polynomial(g1))
    ).coef
    scale = float(np.max(np.abs(resultant)))
    if scale == 0.0:
        return np.empty((0, 2))
    # coefficients at rounding level are zeros: a spurious tiny leading one would add huge false roots
    trimmed = poly.polytrim(np.where(np.abs(resultant) > 1e-14 * scale, resultant, 0.0))
    points: list[tuple[float, float]] = []
    for root in poly.polyroots(trimmed) if len(trimmed) > 1 else []:
        if abs(root.imag) > 1e-2 * max(1.0, abs(root.real)):  # a double root split by rounding is kept
            continue
        x = float(root.real)
        qx = float(poly.polyval(x, q))
        candidates: list[float] = []
        if abs(qx) > 1e-12 * max(1.0, float(np.abs(q).max())):
            # a2 (conic 1) - a1 (conic 2) drops y^2 and leaves q y + p = 0: the common y
            candidates.append(-float(poly.polyval(x, p)) / qx)
        else:  # both conics' y-quadratics are proportional here: solve the first
            alpha, beta, gamma = float(a1), float(poly.polyval(x, b1)), float(poly.polyval(x, g1))
            if alpha == 0.0:
                candidates += [-gamma / beta] if beta != 0.0 else []
            else:
                disc = beta * beta - 4.0 * alpha * gamma
                if disc >= -1e-12 * beta * beta:
                    root_d = math.sqrt(max(disc, 0.0))
                    candidates += [(-beta - root_d) / (2 * alpha), (-beta + root_d) / (2 * alpha)]
        points += [(x, y) for y in candidates]
    if not points:
        return np.empty((0, 2))
    turned = np.array(points)
    return np.asarray(turned @ turn[:2, :2].T)


def _line_meets_conic(led_m: FloatArray, receiver: TdoaReceiver, conic: FloatArray) -> FloatArray:
    """Where eq. (13)'s line of one LED (``D = 0``: midpoints whose axis points past the LED's foot at
    right angles) crosses another LED's conic: up to 2 points ``(k, 2)``."""
    across = np.array([-math.sin(receiver.azimuth_rad), math.cos(receiver.azimuth_rad), 0.0])
    foot = np.array([led_m[0], led_m[1], 1.0])
    a, b, c = across @ conic @ across, 2.0 * foot @ conic @ across, foot @ conic @ foot
    if a == 0.0:
        roots = np.array([-c / b]) if b != 0.0 else np.empty(0)
    else:
        disc = b * b - 4.0 * a * c
        roots = np.empty(0) if disc < 0.0 else (-b + np.array([-1.0, 1.0]) * math.sqrt(disc)) / (2.0 * a)
    return np.asarray(foot[:2] + roots[:, None] * across[:2])


def _polish(
    start: FloatArray, measured: FloatArray, leds: FloatArray, receiver: TdoaReceiver, weights: FloatArray
) -> tuple[FloatArray, float]:
    """Gauss-Newton on the unsquared distance differences (eq. (7)) from ``start``; (point, RMS residual [m])."""
    point = start.copy()
    for _ in range(30):
        predicted, gradient = _differences(point, leds, receiver)
        jac = gradient * weights[:, None]
        rhs = (measured - predicted) * weights
        normal = jac.T @ jac
        det = normal[0, 0] * normal[1, 1] - normal[0, 1] ** 2
        if not det > 0.0:
            break
        g = jac.T @ rhs
        step = np.array([normal[1, 1] * g[0] - normal[0, 1] * g[1], normal[0, 0] * g[1] - normal[0, 1] * g[0]]) / det
        length = math.hypot(step[0], step[1])
        if length > 1.0:  # far from a root of the unsquared equations: a wrong branch
            step /= length
        point = point + step
        if length < 1e-13 * max(1.0, math.hypot(point[0], point[1])):
            break
    residual = measured - _differences(point, leds, receiver)[0]
    return point, float(np.sqrt(np.mean(residual**2)))


def solve_tdoa(
    differences_m: ArrayLike,
    leds_m: ArrayLike,
    receiver: TdoaReceiver,
    *,
    room_m: tuple[float, float, float, float] | None = None,
    sigma_m: float | ArrayLike = 1e-3,
    prior_m: ArrayLike | None = None,
    amplitudes: ToneAmplitudes | None = None,
) -> TdoaFix:
    """The receiver's midpoint from the distance differences of two (or more) LEDs.

    Parameters
    ----------
    differences_m : array_like, shape (n,)
        ``D^i = d_i1 - d_i2`` per LED [m] (eq. (6); :func:`optiloc.photodiode.measure_distance_differences`).
    leds_m : array_like, shape (n, 3)
        LED positions [m], above the receiver plane.
    receiver : TdoaReceiver
        Its length, azimuth and height.
    room_m : (x_min, y_min, x_max, y_max), optional
        Where the receiver can be [m]; intersections outside are alternatives, not answers.
    sigma_m : float or array_like
        Standard deviation of each distance difference [m], for the covariance and the fit's weights.
    prior_m : array_like, shape (2,), optional
        Where the receiver probably is (the previous fix): of several intersections inside the room
        the nearest is the position (the status stays ``ambiguous``).
    amplitudes : ToneAmplitudes, optional
        The tones' amplitudes at the two photodiodes: of several intersections inside the room the
        one they fit best is the position, ``ok`` when every other fits worse by more than the
        chi-square quantile of one degree of freedom (``1 - CONSISTENCY_ALPHA``), else still
        ``ambiguous`` (and ``prior_m`` chooses among those that fit as well).

    Returns
    -------
    TdoaFix

    Notes
    -----
    Paper 002 [1]_ eqs. (10)-(13): the conics of the first two LEDs intersected exactly
    (:func:`intersect_conics`); with more LEDs every candidate is refined by weighted least squares
    on all of them and the best fit kept. A candidate survives when, polished on the unsquared
    equations (7), it reproduces the measured ``D^i`` (so it satisfies eq. (8) with the sign of
    ``D^i``, not only its square).

    References
    ----------
    .. [1] X. Zhao and J. Lin, "An algorithm for indoor photo diode-based visible light positioning" (venue,
       year and DOI not verified).
    """
    leds = _leds(leds_m)
    measured = np.asarray(differences_m, dtype=np.float64).reshape(-1)
    if measured.shape != (len(leds),):
        raise InputError(f"{len(measured)} distance differences for {len(leds)} LEDs")
    if not np.all(np.isfinite(measured)):
        raise InputError("distance differences must be finite (a NaN phase?)")
    heights = leds[:, 2] - receiver.height_m
    if np.any(heights <= 0.0):
        raise InputError("every LED must be above the receiver plane (H > 0)")
    sigma = np.broadcast_to(np.asarray(sigma_m, dtype=np.float64), measured.shape)
    if not np.all(np.isfinite(sigma) & (sigma > 0.0)):
        raise InputError(f"sigma_m must be > 0, got {sigma_m!r}")
    nan2 = np.full((2, 2), math.nan)

    def failed(status: FixStatus, note: str, dop: float = math.nan) -> TdoaFix:
        return TdoaFix(np.full(3, math.nan), status, nan2, dop, math.nan, note=note)

    if np.any(np.abs(measured) >= receiver.length_m):
        worst = int(np.argmax(np.abs(measured)))
        return failed(
            FixStatus.INCONSISTENT,
            f"|D| = {abs(measured[worst]):.6g} m >= L = {receiver.length_m:g} m for LED {worst + 1}: no hyperbola",
        )
    conics = [tdoa_conic(leds[i], measured[i], receiver) for i in (0, 1)]
    weights = 1.0 / sigma
    tolerance = 1e-6 * float(np.min(sigma)) + 1e-12
    found: list[tuple[FloatArray, float]] = []
    starts = [intersect_conics(*conics)]
    for i in (0, 1):  # near eq. (13)'s line the quartic's double roots split: start from the line too
        if abs(measured[i]) < _NEAR_LINE * receiver.length_m:
            starts.append(_line_meets_conic(leds[i], receiver, conics[1 - i]))
    for start in np.concatenate(starts):
        predicted = distance_differences(start, leds, receiver)[:2]
        wrong = np.abs(predicted + measured[:2]) < 0.1 * np.abs(predicted - measured[:2])
        if np.any(wrong & (np.abs(measured[:2]) > _NEAR_LINE * receiver.length_m)):
            continue  # plainly on the -D branch of a squared conic (eq. (8) fails its sign)
        point, rms = _polish(start, measured, leds, receiver, weights)
        fits = rms <= tolerance if len(leds) == 2 else np.isfinite(rms)
        if fits and not any(np.linalg.norm(point - other) < 1e-7 for other, _ in found):
            found.append((point, rms))
    if not found:
        return failed(FixStatus.INCONSISTENT, "the hyperbolas do not meet: no position fits these differences")
    if len(leds) > 2:  # keep the best fit and the others that fit as well as the noise allows
        best = min(rms for _, rms in found)
        found = [(p, r) for p, r in found if r <= best + 3.0 * float(np.sqrt(np.mean(sigma**2)))]
    found.sort(key=lambda item: item[1])

    def inside(point: FloatArray) -> bool:
        if room_m is None:
            return True
        x_min, y_min, x_max, y_max = room_m
        edge = 1e-9  # a receiver on a wall is in the room
        return bool(x_min - edge <= point[0] <= x_max + edge and y_min - edge <= point[1] <= y_max + edge)

    kept = [p for p, _ in found if inside(p)]
    status, note = FixStatus.OK, ""
    misfits: list[float] = []
    if not kept:
        x_min, y_min, x_max, y_max = room_m or (0.0, 0.0, 0.0, 0.0)
        centre = np.array([(x_min + x_max) / 2.0, (y_min + y_max) / 2.0])
        kept = sorted((p for p, _ in found), key=lambda p: float(np.linalg.norm(p - centre)))
        status, note = FixStatus.OUT_OF_BOUNDS, "every intersection lies outside the room"
    elif len(kept) > 1:
        status, note = FixStatus.AMBIGUOUS, f"{len(kept)} intersections inside the room fit"
        if amplitudes is not None:
            if amplitudes.measured_a.shape != (len(leds), 2):
                raise InputError(f"tone amplitudes: expected ({len(leds)}, 2), got {amplitudes.measured_a.shape}")
            order = sorted(range(len(kept)), key=lambda k: amplitudes.misfit(kept[k], leds, receiver))
            kept = [kept[k] for k in order]
            misfits = [amplitudes.misfit(p, leds, receiver) for p in kept]
            # crossings the amplitudes cannot tell from the best: a likelihood ratio below the quantile
            level = misfits[0] + chi_square_limit(1, CONSISTENCY_ALPHA)
            tied = sum(m <= level for m in misfits)
            if tied == 1:
                status = FixStatus.OK
                note = (
                    f"of {len(kept)} crossings the amplitudes chose this one "
                    f"(misfit {misfits[0]:.3g} vs {misfits[1]:.3g})"
                )
            else:
                note += f"; the amplitudes tell {len(kept) - tied} apart, not the {tied} that fit them as well"
        if status is FixStatus.AMBIGUOUS and prior_m is not None:
            prior = np.asarray(prior_m, dtype=np.float64).reshape(-1)[:2]
            level = misfits[0] + chi_square_limit(1, CONSISTENCY_ALPHA) if misfits else math.inf
            candidates = [k for k in range(len(kept)) if not misfits or misfits[k] <= level]
            best = min(candidates, key=lambda k: float(np.linalg.norm(kept[k] - prior)))
            kept.insert(0, kept.pop(best))
            if misfits:
                misfits.insert(0, misfits.pop(best))
    chosen = kept[0]
    # the other crossings in the room first (in the order of amplitude_misfits), then those outside
    rest = [*kept[1:], *(p for p, _ in found if not any(p is k for k in kept))]
    others = tuple(np.array([*p, receiver.height_m]) for p in rest)
    covariance = tdoa_covariance(chosen, leds, receiver, sigma)
    unit = tdoa_covariance(chosen, leds, receiver, 1.0)
    dop = float(math.sqrt(np.trace(unit))) if np.all(np.isfinite(unit)) else math.inf
    if not dop < _DEGENERATE_DOP:
        note = "singular geometry (the hyperbolas touch here, or the receiver is too short): no fix"
        return failed(FixStatus.DEGENERATE_GEOMETRY, note, dop)
    residual = measured - distance_differences(chosen, leds, receiver)
    return TdoaFix(
        np.array([chosen[0], chosen[1], receiver.height_m]),
        status,
        covariance,
        dop,
        float(np.sqrt(np.mean(residual**2))),
        others,
        note,
        tuple(misfits),
    )
