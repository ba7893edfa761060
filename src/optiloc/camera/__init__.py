"""Camera receivers: projection models, calibration and angular precision."""

from optiloc.camera.calibrate import (
    OBSERVATION_COLUMNS,
    Calibration,
    Observations,
    calibrate,
    load_observations,
    save_observations,
)
from optiloc.camera.model import MODELS, CameraModel, Projection, camera_from_document, load_camera, save_camera
from optiloc.camera.precision import AngularSigma, angular_sigma, bearing_information, centroid_sigma_px

__all__ = [
    "MODELS",
    "OBSERVATION_COLUMNS",
    "AngularSigma",
    "Calibration",
    "CameraModel",
    "Observations",
    "Projection",
    "angular_sigma",
    "bearing_information",
    "calibrate",
    "camera_from_document",
    "centroid_sigma_px",
    "load_camera",
    "load_observations",
    "save_camera",
    "save_observations",
]
