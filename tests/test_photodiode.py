import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from optiloc.beacons import BeaconMap, grid_layout
from optiloc.channel import PhotodiodeNoise, Room, lambertian_gain, lambertian_order, reflected_paths
from optiloc.errors import InputError
from optiloc.photodiode import CORNER_CUBE_NORMALS, CornerCube, corner_cube_measure, tone_amplitudes
from optiloc.receiver_comparison import compare_receivers
from optiloc.simulate import body_directions


def test_lambertian_channel_of_paper_002():
    assert lambertian_order(math.radians(60.0)) == pytest.approx(1.0)
    on_axis = lambertian_gain([0.0, 0.0, 3.0], [0.0, 0.0, 1.0], order=1.0, area_m2=1e-4)
    assert on_axis == pytest.approx(2.0 / (2.0 * math.pi * 4.0) * 1e-4)  # (m + 1) / (2 pi d^2) A
    a = lambertian_gain([1.0, 2.0, 3.0], [2.0, 1.0, 0.5], order=2.0)
    b = lambertian_gain([2.0, 1.0, 3.0], [1.0, 2.0, 0.5], order=2.0)  # mirrored: the same angles
    assert a == pytest.approx(b)
    narrow = lambertian_gain([0.0, 0.0, 3.0], [2.0, 0.0, 0.0], half_fov_rad=math.radians(30.0))
    assert narrow == 0.0  # 33.7 deg incidence, outside a 30 deg field of view


def test_noise_model_and_snr():
    noise = PhotodiodeNoise()
    assert noise.variance_a2(1e-6) == pytest.approx(9.2855e-15, rel=1e-4)  # Komine and Nakagawa's defaults, 10 MHz
    assert noise.variance_a2(0.0) > 0.0  # thermal and background shot noise even in the dark
    assert noise.variance_a2(1e-3) > noise.variance_a2(1e-6)
    assert noise.snr(2e-6) == pytest.approx((0.54 * 2e-6) ** 2 / noise.variance_a2(2e-6))
    wider = PhotodiodeNoise(bandwidth_hz=20e6)
    assert wider.variance_a2(1e-6) > 2 * noise.variance_a2(1e-6)  # thermal noise grows faster than B
    with pytest.raises(InputError, match="bandwidth_hz must be > 0"):
        PhotodiodeNoise(bandwidth_hz=0.0)


def test_first_order_reflections_converge_and_scale():
    room = Room(5.0, 5.0, 3.0, reflectivity=0.8)
    coarse, _ = reflected_paths([[2.0, 4.0, 3.0]], [[2.5, 2.0, 0.85]], room, patch_m=0.2)
    fine, delays = reflected_paths([[2.0, 4.0, 3.0]], [[2.5, 2.0, 0.85]], room, patch_m=0.05)
    assert fine.sum() == pytest.approx(coarse.sum(), rel=0.02)
    los = lambertian_gain([2.0, 4.0, 3.0], [2.5, 2.0, 0.85])
    assert 0.05 < fine.sum() / los < 0.5  # tens of percent of the line of sight
    assert delays.min() > np.linalg.norm([0.5, -2.0, -2.15]) / 299_792_458.0  # a bounce is longer
    half, _ = reflected_paths([[2.0, 4.0, 3.0]], [[2.5, 2.0, 0.85]], Room(5, 5, 3, 0.4), patch_m=0.05)
    assert half.sum() == pytest.approx(fine.sum() / 2)


def test_the_corner_cube_measures_aoas_inside_its_octant():
    assert np.allclose(CORNER_CUBE_NORMALS @ CORNER_CUBE_NORMALS.T, np.eye(3), atol=1e-12)
    cube = CornerCube()
    beacons = grid_layout(3, 3, 0.5, 1.25, center=(0.5, 0.5))
    tilt = Rotation.from_euler("xyz", [4.0, -3.0, 20.0], degrees=True)
    currents = cube.photocurrents(beacons.positions, [0.4, 0.55, 0.3], tilt, power_w=2.0)
    directions, lit = CornerCube.directions(currents)
    truth = CornerCube.true_directions(beacons.positions, [0.4, 0.55, 0.3], tilt)
    assert np.array_equal(lit, CornerCube.in_view(truth)) and 2 <= lit.sum() < 9
    assert np.allclose(directions[lit], truth[lit], atol=1e-12)  # power and distance drop out
    # the octant is pi/2 sr: an eighth of the sphere
    rng = np.random.default_rng(0)
    samples = rng.normal(size=(200_000, 3))
    assert np.mean(CornerCube.in_view(samples)) == pytest.approx(1 / 8, abs=0.003)


def test_frequency_identification_like_fig_2():
    """Two beacons at 1.2 and 1.4 kHz: each photodiode's spectrum holds both tones with that beacon's
    photocurrent, and the AOAs come out."""
    beacons = BeaconMap(["B1", "B2"], [[0.0, 0.5, 1.25], [0.5, 1.0, 1.25]])
    position = np.array([0.45, 0.6, 0.2])
    measured = corner_cube_measure(CornerCube(), beacons, [1200.0, 1400.0], position, rng=0)
    currents = CornerCube().photocurrents(beacons.positions, position)
    assert np.allclose(measured.currents_a, currents, rtol=1e-3)
    truth = body_directions(position, beacons.positions)
    assert measured.bearings.ids == ("B1", "B2")
    assert np.allclose(measured.bearings.directions, truth, atol=1e-3)
    peak = np.argmax(measured.spectrum_a[0])
    assert measured.spectrum_frequencies_hz[peak] in (1200.0, 1400.0)
    with pytest.raises(InputError, match="its own frequency"):
        corner_cube_measure(CornerCube(), beacons, [1200.0, 1200.0], position)
    with pytest.raises(InputError, match="Nyquist"):
        tone_amplitudes(np.zeros((3, 100)), 2000.0, [1200.0])


def test_corner_cube_errs_more_and_sees_less_than_a_camera():
    """Paper 000: corner cubes about 2.4 deg and 5 cm, cameras about 1 deg and 1.4 cm."""
    beacons = grid_layout(3, 3, 0.5, 1.25, center=(0.5, 0.5))
    cube, camera = compare_receivers(beacons, ((0, 1), (0, 1), (0, 1)), points=120)
    assert cube.bearing_error_rms_deg == pytest.approx(2.4, abs=0.8)
    assert camera.fixes == 120 and cube.fixes < 120 and cube.beacons_seen_mean < 9
    assert 0.02 < cube.as_dict()["mean_error_m"] < 0.08
    assert 0.005 < camera.as_dict()["mean_error_m"] < 0.025
    ideal, _ = compare_receivers(beacons, ((0, 1), (0, 1), (0, 1)), points=60, tilt_sigma_deg=0.0, gain_sigma=0.0)
    assert np.median(ideal.errors_m) < 1e-3  # an ideal cube: only photodiode noise


def test_wall_reflections_mislead_the_corner_cube():
    """Light off the walls reaches photodiodes the beacon's direct light misses: beacons outside the
    octant seem to be in it, with wrong AOAs."""
    beacons = grid_layout(3, 3, 0.5, 1.25, center=(1.5, 1.5))
    volume = ((1.0, 2.0), (1.0, 2.0), (0.0, 1.0))
    dry, _ = compare_receivers(beacons, volume, points=40, tilt_sigma_deg=0.0, gain_sigma=0.0)
    wet, _ = compare_receivers(
        beacons, volume, points=40, tilt_sigma_deg=0.0, gain_sigma=0.0, room=Room(3.0, 3.0, 1.25, 0.5)
    )
    assert wet.beacons_seen_mean > dry.beacons_seen_mean
    assert wet.bearing_error_rms_deg > 3 * dry.bearing_error_rms_deg
    assert np.mean(wet.errors_m) > 3 * np.mean(dry.errors_m)
