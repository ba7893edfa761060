"""Corner cube against camera: positioning error over a room with each receiver's bearings.

Paper 000 compares the two receiver architectures from the literature: a corner cube of photodiodes
measures AOAs to about 2.4 deg within roughly ``pi/2`` sr and positioned to about 5 cm, a camera to
about 1 deg over more than ``2 pi`` sr and 1.4 cm. :func:`compare_receivers` measures both in the same
room: random receiver positions in a working volume under a beacon map, each receiver's bearings
(the corner cube's from its simulated photocurrents, :func:`optiloc.photodiode.corner_cube_measure`;
the camera's with isotropic noise of its angular error), the AOA solver, and the position errors.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from optiloc.beacons import BeaconMap
from optiloc.channel import Room
from optiloc.errors import InputError
from optiloc.evaluate import error_stats
from optiloc.geometry import FieldOfView, angle_between
from optiloc.photodiode import CornerCube, corner_cube_measure
from optiloc.simulate import body_directions, simulate_bearings
from optiloc.solve import aoa

__all__ = ["ReceiverStats", "compare_receivers"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ReceiverStats:
    """One receiver's results over the points."""

    name: str
    points: int
    fixes: int
    """Points with a position (at least 2 beacons seen)."""
    beacons_seen_mean: float
    bearing_error_rms_deg: float
    error_vectors_m: FloatArray
    """``(fixes, 3)`` fix minus truth [m]."""

    @property
    def errors_m(self) -> FloatArray:
        """3D error of each fix [m]."""
        return np.asarray(np.linalg.norm(self.error_vectors_m, axis=-1))

    def as_dict(self) -> dict[str, Any]:
        stats = error_stats(self.error_vectors_m)
        return {
            "receiver": self.name,
            "points": self.points,
            "coverage": self.fixes / self.points,
            "beacons_seen_mean": self.beacons_seen_mean,
            "bearing_error_rms_deg": self.bearing_error_rms_deg,
            "mean_error_m": stats.mean_m,
            "median_error_m": stats.median_m,
            "p95_error_m": stats.p95_m,
        }


def compare_receivers(
    beacons: BeaconMap,
    volume_m: tuple[tuple[float, float], tuple[float, float], tuple[float, float]],
    *,
    points: int = 200,
    cubes: int = 10,
    tilt_sigma_deg: float = 1.5,
    gain_sigma: float = 0.03,
    camera_sigma_deg: float = 1.0,
    camera_fov: FieldOfView | None = None,
    power_w: float = 1.0,
    room: Room | None = None,
    rng: int = 0,
    progress: Callable[[int], None] | None = None,
) -> tuple[ReceiverStats, ReceiverStats]:
    """Position errors of a corner cube and of a camera at the same random points (level receivers,
    orientation known: AOA).

    Parameters
    ----------
    beacons : BeaconMap
    volume_m : ((x0, x1), (y0, y1), (z0, z1))
        Where the receiver points are drawn (uniformly) [m].
    points : int
        Receiver positions.
    cubes : int
        Different imperfect corner cubes (each a fixed misalignment ``tilt_sigma_deg`` per axis and
        gain error ``gain_sigma``), the points shared among them.
    camera_sigma_deg : float
        The camera's angular error (paper 000: about 1 deg), isotropic per bearing.
    camera_fov : FieldOfView, optional
        The camera's field of view; the hemisphere if omitted.
    power_w : float
        Beacon optical power [W] (each modulated at its own frequency for the corner cube, 1.2 kHz
        and up in 0.2 kHz steps like paper 000 Fig. 2).
    room : Room, optional
        Reflecting walls: their first-order reflections reach the corner cube's photodiodes (the
        camera sees them as diffuse background, not as spots, and is left as it is).

    Returns
    -------
    (corner cube, camera) : ReceiverStats
    """
    if points < 1 or cubes < 1:
        raise InputError("points and cubes must be >= 1")
    generator = np.random.default_rng(rng)
    bounds = np.asarray(volume_m, dtype=np.float64)
    if bounds.shape != (3, 2) or np.any(bounds[:, 1] < bounds[:, 0]):
        raise InputError("volume_m must be ((x0, x1), (y0, y1), (z0, z1)) with x0 <= x1 ...")
    positions = generator.uniform(bounds[:, 0], bounds[:, 1], (points, 3))
    frequencies = 1200.0 + 200.0 * np.arange(len(beacons))
    fov = camera_fov or FieldOfView.from_degrees(180.0)
    results: dict[str, tuple[list[FloatArray], list[int], list[float]]] = {
        "corner cube": ([], [], []),
        "camera": ([], [], []),
    }
    for index, position in enumerate(positions):
        truth = body_directions(position, beacons.positions)
        cube = CornerCube.imperfect(math.radians(tilt_sigma_deg), gain_sigma, rng=index % cubes)
        measured = corner_cube_measure(cube, beacons, frequencies, position, power_w=power_w, room=room, rng=generator)
        camera = simulate_bearings(position, beacons, sigma_rad=math.radians(camera_sigma_deg), fov=fov, rng=generator)
        for name, bearings in (("corner cube", measured.bearings), ("camera", camera)):
            errors, seen, angles = results[name]
            seen.append(len(bearings.ids))
            rows = [beacons.ids.index(b) for b in bearings.ids]
            angles.extend(np.degrees(angle_between(bearings.directions, truth[rows])).tolist())
            if len(bearings.ids) >= 2:
                fix = aoa(bearings, beacons)
                if fix.status.has_position:
                    errors.append(fix.position_m - position)
        if progress is not None:
            progress(1)
    stats = []
    for name, (errors, seen, angles) in results.items():
        rms = float(np.sqrt(np.mean(np.square(angles)))) if angles else math.nan
        vectors = np.array(errors).reshape(-1, 3)
        stats.append(ReceiverStats(name, points, len(errors), float(np.mean(seen)), rms, vectors))
    return stats[0], stats[1]
