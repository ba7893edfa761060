"""Tracking a moving receiver: a pose at every frame from a filter over its bearings (and an IMU).

:mod:`optiloc.track.factors` holds the GTSAM factors (a frame's bearings, constant velocity);
:mod:`optiloc.track.filter` the causal filter (:class:`PoseTracker`) and the offline smoother
(:func:`smooth`).
"""

from optiloc.track.filter import PoseTracker, TrackSettings, TrackState, TrackStatus, smooth

__all__ = ["PoseTracker", "TrackSettings", "TrackState", "TrackStatus", "smooth"]
