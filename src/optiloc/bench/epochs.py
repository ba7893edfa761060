"""Realistic distributions of epochs for the benchmarks: what a receiver under a ceiling sees.

A benchmark timed on one hand-picked epoch says little about what users run. Each distribution here
draws receiver poses over a room (position, yaw free, a tilt up to a limit), keeps the beacons inside
a camera's field of view, adds isotropic angular noise, and optionally replaces one bearing of a
share of the epochs by a reflection ghost: the bearing of a point 0.5-1 m from its beacon.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from optiloc.beacons import BeaconMap, grid_layout
from optiloc.bearings import Bearings
from optiloc.geometry import FieldOfView
from optiloc.simulate import body_directions, perturb_directions, reflection_points, tilted_orientations

__all__ = ["DISTRIBUTIONS", "EpochSet", "Room", "draw_epochs"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Room:
    """Where receivers are drawn and what they see.

    Attributes
    ----------
    beacons : BeaconMap
    low_m, high_m : tuple of float
        Box the receiver positions are drawn uniformly from [m].
    max_tilt_deg : float
        Largest tilt of the optical axis from the vertical [deg] (uniform over the spherical cap).
    fov_deg : float
        Full angle of the field of view [deg].
    sigma_deg : float
        Angular noise per tangent component [deg].
    in_view : tuple of int
        Epochs with fewer or more beacons in view than this range are drawn again.
    """

    beacons: BeaconMap
    low_m: tuple[float, float, float]
    high_m: tuple[float, float, float]
    max_tilt_deg: float
    fov_deg: float = 120.0
    sigma_deg: float = 1.0
    in_view: tuple[int, int] = (4, 10_000)


DISTRIBUTIONS: dict[str, Room] = {
    # a 6 x 4 m room under a 24-beacon square ceiling grid at 2.8 m: a median of about 19 in view
    "room": Room(grid_layout(6, 4, 1.0, 2.8, center=(3.0, 2.0)), (0.0, 0.0, 0.0), (6.0, 4.0, 1.2), 30.0),
    # paper 000's cell: nine beacons 0.5 m apart at 1.25 m over its 1 m^3 working volume
    "cell": Room(grid_layout(3, 3, 0.5, 1.25, center=(0.5, 0.5)), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0), 10.0),
    # a sparse ceiling: beacons 2 m apart at 3 m over a 10 x 10 m floor, 4 to 6 in view
    "sparse": Room(
        grid_layout(6, 6, 2.0, 3.0, center=(5.0, 5.0)), (1.0, 1.0, 0.0), (9.0, 9.0, 1.2), 15.0, 100.0, 1.0, (4, 6)
    ),
}
"""The benchmarks' rooms by name."""


@dataclass(frozen=True)
class EpochSet:
    """Epochs drawn from one room: bearings and the truth behind them.

    ``ghost[t]`` holds the rows (in ``bearings[t]``) of the bearings replaced by reflections, ``(T, g)``;
    -1 in the epochs without.
    """

    name: str
    room: Room
    bearings: tuple[Bearings, ...]
    positions_m: FloatArray
    orientations: Rotation
    ghost: NDArray[np.int64]

    def __len__(self) -> int:
        return len(self.bearings)

    @property
    def haunted(self) -> NDArray[np.bool_]:
        """Epochs with ghosts."""
        return np.asarray((self.ghost >= 0).any(axis=1))

    @property
    def in_view(self) -> NDArray[np.int64]:
        """Bearings per epoch."""
        return np.array([len(b.ids) for b in self.bearings], dtype=np.int64)

    def rows(self, epoch: int) -> NDArray[np.intp]:
        """Rows in the room's beacon map of the bearings of ``epoch``."""
        return self.room.beacons.indices(self.bearings[epoch].ids)

    def padded(self) -> tuple[FloatArray, FloatArray]:
        """Every epoch over the whole map, for the batch solvers: bearings ``(T, n, 3)`` (``+z`` for a
        beacon out of view) and sigma ``(T, n)`` [rad] (``inf`` out of view: left out)."""
        count, n = len(self), len(self.room.beacons)
        directions = np.zeros((count, n, 3))
        directions[..., 2] = 1.0
        sigma = np.full((count, n), np.inf)
        for t, epoch in enumerate(self.bearings):
            rows = self.rows(t)
            directions[t, rows] = epoch.directions
            sigma[t, rows] = epoch.sigma_rad
        return directions, sigma


def draw_epochs(name: str, count: int, *, blunder_share: float = 0.0, ghosts: int = 1, seed: int = 0) -> EpochSet:
    """``count`` epochs of the room ``name`` (:data:`DISTRIBUTIONS`), a share of them with ``ghosts``
    reflections each.

    A ghost replaces a random bearing by the direction to a point 0.5-1 m from its beacon, in a
    random horizontal direction (a reflection in a glossy ceiling or fitting), with its stated sigma.
    """
    room = DISTRIBUTIONS[name]
    rng = np.random.default_rng(seed)
    fov = FieldOfView.from_degrees(room.fov_deg)
    sigma = math.radians(room.sigma_deg)
    bearings: list[Bearings] = []
    positions: list[FloatArray] = []
    rotations: list[Rotation] = []
    replaced: list[NDArray[np.int64]] = []
    low, high = np.array(room.low_m), np.array(room.high_m)
    while len(bearings) < count:
        # draw in blocks, keep the epochs with a count in view in range
        block = 4 * (count - len(bearings)) + 16
        points = rng.uniform(low, high, (block, 3))
        turns = tilted_orientations(block, math.radians(room.max_tilt_deg), rng)
        exact = body_directions(points, room.beacons.positions, turns)
        seen = fov.contains(exact)
        for t in np.flatnonzero((seen.sum(axis=1) >= room.in_view[0]) & (seen.sum(axis=1) <= room.in_view[1])):
            if len(bearings) == count:
                break
            rows = np.flatnonzero(seen[t])
            directions = perturb_directions(exact[t, rows], sigma, rng)
            haunted = np.full(ghosts, -1, dtype=np.int64)
            if rng.uniform() < blunder_share:
                haunted = np.sort(rng.choice(len(rows), ghosts, replace=False)).astype(np.int64)
                for ghost in haunted:
                    mirror = reflection_points(room.beacons.positions[rows[ghost]][None], rng)[0]
                    directions[ghost] = perturb_directions(body_directions(points[t], mirror, turns[t]), sigma, rng)
            bearings.append(Bearings([room.beacons.ids[k] for k in rows], directions, sigma, float(len(bearings))))
            positions.append(points[t])
            rotations.append(turns[t])
            replaced.append(haunted)
    return EpochSet(
        name, room, tuple(bearings), np.array(positions), Rotation.concatenate(rotations), np.array(replaced)
    )
