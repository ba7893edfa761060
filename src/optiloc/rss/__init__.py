"""Received-signal-strength (RSS) positioning with photodiodes: the model, measurement files,
calibration and fingerprints.

=======================  ==========================================================================
module                   holds
=======================  ==========================================================================
:mod:`.model`            the Lambertian RSS model (paper 002 eq. (2) with a detector order) per LED:
                         :class:`RssModel`, :func:`rss_prediction`, model files
:mod:`.measurements`     RSS measurement files, long and wide (:class:`RssEpoch`, :func:`load_rss`)
:mod:`.simulate`         readings at known poses with the model's noise (:func:`simulate_rss`)
:mod:`.calibrate`        gains and orders fitted to reference points (:func:`calibrate_model`)
:mod:`.fingerprint`      the model-free baseline: weighted k-nearest neighbours on a survey
=======================  ==========================================================================

The solver, which turns readings into a position, is :func:`optiloc.solve.rss` (``METHODS["rss"]``).
"""

from optiloc.rss.calibrate import CALIBRATION_PARAMETERS, Calibration, calibrate_model
from optiloc.rss.fingerprint import Fingerprints, fingerprint_locate, fingerprints_from_survey
from optiloc.rss.measurements import RssEpoch, load_rss, save_rss
from optiloc.rss.model import (
    RssModel,
    load_model,
    model_document,
    rss_crb,
    rss_log_gradient,
    rss_prediction,
    save_model,
    tilted_normals,
)
from optiloc.rss.simulate import simulate_rss

__all__ = [
    "CALIBRATION_PARAMETERS",
    "Calibration",
    "Fingerprints",
    "RssEpoch",
    "RssModel",
    "calibrate_model",
    "fingerprint_locate",
    "fingerprints_from_survey",
    "load_model",
    "load_rss",
    "model_document",
    "rss_crb",
    "rss_log_gradient",
    "rss_prediction",
    "save_model",
    "save_rss",
    "simulate_rss",
    "tilted_normals",
]
