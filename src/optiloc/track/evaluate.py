"""A track against the truth: position and orientation errors, errors in outages, and consistency.

Consistency is the normalised estimation error squared (NEES, Bar-Shalom et al. section 5.4): for an
honest covariance the position NEES ``e^T C^-1 e`` follows a chi-square law with 3 degrees of freedom
(6 for the pose, with the rotation error ``log(R R_true^T)`` about the global axes, of the same sign as
the position error ``p - p_true``). The share of frames whose NEES lies inside that law's central 95 %
band is 95 % for an honest filter; far less means the covariance is too small (or, with most frames
under the band, too large). Frames in a row are correlated, so the mean NEES over a run wanders more
than independent draws would.

An *outage* frame is one where the truth has fewer than two beacons in view.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation
from scipy.stats import chi2

from optiloc.errors import InputError
from optiloc.evaluate import ErrorStats, error_stats
from optiloc.records import Truth
from optiloc.track.records import Track
from optiloc.track.state import TrackState

__all__ = ["TrackEvaluation", "evaluate_track", "score_track", "track_of_states"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class TrackEvaluation:
    """Scores of a track (module notes).

    Attributes
    ----------
    position : ErrorStats
        3D position error of every frame with a pose [m].
    orientation_deg : dict
        Mean, median, p95 and max orientation error [deg].
    outage : ErrorStats
        Position error of the outage frames.
    outage_sigma_ratio : float
        RMS over outage frames of the error over the predicted 3D standard deviation ``sqrt(tr C)``.
    nees_position, nees_pose : float
        Mean NEES (3 and 6 degrees of freedom).
    inside_band_position, inside_band_pose : float
        Share of frames whose NEES is inside its chi-square law's central 95 % band.
    statuses : dict
    rejected : int
        Bearings the gate refused.
    latency_ms : dict
        Median, p95 and max of the causal filter's time per frame [ms] (empty when the track does
        not record it).
    times_s, errors_m, sigma_m, orientation_errors_deg, truth_m, estimate_m, outage_frames
        Per frame with a pose, for the plot.
    """

    position: ErrorStats
    orientation_deg: dict[str, float]
    outage: ErrorStats
    outage_sigma_ratio: float
    nees_position: float
    nees_pose: float
    inside_band_position: float
    inside_band_pose: float
    statuses: dict[str, int]
    rejected: int
    frames: int
    times_s: FloatArray
    errors_m: FloatArray
    sigma_m: FloatArray
    truth_m: FloatArray
    estimate_m: FloatArray
    outage_frames: NDArray[np.bool_]
    orientation_errors_deg: FloatArray
    latency_ms: dict[str, float]

    def as_dict(self) -> dict[str, Any]:
        return {
            "frames": self.frames, "position": self.position.as_dict(), "orientation_deg": self.orientation_deg,
            "outage": {**self.outage.as_dict(), "error_over_sigma_rms": self.outage_sigma_ratio},
            "nees": {"position_mean": self.nees_position, "pose_mean": self.nees_pose,
                     "position_inside_95_band": self.inside_band_position,
                     "pose_inside_95_band": self.inside_band_pose},
            "statuses": self.statuses, "rejected_bearings": self.rejected, "latency_ms": self.latency_ms,
        }  # fmt: skip


def _inside(nees: FloatArray, dof: int) -> float:
    low, high = (float(chi2.ppf(q, dof)) for q in (0.025, 0.975))
    return float(np.mean((nees >= low) & (nees <= high))) if len(nees) else math.nan


def score_track(
    track: Track, positions_m: FloatArray, rotations: Rotation, beacons_in_view: NDArray[np.int64]
) -> TrackEvaluation:
    """Score a track whose frame ``k`` has the true position ``positions_m[k]``, orientation
    ``rotations[k]`` and ``beacons_in_view[k]`` beacons in view."""
    pose = track.has_pose
    if not (len(positions_m) == len(rotations) == len(beacons_in_view) == len(track)):
        raise InputError(f"score_track: {len(track)} frames of track but truths of {len(positions_m)}, "
                         f"{len(rotations)} and {len(beacons_in_view)}")  # fmt: skip
    if not pose.any():
        raise InputError("the track has no frame with a pose: nothing to score")
    estimate, truth = track.positions_m[pose], positions_m[pose]
    error = estimate - truth
    covariance = track.covariance[pose]
    turned = (track.rotations() * rotations[np.flatnonzero(pose)].inv()).as_rotvec()  # estimate = Exp(e) true
    full = np.concatenate([error, turned], axis=1)
    nees3 = np.einsum("ni,ni->n", error, np.linalg.solve(covariance[:, :3, :3], error[..., None])[..., 0])
    nees6 = np.einsum("ni,ni->n", full, np.linalg.solve(covariance, full[..., None])[..., 0])
    sigma = np.sqrt(np.clip(np.einsum("nii->ni", covariance[:, :3, :3]), 0.0, None))
    outage = beacons_in_view[pose] < 2
    spread = np.linalg.norm(sigma, axis=1)
    degrees = np.degrees(np.linalg.norm(turned, axis=1))
    ratio = np.linalg.norm(error[outage], axis=1) / spread[outage]
    latency = 1e3 * track.latencies_s[np.isfinite(track.latencies_s)]
    latency_ms = {} if not len(latency) else {
        "median": float(np.median(latency)), "p95": float(np.percentile(latency, 95)), "max": float(latency.max()),
    }  # fmt: skip
    return TrackEvaluation(
        position=error_stats(error, sigma), outage=error_stats(error[outage], sigma[outage]),
        orientation_deg={"mean": float(degrees.mean()), "median": float(np.median(degrees)),
                         "p95": float(np.percentile(degrees, 95)), "max": float(degrees.max())},
        outage_sigma_ratio=float(np.sqrt(np.mean(ratio**2))) if outage.any() else math.nan,
        nees_position=float(nees3.mean()), nees_pose=float(nees6.mean()),
        inside_band_position=_inside(nees3, 3), inside_band_pose=_inside(nees6, 6),
        statuses=dict(Counter(track.status)), rejected=sum(len(r) for r in track.rejected_ids), frames=len(track),
        times_s=track.times_s[pose], errors_m=np.linalg.norm(error, axis=1), sigma_m=spread, truth_m=truth,
        estimate_m=estimate, outage_frames=outage, orientation_errors_deg=degrees, latency_ms=latency_ms,
    )  # fmt: skip


def evaluate_track(track: Track, truth: Truth) -> TrackEvaluation:
    """Score a track against the truth of the clip it came from (each track frame matched to the
    truth's frame at its time).

    Raises
    ------
    InputError
        A track time with no truth frame within half a frame (another clip's truth).
    """
    step = float(np.median(np.diff(truth.times_s))) if len(truth.times_s) > 1 else 1.0
    nearest = np.clip(np.searchsorted(truth.times_s, track.times_s), 0, len(truth.times_s) - 1)
    before = np.clip(nearest - 1, 0, None)
    closer = np.abs(truth.times_s[before] - track.times_s) < np.abs(truth.times_s[nearest] - track.times_s)
    match = np.where(closer, before, nearest)
    off = np.abs(truth.times_s[match] - track.times_s)
    if np.any(off > 0.5 * step + 1e-9):
        k = int(np.argmax(off))
        raise InputError(f"track time {track.times_s[k]:g} s has no truth frame (the truth spans "
                         f"{truth.times_s[0]:g} to {truth.times_s[-1]:g} s): not the same clip")  # fmt: skip
    return score_track(track, truth.positions_m[match], truth.rotations[match], truth.visible[match].sum(axis=1))


def track_of_states(states: list[TrackState]) -> Track:
    """A :class:`Track` of the tracker's states (as :func:`optiloc.track.records.load_track` would read
    them from its file)."""
    nan4 = np.full(4, math.nan)
    return Track(
        times_s=np.array([s.time_s for s in states]), status=tuple(s.status.value for s in states),
        positions_m=np.array([s.position_m for s in states]),
        quaternions=np.array([s.rotation.as_quat() if s.rotation is not None else nan4 for s in states]),
        velocities_m_s=np.array([s.velocity_m_s for s in states]),
        covariance=np.array([s.covariance[:6, :6] for s in states]),
        used_ids=tuple(s.used_ids for s in states), rejected_ids=tuple(s.rejected_ids for s in states),
        latencies_s=np.array([s.latency_s for s in states]),
    )  # fmt: skip
