"""Dilution of precision (DOP) of angle-of-arrival positioning.

``DOP = sqrt(tr((H^T H)^-1))`` and ``sigma_p = sigma_a * DOP`` (paper 001 eqs. (1), (4); paper 000
eq. (7)), with ``H`` the geometric design matrix of the angle equations. Two noise conventions:

``azimuth-polar`` (the papers')
    Equal standard deviation ``sigma_a`` on each beacon's azimuth and polar angle; ``H`` stacks the
    azimuth rows and the polar rows of paper 001 eq. (12). An azimuth error ``d_phi`` moves the bearing
    by only ``sin(theta) * d_phi``, so this convention credits beacons near the zenith with more
    information than a physical sensor gives them, and it is singular directly below a beacon (the
    ``1/r`` terms). Use it to reproduce the papers, or for a receiver whose azimuth error really is
    constant in angle (paper 001 Fig. 3 reports this for its microlens for ``theta > 3 deg``).
``isotropic``
    The bearing itself has an isotropic angular error ``sigma_a`` (two tangent-plane components per
    beacon). ``H^T H = sum_i (I - u_i u_i^T) / R_i^2``; no singularity anywhere. ``sigma_a^2 (H^T H)^-1``
    is the Cramer-Rao bound of any unbiased position estimator under that noise, so this is the
    convention to compare solvers with, and the physical one for a camera whose centroid noise is
    isotropic on the sensor.
per-bearing weights
    The isotropic convention generalized: each bearing ``i`` has its own angular information ``W_i``
    (in the tangent plane, relative to a reference ``sigma_a``), ``H^T H = sum_i W_i / R_i^2``; the
    isotropic convention is ``W_i = I - u_i u_i^T``. A real camera's ``W_i`` depends on where the
    bearing falls in its image (:func:`optiloc.planning.camera_weights`).

Beacons within :data:`AZIMUTH_POLAR_MIN_POLAR_RAD` of the receiver's zenith are left out of the
``azimuth-polar`` DOP (their azimuth is undefined, paper 000 section III.C); every other point of
that beacon's neighbourhood keeps the paper's formula.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from optiloc._validate import kernel_array, positive_sigma
from optiloc.beacons import BeaconMap
from optiloc.errors import InputError
from optiloc.geometry import EVERYWHERE, HEMISPHERE, FieldOfView, as_points, as_vectors, global_to_body, tangent_basis

__all__ = [
    "AZIMUTH_POLAR_MIN_POLAR_RAD",
    "BearingWeights",
    "Convention",
    "DopResult",
    "as_convention",
    "beacon_positions",
    "design_matrix",
    "design_rows",
    "dop",
    "dop_per_point_loop",
    "information_matrix",
    "isotropic_information_sums",
    "orientation_free_dop",
]

AZIMUTH_POLAR_MIN_POLAR_RAD = 1e-4
"""Polar angle [rad] below which a beacon's azimuth counts as undefined in the azimuth-polar DOP.

0.1 mm off the vertical at 1 m. Closer, the paper's ``1/r^2`` azimuth information outgrows the rest of
``H^T H`` by more than 1e8 and its inverse loses digits; no receiver resolves an azimuth there anyway."""

_SIN2_MIN_POLAR = math.sin(AZIMUTH_POLAR_MIN_POLAR_RAD) ** 2  # against r^2 / R^2 = sin^2(polar): no square root
_ZENITH_MESSAGE = (
    "azimuth-polar convention: a beacon is directly above the receiver, where its azimuth is undefined; "
    "use the isotropic convention"
)
_MAX_CONDITION = 1e12
"""``tr(N) tr(N^-1)`` above which the geometry is degenerate (no unique position); the product lies
between the condition number of ``N`` and nine times it."""

_CHUNK_POINTS = 16384
"""Points per block of the weighted DOP's numpy sums: keeps the (block x beacons) temporaries in cache."""

FloatArray = NDArray[np.float64]
_Information = tuple[FloatArray, NDArray[np.int64], NDArray[np.bool_]]
"""Per point: the upper triangle ``(xx, yy, zz, xy, xz, yz)`` of ``H^T H`` ``(P, 6)``, the beacons used,
and whether the azimuth-polar DOP is undefined there."""

BearingWeights = Callable[[FloatArray], tuple[FloatArray, NDArray[np.bool_]]]
"""A receiver's per-bearing weights for :func:`dop`.

Called with receiver-to-beacon vectors ``(..., 3)`` [m] in the receiver body frame, it returns each
bearing's angular information relative to the reference angular error ``sigma_a`` (``sigma_a^2`` times
the Fisher information of the bearing's direction: ``(..., 3, 3)`` [-], body frame, zero along the
bearing, finite where measured) and a mask ``(...)`` of the bearings the receiver measures (its field of
view). ``(I - u u^T, True)`` everywhere is the isotropic convention with a receiver that sees all."""


class Convention(StrEnum):
    """How angular noise enters the DOP (see the module notes)."""

    AZIMUTH_POLAR = "azimuth-polar"
    ISOTROPIC = "isotropic"


def as_convention(name: str | Convention) -> Convention:
    """Return the :class:`Convention` called ``name``, or raise :class:`InputError` listing the names."""
    try:
        return Convention(name)
    except ValueError:
        names = ", ".join(c.value for c in Convention)
        raise InputError(f"unknown noise convention {name!r}; expected one of {names}") from None


def beacon_positions(beacons: BeaconMap | ArrayLike) -> FloatArray:
    """Beacon positions ``(n, 3)`` [m] from a :class:`BeaconMap` or an array."""
    if isinstance(beacons, BeaconMap):
        return np.asarray(beacons.positions)
    positions = as_vectors(beacons, "beacon positions")
    if positions.ndim != 2 or len(positions) == 0:
        raise InputError(f"beacon positions: expected shape (n, 3) with n >= 1, got {positions.shape}")
    return positions


def design_matrix(
    receiver: ArrayLike,
    beacons: BeaconMap | ArrayLike,
    convention: str | Convention = Convention.AZIMUTH_POLAR,
) -> FloatArray:
    """The geometric design matrix ``H``: derivatives of the measured angles by the receiver position.

    Parameters
    ----------
    receiver : array_like, shape (..., 3)
        Receiver positions [m].
    beacons : BeaconMap or array_like, shape (n, 3)
        Beacon positions [m].
    convention : {"azimuth-polar", "isotropic"}
        ``azimuth-polar``: rows ``d phi_i / d p`` for every beacon, then ``d theta_i / d p``.
        ``isotropic``: two rows per beacon, ``-e_k / R_i``, with ``e_1``, ``e_2`` an orthonormal basis
        of the plane perpendicular to the bearing ``u_i``: the derivative of the bearing's two
        tangent-plane components.

    Returns
    -------
    ndarray, shape (..., 2n, 3)
        ``H`` [1/m].

    Raises
    ------
    InputError
        In the azimuth-polar convention, when a beacon is within
        :data:`AZIMUTH_POLAR_MIN_POLAR_RAD` of the zenith or nadir (its azimuth is undefined).

    Notes
    -----
    Paper 001 [1]_ eq. (12) (the linearisation of its eqs. (5)-(8) in eqs. (9)-(11)) and paper 000 [2]_
    eq. (5). The polar rows there read ``|z_i - z| (x_i - x) / (r_i R_i^2)``; differentiating eq. (6)
    gives ``|z_i - z| (x - x_i) / (r_i R_i^2)`` for a receiver below the beacon, which is what this
    function returns (a finite-difference test checks it). The sign flip is a similarity
    ``diag(1, 1, -1)`` of ``H^T H`` and leaves DOP unchanged. Above a beacon, the rows are the
    derivative of optiloc's polar angle ``arccos(u_z)`` rather than of the paper's angle from the
    vertical; the two differ by a sign per row, which DOP ignores.

    References
    ----------
    .. [1] M. H. Bergen, A. Arafa, X. Jin, R. Klukas, and J. F. Holzman, "Characteristics of angular
       precision and dilution of precision for optical wireless positioning," *J. Lightw. Technol.*,
       vol. 33, no. 20, pp. 4253-4260, Oct. 2015 (DOI not verified).
    .. [2] M. H. Bergen, F. S. Schaal, R. Klukas, J. Cheng, and J. F. Holzman, "Towards the implementation
       of a universal angle-based optical indoor positioning system," UBC Faculty Research and Publications
       (cIRcle), item 1.0396427 (journal, volume, pages, year and DOI not verified).
       https://open.library.ubc.ca/soa/cIRcle/collections/facultyresearchandpublications/52383/items/1.0396427
    """
    kind = as_convention(convention)
    p = as_points(receiver, "receiver positions")
    b = beacon_positions(beacons)
    d = b - p[..., None, :]  # (..., n, 3): every receiver against every beacon
    r2 = d[..., 0] ** 2 + d[..., 1] ** 2
    range2 = r2 + d[..., 2] ** 2
    if np.any(range2 == 0.0):
        raise InputError("design matrix: a receiver position coincides with a beacon")
    if kind is Convention.AZIMUTH_POLAR and np.any(r2 <= _SIN2_MIN_POLAR * range2):
        raise InputError(_ZENITH_MESSAGE)
    return design_rows(d, kind)


def design_rows(d: FloatArray, kind: Convention) -> FloatArray:
    """:func:`design_matrix` from receiver-to-beacon offsets ``d`` ``(..., n, 3)``, unchecked (for
    solvers' inner loops: no receiver on a beacon, and for azimuth-polar none at the zenith).

    Notes
    -----
    The rows of paper 001 [1]_ eq. (12) (from its eqs. (5)-(11)) and paper 000 [2]_ eq. (5); see
    :func:`design_matrix` for their signs.

    References
    ----------
    .. [1] M. H. Bergen, A. Arafa, X. Jin, R. Klukas, and J. F. Holzman, "Characteristics of angular
       precision and dilution of precision for optical wireless positioning," *J. Lightw. Technol.*,
       vol. 33, no. 20, pp. 4253-4260, Oct. 2015 (DOI not verified).
    .. [2] M. H. Bergen, F. S. Schaal, R. Klukas, J. Cheng, and J. F. Holzman, "Towards the implementation
       of a universal angle-based optical indoor positioning system," UBC Faculty Research and Publications
       (cIRcle), item 1.0396427 (journal, volume, pages, year and DOI not verified).
       https://open.library.ubc.ca/soa/cIRcle/collections/facultyresearchandpublications/52383/items/1.0396427
    """
    dx, dy, dz = d[..., 0], d[..., 1], d[..., 2]
    if kind is Convention.ISOTROPIC:
        ranges = np.linalg.norm(d, axis=-1)
        e1, e2 = tangent_basis(d / ranges[..., None])
        rows = -np.stack([e1, e2], axis=-2) / ranges[..., None, None]  # (..., n, 2, 3)
        # (..., 2n, 3): each beacon's two tangent rows next to each other
        return np.asarray(rows.reshape(*rows.shape[:-3], -1, 3))
    r2 = dx * dx + dy * dy
    r = np.sqrt(r2)
    range2 = r2 + dz * dz
    zeros = np.zeros_like(r2)
    # derivatives by the receiver p, with d = b - p: signs opposite to those by d
    azimuth_rows = np.stack([dy / r2, -dx / r2, zeros], axis=-1)
    polar_rows = np.stack([-dz * dx / (r * range2), -dz * dy / (r * range2), r / range2], axis=-1)
    return np.concatenate([azimuth_rows, polar_rows], axis=-2)


def _information_blocks(
    points: FloatArray,
    beacons: FloatArray,
    kind: Convention,
    fov: FieldOfView,
    optical_axis: FloatArray | None,
) -> _Information:
    """Entries of ``N = H^T H`` for points ``(P, 3)``, the beacons used per point, and where the
    azimuth-polar DOP is undefined.

    Closed forms of the outer products of the rows of :func:`design_matrix`, summed over the beacons
    inside the field of view about ``optical_axis`` (the body +z axis in the global frame; ``None`` is
    level). A beacon at the receiver's position gives no bearing and is left out; in the azimuth-polar
    convention a point with a beacon at its zenith is undefined (module notes).
    """
    # the closed forms (compiled in :func:`optiloc._information.information_sums`): with d = b - p,
    # r^2 = dx^2 + dy^2 and R^2 = r^2 + dz^2, the isotropic (I - u u^T) / R^2 is (R^2 I - d d^T) / R^4;
    # the azimuth-polar rows (dy, -dx, 0) / r^2 and (-dz dx, -dz dy, r^2) / (r R^2), squared, give
    # xx = dy^2 / r^4 + dx^2 dz^2 / (r^2 R^4), xy = dx dy (dz^2 / (r^2 R^4) - 1 / r^4), xz = -dx dz / R^4,
    # zz = r^2 / R^4 (the azimuth rows have no z entry)
    level_hemisphere = (
        optical_axis is None and fov.max_polar_rad == HEMISPHERE.max_polar_rad and fov.min_polar_rad == 0.0
    )  # a level receiver that sees its hemisphere sees the beacons not below it: no cosines needed
    axis = np.array((0.0, 0.0, 1.0) if optical_axis is None else optical_axis, dtype=np.float64)
    widest, narrowest = fov.cosine_limits()
    from optiloc._information import information_sums  # numba: loaded when a DOP is computed, not on import

    sums, n_used, undefined = information_sums(
        kernel_array(points), kernel_array(beacons),
        kind is Convention.AZIMUTH_POLAR, level_hemisphere, axis, widest, narrowest, _SIN2_MIN_POLAR,
    )  # fmt: skip
    return sums, n_used, undefined


def _weighted_information_blocks(
    points: FloatArray, beacons: FloatArray, weights: BearingWeights, orientation: Rotation | None
) -> _Information:
    """:func:`_information_blocks` with per-bearing weights: ``N = sum_i M W_i M^T / R_i^2`` over the
    bearings the receiver measures, ``M`` its body-to-global rotation (``None``: level)."""
    offsets = beacons[None, :, :] - points[:, None, :]
    range2 = np.einsum("pni,pni->pn", offsets, offsets)
    apart = range2 > 0.0
    # a beacon at the receiver's position gives no bearing: any direction stands in, left out below
    vectors = np.where(apart[..., None], offsets, (0.0, 0.0, 1.0))
    body = vectors if orientation is None else global_to_body(orientation, vectors)
    local, measured = weights(body)
    if local.shape != (*apart.shape, 3, 3) or measured.shape != apart.shape:
        raise InputError(
            f"bearing weights: expected shapes {(*apart.shape, 3, 3)} and {apart.shape} for vectors of shape "
            f"{body.shape}, got {local.shape} and {measured.shape}"
        )
    used = measured & apart
    if orientation is not None:  # the weights are in the body frame: M W M^T is the same in the global frame
        matrix = orientation.as_matrix()
        local = matrix @ local @ matrix.T
    # range 1 for the bearings left out: their zero weight is not divided by zero
    information = (np.where(used[..., None, None], local, 0.0) / np.where(used, range2, 1.0)[..., None, None]).sum(
        axis=1
    )
    upper = np.ascontiguousarray(information[:, [0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]])
    return upper, used.sum(axis=1, dtype=np.int64), np.zeros(len(points), dtype=bool)


def information_matrix(
    receiver: ArrayLike,
    beacons: BeaconMap | ArrayLike,
    convention: str | Convention = Convention.AZIMUTH_POLAR,
) -> FloatArray:
    """``H^T H`` ``(..., 3, 3)`` [1/m^2] for every receiver position, every beacon used.

    Equal to ``design_matrix(...).swapaxes(-1, -2) @ design_matrix(...)``, computed in closed form.
    Divided by ``sigma_a**2`` it is the Fisher information of the position.

    Raises
    ------
    InputError
        As :func:`design_matrix`: in the azimuth-polar convention, a beacon at a receiver's zenith.

    Notes
    -----
    The ``H^T H`` of paper 001 [1]_ eq. (4). Reading it as the Fisher information (and its inverse,
    times ``sigma_a**2``, as the Cramer-Rao bound) is optiloc's, not the paper's.

    References
    ----------
    .. [1] M. H. Bergen, A. Arafa, X. Jin, R. Klukas, and J. F. Holzman, "Characteristics of angular
       precision and dilution of precision for optical wireless positioning," *J. Lightw. Technol.*,
       vol. 33, no. 20, pp. 4253-4260, Oct. 2015 (DOI not verified).
    """
    kind = as_convention(convention)
    p = as_points(receiver, "receiver positions")
    sums, _, undefined = _information_blocks(p.reshape(-1, 3), beacon_positions(beacons), kind, EVERYWHERE, None)
    if undefined.any():
        raise InputError(_ZENITH_MESSAGE)
    xx, yy, zz, xy, xz, yz = sums.T
    matrix = np.stack([xx, xy, xz, xy, yy, yz, xz, yz, zz], axis=-1).reshape(*p.shape[:-1], 3, 3)
    return np.asarray(matrix)


def isotropic_information_sums(
    points: FloatArray, beacons: FloatArray, fov: FieldOfView
) -> tuple[FloatArray, NDArray[np.int64]]:
    """The six upper entries (xx, yy, zz, xy, xz, yz) of the isotropic ``H^T H`` [1/m^2] of level
    receivers at ``points`` ``(P, 3)`` [m] from the ``beacons`` ``(n, 3)`` [m] inside ``fov``, and how
    many beacons each point sees; compiled (:func:`_information_blocks`)."""
    sums, n_used, _ = _information_blocks(points, beacons, Convention.ISOTROPIC, fov, None)
    return sums, n_used


@dataclass(frozen=True)
class DopResult:
    """DOP at a set of receiver positions.

    Attributes
    ----------
    dop : ndarray, shape (...)
        ``sqrt(tr((H^T H)^-1))`` [m/rad]; NaN exactly where :attr:`available` is ``False``. With
        per-bearing weights, relative to their reference angular error.
    available : ndarray of bool, shape (...)
        A DOP exists: enough beacons in view, a non-degenerate geometry, and (azimuth-polar) no beacon
        at the zenith.
    n_visible : ndarray of int, shape (...)
        Beacons that entered the DOP.
    convention : Convention
        The noise convention used.
    undefined : ndarray of bool, shape (...)
        Azimuth-polar convention only: directly below a beacon (within
        :data:`AZIMUTH_POLAR_MIN_POLAR_RAD`), where that convention's DOP does not exist (its limit
        depends on the direction of approach). Always ``False`` for the isotropic convention.
    """

    dop: FloatArray
    available: NDArray[np.bool_]
    n_visible: NDArray[np.int64]
    convention: Convention
    undefined: NDArray[np.bool_]

    @property
    def coverage(self) -> float:
        """Fraction of the positions where a DOP is available [-]."""
        return float(np.mean(self.available)) if self.available.size else 0.0

    def sigma_p(self, sigma_rad: float) -> FloatArray:
        """Positioning error ``sigma_a * DOP`` [m] for an angular error ``sigma_rad`` [rad] (eq. (1)).

        Notes
        -----
        Paper 001 [1]_ eq. (1), ``sigma_p = sigma_a * DOP``.

        References
        ----------
        .. [1] M. H. Bergen, A. Arafa, X. Jin, R. Klukas, and J. F. Holzman, "Characteristics of angular
           precision and dilution of precision for optical wireless positioning," *J. Lightw. Technol.*,
           vol. 33, no. 20, pp. 4253-4260, Oct. 2015 (DOI not verified).
        """
        return positive_sigma(sigma_rad) * self.dop


def _dop_of_information(
    information: _Information, min_beacons: int
) -> tuple[FloatArray, NDArray[np.bool_], NDArray[np.int64], NDArray[np.bool_]]:
    """DOP, availability, beacons used and undefined points from the information of a block of points
    (:func:`_information_blocks` or :func:`_weighted_information_blocks`), by
    :func:`optiloc._information.dop_from_sums`."""
    sums, n_visible, undefined = information
    from optiloc._information import dop_from_sums  # numba: loaded when a DOP is computed, not on import

    values, available = dop_from_sums(sums, n_visible, undefined, min_beacons, _MAX_CONDITION)
    return values, available, n_visible, undefined


def dop(
    receiver: ArrayLike,
    beacons: BeaconMap | ArrayLike,
    *,
    convention: str | Convention = Convention.AZIMUTH_POLAR,
    fov: FieldOfView | None = None,
    orientation: Rotation | None = None,
    min_beacons: int = 2,
    weights: BearingWeights | None = None,
) -> DopResult:
    """DOP of angle-of-arrival positioning at every receiver position (orientation known).

    Parameters
    ----------
    receiver : array_like, shape (..., 3)
        Receiver positions [m]; any batch shape.
    beacons : BeaconMap or array_like, shape (n, 3)
        Beacon positions [m].
    convention : {"azimuth-polar", "isotropic"}
        The noise convention (module notes).
    fov : FieldOfView, optional
        Only beacons inside the receiver's field of view count. ``None``: the hemisphere the
        receiver faces (polar angle up to 90 deg); ``FieldOfView.from_degrees(360)`` sees everything.
    orientation : Rotation, optional
        One receiver body-to-global rotation, for the FOV test and the ``weights`` (isotropic
        convention only: the azimuth-polar convention is defined for the papers' level receiver);
        ``None`` is level.
    min_beacons : int
        Beacons a fix needs (2 for AOA with known orientation, 3 without); points that see fewer
        are unavailable. A beacon at the receiver's own position gives no bearing and is left out.
    weights : BearingWeights, optional
        Per-bearing angular information relative to a reference ``sigma_a`` (isotropic convention
        only), e.g. a camera's (:func:`optiloc.planning.camera_weights`); its mask replaces ``fov``.
        ``DopResult.dop`` is then relative to that reference: ``sigma_p = sigma_a * dop``.

    Returns
    -------
    DopResult

    Raises
    ------
    InputError
        Fewer beacons in the map than ``min_beacons``, NaN positions, wrong shapes, an unknown
        convention, a batch of orientations, an orientation or weights with the azimuth-polar
        convention, weights with a ``fov``, or weights of the wrong shape.

    Notes
    -----
    Paper 001 [1]_ eq. (4), paper 000 [2]_ eq. (7): ``DOP = sqrt(tr[(H^T H)^-1])``. ``H^T H`` is formed
    in closed form from the rows of :func:`design_matrix` (with ``weights``: ``sum_i M W_i M^T / R_i^2``,
    ``M`` the body-to-global rotation), inverted by cofactors, vectorized over blocks of points and run
    on all cores; no per-point Python loop. ``sigma_p = sigma_a * DOP`` (:meth:`DopResult.sigma_p`) is
    paper 001 eq. (1).

    References
    ----------
    .. [1] M. H. Bergen, A. Arafa, X. Jin, R. Klukas, and J. F. Holzman, "Characteristics of angular
       precision and dilution of precision for optical wireless positioning," *J. Lightw. Technol.*,
       vol. 33, no. 20, pp. 4253-4260, Oct. 2015 (DOI not verified).
    .. [2] M. H. Bergen, F. S. Schaal, R. Klukas, J. Cheng, and J. F. Holzman, "Towards the implementation
       of a universal angle-based optical indoor positioning system," UBC Faculty Research and Publications
       (cIRcle), item 1.0396427 (journal, volume, pages, year and DOI not verified).
       https://open.library.ubc.ca/soa/cIRcle/collections/facultyresearchandpublications/52383/items/1.0396427
    """
    kind = as_convention(convention)
    p = as_points(receiver, "receiver positions")
    b = beacon_positions(beacons)
    optical_axis = None
    if orientation is not None:
        if kind is Convention.AZIMUTH_POLAR:
            raise InputError(
                "the azimuth-polar convention is the papers' level receiver; use the isotropic convention "
                "for a tilted receiver"
            )
        if not orientation.single:
            raise InputError(f"dop takes one orientation for all positions, got a batch of {len(orientation)}")
        optical_axis = np.asarray(orientation.as_matrix()[:, 2])  # body +z in the global frame
    if weights is not None and kind is Convention.AZIMUTH_POLAR:
        raise InputError("per-bearing weights generalize the isotropic convention; use the isotropic convention")
    if weights is not None and fov is not None:
        raise InputError("the bearing weights say which bearings the receiver measures; leave out the fov")
    if int(min_beacons) != min_beacons or min_beacons < 1:
        raise InputError(f"min_beacons must be a positive integer, got {min_beacons!r}")
    if len(b) < min_beacons:
        raise InputError(f"a fix needs at least {min_beacons} beacons; the map has {len(b)}")
    view = HEMISPHERE if fov is None else fov
    flat = p.reshape(-1, 3)
    starts = range(0, len(flat), _CHUNK_POINTS)

    def block(start: int) -> _Information:
        assert weights is not None  # blocks are for the weighted sums; the unweighted run in one pass
        return _weighted_information_blocks(flat[start : start + _CHUNK_POINTS], b, weights, orientation)

    if weights is None:  # one compiled pass over every position, on all cores
        information = _information_blocks(flat, b, kind, view, optical_axis)
    elif len(starts) > 1:  # numpy releases the GIL in the block's array arithmetic: threads run in parallel
        with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
            blocks = list(pool.map(block, starts))
        # the compiled DOP runs once, here: numba's parallel loops must not be entered from several threads
        information = tuple(np.concatenate(column) for column in zip(*blocks, strict=True))  # type: ignore[assignment]
    else:
        information = block(0)
    parts = [_dop_of_information(information, int(min_beacons))] if len(flat) else []
    shape = p.shape[:-1]
    if not parts:
        empty = np.empty(shape, bool)
        return DopResult(np.empty(shape), empty, np.empty(shape, np.int64), kind, empty)
    # the blocks cover ``flat`` in order: concatenated, they reshape to the receivers' batch shape
    values, available, n_visible, undefined = (
        np.concatenate(column).reshape(shape) for column in zip(*parts, strict=True)
    )
    return DopResult(values, available, n_visible, kind, undefined)


def dop_per_point_loop(
    receiver: ArrayLike,
    beacons: BeaconMap | ArrayLike,
    convention: str | Convention = Convention.AZIMUTH_POLAR,
) -> FloatArray:
    """Reference DOP ``(P,)`` by an explicit loop: ``H`` per point, ``numpy.linalg.inv(H^T H)``, trace.

    The baseline :func:`dop` is benchmarked and tested against; every beacon is used. Inputs are
    validated once, not per point.

    Notes
    -----
    Paper 001 [1]_ eq. (4) (``sigma_p = sigma_a * DOP``, eq. (1)) and paper 000 [2]_ eq. (7), computed
    as they are written.

    References
    ----------
    .. [1] M. H. Bergen, A. Arafa, X. Jin, R. Klukas, and J. F. Holzman, "Characteristics of angular
       precision and dilution of precision for optical wireless positioning," *J. Lightw. Technol.*,
       vol. 33, no. 20, pp. 4253-4260, Oct. 2015 (DOI not verified).
    .. [2] M. H. Bergen, F. S. Schaal, R. Klukas, J. Cheng, and J. F. Holzman, "Towards the implementation
       of a universal angle-based optical indoor positioning system," UBC Faculty Research and Publications
       (cIRcle), item 1.0396427 (journal, volume, pages, year and DOI not verified).
       https://open.library.ubc.ca/soa/cIRcle/collections/facultyresearchandpublications/52383/items/1.0396427
    """
    kind = as_convention(convention)
    p = as_points(receiver, "receiver positions").reshape(-1, 3)
    b = beacon_positions(beacons)
    out = np.empty(len(p))
    for index, point in enumerate(p):
        H = design_rows(b - point, kind)
        out[index] = math.sqrt(float(np.trace(np.linalg.inv(H.T @ H))))
    return out


def _skew(v: FloatArray) -> FloatArray:
    """Cross-product matrices ``[v]x`` ``(..., 3, 3)``."""
    zero = np.zeros(v.shape[:-1])
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    return np.stack([zero, -z, y, z, zero, -x, -y, x, zero], axis=-1).reshape(*v.shape[:-1], 3, 3)


def orientation_free_dop(
    receiver: ArrayLike,
    beacons: BeaconMap | ArrayLike,
    *,
    fov: FieldOfView | None = None,
    orientation: Rotation | None = None,
    min_beacons: int = 3,
) -> DopResult:
    """DOP of the position when the receiver orientation is estimated with it (isotropic convention).

    The position block of the inverse 6-DoF information of position and orientation: with
    ``P_i = I - u_i u_i^T``, ``N_pp = sum P_i / R_i^2``, ``N_ww = sum P_i`` and ``N_pw = sum [u_i]x / R_i``,
    ``DOP = sqrt(tr((N_pp - N_pw N_ww^-1 N_pw^T)^-1))``. ``sigma_a * DOP`` is the Cramer-Rao bound of
    the orientation-free solvers (ADOA, pose); it is never below the known-orientation DOP and does not
    depend on the orientation itself (only the field of view does).

    Parameters as for :func:`dop` (``min_beacons`` defaults to 3).

    Notes
    -----
    The DOP of paper 001 [1]_ eq. (4) with the orientation estimated alongside the position; the
    paper's DOP is the known-orientation one (:func:`dop`). The 6-DoF information and its Cramer-Rao
    reading are optiloc's.

    References
    ----------
    .. [1] M. H. Bergen, A. Arafa, X. Jin, R. Klukas, and J. F. Holzman, "Characteristics of angular
       precision and dilution of precision for optical wireless positioning," *J. Lightw. Technol.*,
       vol. 33, no. 20, pp. 4253-4260, Oct. 2015 (DOI not verified).
    """
    p = as_points(receiver, "receiver positions")
    b = beacon_positions(beacons)
    if len(b) < min_beacons:
        raise InputError(f"a fix needs at least {min_beacons} beacons; the map has {len(b)}")
    axis = np.array([0.0, 0.0, 1.0]) if orientation is None else np.asarray(orientation.as_matrix()[:, 2])
    flat = p.reshape(-1, 3)
    offsets = b[None] - flat[:, None]
    ranges = np.linalg.norm(offsets, axis=-1)
    apart = ranges > 0.0
    u = offsets / np.where(apart, ranges, 1.0)[..., None]
    used = apart & (HEMISPHERE if fov is None else fov).contains_cosine(u @ axis)
    weights = used.astype(np.float64)
    safe = np.where(apart, ranges, 1.0)  # range 1 where the weight is 0: no division by zero
    projector = np.eye(3) - u[..., :, None] * u[..., None, :]
    n_pp = np.einsum("pn,pnij->pij", weights / safe**2, projector)
    n_ww = np.einsum("pn,pnij->pij", weights, projector)
    n_pw = np.einsum("pn,pnij->pij", weights / safe, _skew(u))
    n_visible = used.sum(axis=1).astype(np.int64)
    # N_ww is inverted for the Schur complement below: it must be regular too (not all bearings parallel)
    regular = (n_visible >= min_beacons) & (np.linalg.cond(n_ww) < _MAX_CONDITION)
    values = np.full(len(flat), np.nan)
    if regular.any():  # the position block of the 6x6 inverse is the inverse of this Schur complement
        schur = n_pp[regular] - n_pw[regular] @ np.linalg.solve(n_ww[regular], np.swapaxes(n_pw[regular], -1, -2))
        good = np.linalg.cond(schur) < _MAX_CONDITION
        index = np.flatnonzero(regular)
        values[index[good]] = np.sqrt(np.trace(np.linalg.inv(schur[good]), axis1=1, axis2=2))
        regular[index[~good]] = False
    shape = p.shape[:-1]
    undefined = np.zeros(shape, dtype=bool)
    return DopResult(
        values.reshape(shape),
        regular.reshape(shape),
        n_visible.reshape(shape),
        Convention.ISOTROPIC,
        undefined,
    )
