"""Photodiode receivers: the corner-cube AOA receiver and the two-photodiode phase-TDOA receiver.

=====================  ============================================================================
module                 holds
=====================  ============================================================================
:mod:`.corner_cube`    paper 000's corner cube: photocurrents, tones per photodiode -> bearings
                       (:func:`corner_cube_measure`), its Fig. 2 (:func:`two_beacon_spectrum`)
:mod:`.tdoa_link`      paper 002's receiver (:class:`TdoaReceiver`) and front end (:class:`TdoaLink`:
                       eq. (1) and (3) signals, band-pass, phase detectors, eq. (6) distance
                       differences)
:mod:`.tdoa_study`     paper 002's simulation: its scenario, noise readings with their CRBs, one point
                       over noise draws, the floor grid, the room-size sweep
:mod:`.comparison`     corner cube against camera over a working volume (coverage, AOA error, position
                       error)
:mod:`.methods`        RSS, TDOA (with and without amplitudes) and the corner cube over paper 002's
                       floor, under one noise model (:func:`compare_methods`)
=====================  ============================================================================

The TDOA solver, which turns distance differences into a position, is :mod:`optiloc.solve.tdoa`.
"""

from optiloc.photodiode.comparison import ReceiverStats, compare_receivers, paper_comparison
from optiloc.photodiode.corner_cube import (
    CORNER_CUBE_NORMALS,
    CornerCube,
    CornerCubeMeasurement,
    TwoBeaconSpectrum,
    corner_cube_measure,
    tone_amplitudes,
    two_beacon_spectrum,
)
from optiloc.photodiode.methods import METHOD_NAMES, MethodComparison, MethodMap, compare_methods
from optiloc.photodiode.tdoa_link import (
    PhaseMethod,
    TdoaLink,
    TdoaReceiver,
    band_pass,
    check_receiver_fits,
    measure_distance_differences,
    measure_tone_amplitudes,
    phase_difference,
    receiver_ends,
    receiver_misfit,
)
from optiloc.photodiode.tdoa_study import (
    NOISE_KINDS,
    GridResult,
    NoiseSpec,
    PointResult,
    Scenario,
    distance_sigma_m,
    error_grid,
    measured_fixes,
    paper_scenario,
    parse_noise,
    room_sweep,
    simulate_point,
    with_reflections,
)

__all__ = [
    "CORNER_CUBE_NORMALS",
    "METHOD_NAMES",
    "NOISE_KINDS",
    "CornerCube",
    "CornerCubeMeasurement",
    "GridResult",
    "MethodComparison",
    "MethodMap",
    "NoiseSpec",
    "PhaseMethod",
    "PointResult",
    "ReceiverStats",
    "Scenario",
    "TdoaLink",
    "TdoaReceiver",
    "TwoBeaconSpectrum",
    "band_pass",
    "check_receiver_fits",
    "compare_methods",
    "compare_receivers",
    "corner_cube_measure",
    "distance_sigma_m",
    "error_grid",
    "measure_distance_differences",
    "measure_tone_amplitudes",
    "measured_fixes",
    "paper_comparison",
    "paper_scenario",
    "parse_noise",
    "phase_difference",
    "receiver_ends",
    "receiver_misfit",
    "room_sweep",
    "simulate_point",
    "tone_amplitudes",
    "two_beacon_spectrum",
    "with_reflections",
]
