"""Tracking a moving receiver: a pose at every frame from a filter over its bearings (and an IMU).

:mod:`optiloc.track.filter` holds the tracker (:class:`PoseTracker`) and the offline smoother
(:func:`smooth`); :mod:`optiloc.track.ekf` and :mod:`optiloc.track.graph` its two estimators on the
models of :mod:`optiloc.track.motion`; :mod:`optiloc.track.factors` the GTSAM factors;
:mod:`optiloc.track.records` the track file; :mod:`optiloc.track.evaluate` its scores against a truth;
:mod:`optiloc.track.simulate` a scene's bearings at every frame without video.
"""

from optiloc.track.filter import ESTIMATORS, PoseTracker, smooth
from optiloc.track.state import TrackSettings, TrackState, TrackStatus

__all__ = ["ESTIMATORS", "PoseTracker", "TrackSettings", "TrackState", "TrackStatus", "smooth"]
