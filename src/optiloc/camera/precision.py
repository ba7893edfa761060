"""How centroid noise on the sensor becomes angular error of a bearing.

A spot's centroid has pixel noise ``sigma_px`` per axis: :func:`centroid_sigma_px` derives it from the
spot (its electrons and size) and the sensor (read noise, background light, and the quantization of
pixel values into digital numbers). The position itself is not quantized by the pixel grid: the
intensity-weighted centroid of a whole spot's pixel sums is exactly its centre for any spot shape
(by Poisson summation the pixel-integrated profile's first moment is the PSF's), so pixel
quantization enters as the rounding of each pixel's value, ``1/12`` of a digital number squared,
which matters for dim spots and coarse gains (paper 001: a ~30 um spot on 6 um pixels keeps it
small). Through
the projection's Jacobian ``J = d pixel / d angle`` (2 x 2, in the tangent plane of the bearing) the
angular covariance is ``sigma_px^2 (J^T J)^-1``. Along the radial (polar) direction this is
``sigma_px / |d rho / d theta|``, constant for paper 001's linear microlens; across it the tangential
error is ``sigma_px sin(theta) / rho``, so the *azimuth* error ``sigma_px / rho`` grows towards the
image centre, as paper 000 section II.B.2 says.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optiloc._validate import positive
from optiloc.camera.model import CameraModel
from optiloc.geometry import direction_from_azimuth_polar, tangent_basis, unit_vectors

__all__ = ["AngularSigma", "angular_sigma", "bearing_information", "centroid_sigma_px"]

FloatArray = NDArray[np.float64]
_STEP_RAD = 1e-6
"""Central-difference step of the projection's Jacobian [rad]: truncation error ~1e-12 relative, rounding
~1e-10 relative for pixel coordinates of order 1e3."""


def centroid_sigma_px(
    signal_e: float,
    psf_sigma_px: float,
    *,
    read_noise_e: float = 0.0,
    background_e: float = 0.0,
    gain_dn_per_e: float | None = None,
    box_radius_px: int | None = None,
) -> float:
    """Standard deviation [px] per axis of the intensity-weighted centroid of a Gaussian spot.

    Parameters
    ----------
    signal_e : float
        Electrons in the spot.
    psf_sigma_px : float
        The spot's Gaussian standard deviation [px].
    read_noise_e, background_e : float
        Read noise [e] and background electrons per pixel (their shot noise counts too).
    gain_dn_per_e : float, optional
        Digital numbers per electron: each pixel's rounding adds ``1 / (12 g^2)`` e^2. None: no rounding.
    box_radius_px : int, optional
        Half-width of the square box summed around the spot; default ``ceil(4 sigma) + 4``.

    Notes
    -----
    ``var(c_u) = sum_k (u_k - c)^2 var_k / S^2`` over the box's pixels, ``var_k = s_k + b + r^2 +
    1 / (12 g^2)`` (shot noise of the spot's share ``s_k`` and of the background, read noise,
    rounding), ``S`` the signal: the first-order propagation of independent pixel noise through
    ``c = sum u_k p_k / sum p_k``.
    """
    signal = positive(signal_e, "signal_e [electrons]")
    sigma = positive(psf_sigma_px, "psf_sigma_px [px]")
    # +-4 sigma per axis holds all but ~1e-4 of a Gaussian spot's light; 4 more pixels of background, like
    # the extractor's box margin (ExtractSettings.margin_px)
    radius = box_radius_px if box_radius_px is not None else int(np.ceil(4 * sigma)) + 4
    offsets = np.arange(-radius, radius + 1, dtype=np.float64)
    from scipy import special

    edges = (offsets[:, None] + np.array([-0.5, 0.5])[None, :]) / (sigma * np.sqrt(2.0))
    share = 0.5 * np.diff(special.erf(edges), axis=1)[:, 0]  # a centred spot's fraction per pixel column
    spot = signal * share[:, None] * share[None, :]  # a Gaussian separates: pixel share = column x row share
    rounding = 0.0 if gain_dn_per_e is None else 1.0 / (12.0 * positive(gain_dn_per_e, "gain_dn_per_e") ** 2)
    variance = spot + background_e + read_noise_e**2 + rounding
    # the u offsets run along the columns (axis 1); by symmetry the v axis has the same sigma
    return float(np.sqrt(np.sum(offsets[None, :] ** 2 * variance) / signal**2))


def _jacobian(camera: CameraModel, directions: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``d pixel / d (angle along e1, e2)`` ``(..., 2, 2)`` by central differences, and the basis."""
    e1, e2 = tangent_basis(directions)
    columns = []
    # an extreme distortion (a coefficient of 1e300) overflows: that slope is no information, NaN below
    with np.errstate(over="ignore", invalid="ignore"):
        for e in (e1, e2):  # the formula itself: a bearing at the edge of the view still has a slope
            plus = camera.model_pixels(unit_vectors(directions + _STEP_RAD * e))
            minus = camera.model_pixels(unit_vectors(directions - _STEP_RAD * e))
            columns.append((plus - minus) / (2.0 * _STEP_RAD))
        jacobian = np.stack(columns, axis=-1)
        # products of slopes near the float limit overflow too: no information either
        usable = np.all(np.isfinite(np.swapaxes(jacobian, -1, -2) @ jacobian), axis=(-1, -2))
        outside = ~camera.project(directions).in_fov  # NaN, not a slope, where the camera does not see
    return np.where((outside | ~usable)[..., None, None], np.nan, jacobian), e1, e2


def bearing_information(camera: CameraModel, directions: ArrayLike, sigma_px: float) -> FloatArray:
    """Fisher information ``(..., 3, 3)`` [1/rad^2] on each body-frame bearing's direction.

    ``B^T J^T J B / sigma_px^2`` with ``B`` the tangent basis: rank 2, zero along the bearing; NaN
    outside the camera's field of view. Divided by ``R^2`` and summed over beacons (in a common
    frame) it is the information on the receiver position.
    """
    u = unit_vectors(directions)
    jacobian, e1, e2 = _jacobian(camera, u)
    metric = np.swapaxes(jacobian, -1, -2) @ jacobian / positive(sigma_px, "sigma_px") ** 2
    basis = np.stack([e1, e2], axis=-2)  # (..., 2, 3): rows e1, e2
    # lift the 2x2 tangent-plane information into 3-D; B^T M B has the bearing in its null space
    return np.asarray(np.swapaxes(basis, -1, -2) @ metric @ basis)


@dataclass(frozen=True)
class AngularSigma:
    """Angular standard deviations of a bearing against its polar angle.

    Attributes
    ----------
    polar_rad : ndarray
        Polar angles evaluated [rad].
    radial_rad, tangential_rad : ndarray
        Standard deviation along the polar direction and across it (the physical angle) [rad].
    azimuth_rad : ndarray
        Standard deviation of the azimuth, ``tangential / sin(theta)`` [rad] (infinite at the axis).
    isotropic_rad : ndarray
        ``sqrt((radial^2 + tangential^2) / 2)``: the single sigma of the isotropic convention [rad].
    """

    polar_rad: FloatArray
    radial_rad: FloatArray
    tangential_rad: FloatArray
    azimuth_rad: FloatArray
    isotropic_rad: FloatArray


def angular_sigma(
    camera: CameraModel, polar_rad: ArrayLike, sigma_px: float = 0.3, azimuth_rad: float = 0.0
) -> AngularSigma:
    """Predicted angular error of a bearing at polar angles ``polar_rad`` [rad] for centroid noise
    ``sigma_px`` [px] per axis; NaN outside the field of view.

    Use it to turn a camera into the ``sigma_a(theta)`` the DOP analysis needs, instead of a constant
    1 deg (:func:`optiloc.planning.camera_room_map`).

    Notes
    -----
    The covariance ``sigma_px^2 (J^T J)^-1`` of the module docstring, resolved along the polar and the
    azimuthal directions. It reproduces the two observations of the papers: the azimuth error grows
    towards the image centre (paper 000 [1]_, section II.B.2, quantisation error "grows as the focal
    spot approaches the origin"), and paper 001 [2]_ (section II.A, Fig. 3) measures ``sigma_a ~ 1 deg``
    over its linear microlens's field of view, where the radial error ``sigma_px / |d rho / d theta|``
    is constant (eq. (3)). The papers give no formula; this is the first-order propagation through the
    camera model.

    References
    ----------
    .. [1] M. H. Bergen, F. S. Schaal, R. Klukas, J. Cheng, and J. F. Holzman, "Towards the implementation
       of a universal angle-based optical indoor positioning system," UBC Faculty Research and Publications
       (cIRcle), item 1.0396427 (journal, volume, pages, year and DOI not verified).
       https://open.library.ubc.ca/soa/cIRcle/collections/facultyresearchandpublications/52383/items/1.0396427
    .. [2] M. H. Bergen, A. Arafa, X. Jin, R. Klukas, and J. F. Holzman, "Characteristics of angular
       precision and dilution of precision for optical wireless positioning," *J. Lightw. Technol.*,
       vol. 33, no. 20, pp. 4253-4260, Oct. 2015 (DOI not verified).
    """
    theta = np.atleast_1d(np.asarray(polar_rad, dtype=np.float64))
    u = direction_from_azimuth_polar(np.full(theta.shape, float(azimuth_rad)), theta)
    jacobian, e1, e2 = _jacobian(camera, u)
    metric = np.swapaxes(jacobian, -1, -2) @ jacobian
    finite = np.all(np.isfinite(metric), axis=(-1, -2))
    covariance = np.full(metric.shape, np.nan)
    covariance[finite] = positive(sigma_px, "sigma_px") ** 2 * np.linalg.pinv(metric[finite])
    # express along e_theta (radial) and e_phi (tangential)
    polar_direction = np.stack(
        [np.cos(theta) * np.cos(azimuth_rad), np.cos(theta) * np.sin(azimuth_rad), -np.sin(theta)], axis=-1
    )
    a = np.stack([np.sum(polar_direction * e1, axis=-1), np.sum(polar_direction * e2, axis=-1)], axis=-1)
    b = np.stack([-a[..., 1], a[..., 0]], axis=-1)  # the perpendicular in the tangent plane
    radial = np.sqrt(np.einsum("...i,...ij,...j->...", a, covariance, a))
    tangential = np.sqrt(np.einsum("...i,...ij,...j->...", b, covariance, b))
    with np.errstate(divide="ignore"):
        azimuth = tangential / np.sin(theta)
    return AngularSigma(theta, radial, tangential, azimuth, np.sqrt((radial**2 + tangential**2) / 2.0))
