"""The search for the fewest beacons that meet a requirement, and its check by Monte Carlo.

A candidate is a lattice (paper 001's equal-density triangle, square or hexagon cells), its density
``a`` (one beacon per ``a**2``), a rotation and an offset, clipped to the room's polygon and kept out
of its keep-out zones, each beacon on the ceiling above it (its zone's height); the installed
fixtures join every candidate, and lattice points within half a cell side of one are left out. It is
judged on the floor grid at the lowest, middle and highest receiver height: at each floor point the
worst error over the heights (``sigma_p = sigma_a * DOP``, paper 001 eq. (1), or the 95th
percentile of the 3D error; orientation-free for ``pose``: :mod:`optiloc.design.information`),
inside the field of view that every allowed tilt still sees. The requirement is met where that
error is at most the required one and at least ``min_in_view`` beacons are in view; a candidate
meets it when that holds on ``coverage`` of the floor.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from optiloc.beacons import BeaconMap, cell_side_m, lattice_points, ordered_layout
from optiloc.bearings import Bearings
from optiloc.design.identification import IdentificationPlan
from optiloc.design.information import floor_sums, point_errors, position_covariances
from optiloc.design.spec import DesignProblem, inside_polygon
from optiloc.errors import InputError
from optiloc.geometry import EVERYWHERE
from optiloc.planning import min_height_ratio
from optiloc.simulate import perturb_directions

__all__ = [
    "MAX_DESIGN_BEACONS",
    "ROOM_COLUMNS",
    "Design",
    "DesignCheck",
    "DesignResult",
    "check_design",
    "design_room",
    "evaluate_layout",
    "receiver_heights",
    "room_row",
]

FloatArray = NDArray[np.float64]

MAX_DESIGN_BEACONS = 5000
"""Most beacons a candidate may have: the search stops at the density that reaches it."""
_DENSITY_RATIO = 0.98
"""Each density tried is this times the one before (``a`` shrinks by 2 %)."""
_PLACEMENTS_AT = 3
"""Densities, from the first that meets the requirement upward, at which every placement is tried."""
_OFFSETS = ((0.0, 0.0), (0.5, 0.0), (0.0, 0.5), (0.5, 0.5))
"""Offsets of the lattice from the room's centre, in cell sides along x and y."""
_PRUNE_FROM_STEPS = (6, 12)
"""Denser starts of the free placement, in density steps beyond the best lattice (besides that
lattice itself): the greedy pruning is not monotone in its start."""
_ROTATIONS_DEG = {"square": (0.0, 22.5, 45.0), "triangle": (0.0, 15.0, 30.0), "hexagon": (0.0, 15.0, 30.0)}
"""Rotations tried: a square repeats every 90 deg and is mirror-symmetric, the others every 60 deg."""


@dataclass(frozen=True, eq=False)
class Design:
    """One candidate and how it does.

    Attributes
    ----------
    layout : str
    a_m : float
        Density: one beacon per ``a_m**2`` [m].
    spacing_m : float
        The cell's side [m].
    rotation_deg : float
    offset_m : tuple of float
        The lattice's shift from the room's centre [m].
    beacons : BeaconMap
        The installed fixtures (ids ``F001``...) first, then the new beacons.
    coverage : float
        Fraction of the floor where the requirement is met.
    error_at_coverage_m : float
        The error (the requirement's measure) that the required fraction of the floor reaches (its
        quantile; ``inf`` when that fraction includes points without enough beacons in view) [m].
    in_view_share : float
        Fraction of the floor that sees ``min_in_view`` beacons at every height.
    meets : bool
    fixtures : int
        How many of :attr:`beacons` were installed already.
    """

    layout: str
    a_m: float
    spacing_m: float
    rotation_deg: float
    offset_m: tuple[float, float]
    beacons: BeaconMap
    coverage: float
    error_at_coverage_m: float
    in_view_share: float
    meets: bool
    fixtures: int = 0

    @property
    def beacon_count(self) -> int:
        return len(self.beacons)

    @property
    def new_beacons(self) -> int:
        """Beacons to install: all but the fixtures."""
        return len(self.beacons) - self.fixtures

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready summary (the beacons as ``{id, x_m, y_m, z_m}`` entries)."""
        return {
            "layout": self.layout, "a_m": self.a_m, "spacing_m": self.spacing_m, "rotation_deg": self.rotation_deg,
            "offset_m": list(self.offset_m), "beacon_count": self.beacon_count, "new_beacons": self.new_beacons,
            "coverage": self.coverage, "error_at_coverage_m": self.error_at_coverage_m,
            "in_view_share": self.in_view_share,
            "meets_requirement": self.meets,
            "beacons": [{"id": i, "x_m": x, "y_m": y, "z_m": z}
                        for i, (x, y, z) in zip(self.beacons.ids, self.beacons.positions.tolist(), strict=True)],
        }  # fmt: skip


@dataclass(frozen=True, eq=False)
class DesignResult:
    """What :func:`design_room` found.

    Attributes
    ----------
    problem : DesignProblem
    best : Design
        The fewest beacons that meet the requirement; when nothing does, the best achievable (the
        largest coverage, then the smallest error at the required coverage).
    runner_ups : tuple of Design
        The best of every other layout family, in the order of the problem's layouts.
    binding : str
        Empty when the requirement is met; otherwise what stops it (field of view, height, sigma).
    rule_of_thumb : Design or None
        What paper 001's minimum ``h/a`` would install in the best design's family (the largest
        ``a`` at which the highest receiver in a cell's corner still sees the opposite corner), and
        what it reaches; ``None`` if that ``a`` gives fewer beacons than a fix needs.
    candidates : int
        Candidates evaluated.
    identification : IdentificationPlan or None
        The best design's codes (:func:`optiloc.design.identification.identification_plan`), when
        planned.
    """

    problem: DesignProblem
    best: Design
    runner_ups: tuple[Design, ...]
    binding: str
    rule_of_thumb: Design | None
    candidates: int
    identification: IdentificationPlan | None = None

    @property
    def meets(self) -> bool:
        return self.best.meets


def receiver_heights(problem: DesignProblem) -> tuple[float, ...]:
    """The receiver heights a design is judged at [m]: the lowest, the middle and the highest."""
    low, high = problem.heights_m
    return (low,) if high == low else (low, (low + high) / 2.0, high)


ROOM_COLUMNS = ("room", "meets_requirement", "beacon_count", "new_beacons", "layout", "a_m", "rotation_deg",
                "coverage", "error_at_coverage_m", "candidates", "binding")  # fmt: skip
"""The columns of a building's table (:func:`room_row`)."""


def room_row(problem: DesignProblem) -> dict[str, Any]:
    """One room of a building designed (:func:`design_room`), as a row of :data:`ROOM_COLUMNS`; a task
    that Dask can run."""
    result = design_room(problem)
    best = result.best
    return {"room": problem.name, "meets_requirement": best.meets, "beacon_count": best.beacon_count,
            "new_beacons": best.new_beacons, "layout": best.layout, "a_m": best.a_m,
            "rotation_deg": best.rotation_deg, "coverage": best.coverage,
            "error_at_coverage_m": best.error_at_coverage_m, "candidates": result.candidates,
            "binding": result.binding}  # fmt: skip


def floor_receivers(problem: DesignProblem, floor: FloatArray) -> FloatArray:
    """The receiver positions ``(heights * m, 3)`` [m] a design is judged at: every floor point
    ``(m, 2)`` at each of :func:`receiver_heights`, height by height."""
    heights = np.repeat(receiver_heights(problem), len(floor))
    return np.column_stack([np.tile(floor, (len(heights) // max(len(floor), 1), 1)), heights])


def worst_over_heights(
    problem: DesignProblem, errors: FloatArray, n_visible: NDArray[np.int64]
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Per floor point, the worst of ``errors`` over the heights and whether every height sees
    ``min_in_view`` beacons, from values at :func:`floor_receivers`."""
    count = len(receiver_heights(problem))
    return errors.reshape(count, -1).max(axis=0), np.all(n_visible.reshape(count, -1) >= problem.min_in_view, axis=0)


def evaluate_layout(
    problem: DesignProblem, beacons: BeaconMap, floor: FloatArray
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Worst error [m] (the requirement's measure) over the receiver heights at each floor point
    ``(m, 2)`` (``inf`` where a fix is not available), and whether every height sees ``min_in_view``
    beacons (module notes)."""
    sums, n_visible = floor_sums(problem.method, floor_receivers(problem, floor), beacons.positions,
                                 problem.guaranteed_fov, problem.bearing_weights)  # fmt: skip
    errors = point_errors(problem.method, sums, n_visible, problem.min_in_view, problem.sigma_rad, problem.measure)
    return worst_over_heights(problem, errors, n_visible)


def judged(
    problem: DesignProblem, errors: FloatArray, in_view: NDArray[np.bool_]
) -> tuple[float, float, NDArray[np.bool_]]:
    """Coverage, the error reached on the required fraction of the floor [m], and where the
    requirement is met, from :func:`evaluate_layout`'s values."""
    met = (errors <= problem.required_m) & in_view
    # the error of the point that completes the required share: at most the requirement exactly when it is met
    needed = max(math.ceil(problem.coverage * len(errors) - 1e-9), 1)
    reached = float(np.partition(np.where(in_view, errors, np.inf), needed - 1)[needed - 1])
    return float(met.mean()), reached, met


def with_fixtures(problem: DesignProblem, layout: str, points: FloatArray, side_m: float) -> BeaconMap | None:
    """The fixtures (ids ``F001``...) and the new beacons at ``points`` ``(k, 2)`` [m] on the ceiling
    above them, leaving out the points within half ``side_m`` of a fixture; ``None`` when that makes
    fewer beacons than a fix needs."""
    fixtures = problem.fixtures_m
    if len(fixtures) and len(points):
        gaps, _ = cKDTree(fixtures[:, :2]).query(points)
        points = points[gaps >= side_m / 2.0]
    if len(points) + len(fixtures) < problem.min_in_view:
        return None
    maps = [ordered_layout(layout, fixtures[:, :2], fixtures[:, 2], prefix="F")] if len(fixtures) else []
    if len(points):
        maps.append(ordered_layout(layout, points, problem.ceiling_at(points)))
    if len(maps) == 1:
        return maps[0]
    return BeaconMap([name for part in maps for name in part.ids], np.vstack([part.positions for part in maps]))


def _candidate(
    problem: DesignProblem, floor: FloatArray, layout: str, a_m: float, rotation_deg: float, offset: tuple[float, float]
) -> Design | None:
    """One lattice placement judged (module notes); ``None`` when it puts fewer beacons in the room
    than a fix needs."""
    low, high = problem.polygon_m.min(axis=0), problem.polygon_m.max(axis=0)
    side = cell_side_m(layout, a_m)
    shift = (side * offset[0], side * offset[1])
    origin = ((low[0] + high[0]) / 2.0 + shift[0], (low[1] + high[1]) / 2.0 + shift[1])
    points = lattice_points(layout, a_m, (low[0], low[1], high[0], high[1]), origin=origin,
                            rotation_rad=math.radians(rotation_deg))  # fmt: skip
    keep = inside_polygon(points, problem.polygon_m)
    for zone in problem.keep_out_m:
        keep &= ~inside_polygon(points, zone)
    beacons = with_fixtures(problem, layout, points[keep], side)
    if beacons is None:
        return None
    errors, in_view = evaluate_layout(problem, beacons, floor)
    coverage, reached, _ = judged(problem, errors, in_view)
    return Design(layout, a_m, side, rotation_deg, shift, beacons, coverage, reached, float(in_view.mean()),
                  coverage >= problem.coverage, len(problem.fixtures_m))  # fmt: skip


def _fewest(designs: list[Design]) -> Design | None:
    """The meeting design with the fewest beacons (then the smallest error), or ``None``."""
    meeting = [d for d in designs if d.meets]
    return min(meeting, key=lambda d: (d.beacon_count, d.error_at_coverage_m)) if meeting else None


def _best_effort(designs: list[Design]) -> Design:
    """The design closest to the requirement: the largest coverage, then the smallest error."""
    return min(designs, key=lambda d: (-d.coverage, d.error_at_coverage_m, d.beacon_count))


def _densities(problem: DesignProblem) -> FloatArray:
    """The densities ``a`` [m] tried, largest first: from four times the radius of the guaranteed
    view's footprint at the highest receiver (so sparse that a receiver sees one or two beacons:
    when even that meets the requirement, it is the answer) down to :data:`MAX_DESIGN_BEACONS` over
    the room's bounding box; only that one when the room is too large for more."""
    depth = problem.highest_ceiling_m - problem.heights_m[1]
    radius = depth * math.tan(min(problem.guaranteed_fov.max_polar_rad, math.radians(85.0)))
    extent = problem.polygon_m.max(axis=0) - problem.polygon_m.min(axis=0)
    smallest = math.sqrt(float(np.prod(extent)) / MAX_DESIGN_BEACONS)
    largest = max(4.0 * radius, problem.step_m, smallest)
    count = max(int(math.log(smallest / largest) / math.log(_DENSITY_RATIO)) + 1, 1)
    return np.asarray(largest * _DENSITY_RATIO ** np.arange(count))


def design_room(problem: DesignProblem, *, on_progress: Callable[[int, int], None] | None = None) -> DesignResult:
    """The layout with the fewest beacons that meets the requirement (module notes).

    Per layout family, a bisection over the densities (:func:`_densities`) with the lattice centred
    and unrotated finds the sparsest density that meets the requirement; at it and the next
    :data:`_PLACEMENTS_AT` - 1 sparser ones every rotation and offset is tried, since a placement can
    save the beacons along the walls. The fewest beacons of all is the lattice design; with
    ``problem.free`` it, and the same lattice denser by :data:`_PRUNE_FROM_STEPS` steps, are pruned
    (:func:`optiloc.design.prune.prune_design`) and the fewest pruned is the design when it has fewer
    beacons. The best of each other family is a runner-up.

    Parameters
    ----------
    problem : DesignProblem
    on_progress : callable, optional
        Called with ``(families done, families)``.

    Returns
    -------
    DesignResult

    Notes
    -----
    The requirement is paper 001's [1]_ ``sigma_p = sigma_a * DOP`` (eq. (1)) over the floor, with the
    DOP of eq. (4) in the isotropic convention (or its orientation-free form); the rule of thumb is
    the paper's minimum ``h/a`` (section IV), computed by :func:`optiloc.planning.min_height_ratio`.

    References
    ----------
    .. [1] M. H. Bergen, A. Arafa, X. Jin, R. Klukas, and J. F. Holzman, "Characteristics of angular
       precision and dilution of precision for optical wireless positioning," *J. Lightw. Technol.*,
       vol. 33, no. 20, pp. 4253-4260, Oct. 2015 (DOI not verified).
    """
    floor = problem.floor_points()
    densities = _densities(problem)
    evaluated = 0
    per_family: list[Design] = []
    for done, layout in enumerate(problem.layouts):
        found, count = _best_of_family(problem, floor, densities, layout)
        evaluated += count
        if found is not None:
            per_family.append(found)
        if on_progress is not None:
            on_progress(done + 1, len(problem.layouts))
    if not per_family:
        raise InputError(f"{problem.name}: no layout puts {problem.min_in_view} beacons in the room")
    lattice = _fewest(per_family) or _best_effort(per_family)
    best = lattice
    if problem.free and lattice.meets:
        from optiloc.design.prune import prune_design  # it builds on this module's judging

        offset = (lattice.offset_m[0] / lattice.spacing_m, lattice.offset_m[1] / lattice.spacing_m)
        starts = [lattice] + [
            _candidate(
                problem, floor, lattice.layout, lattice.a_m * _DENSITY_RATIO**steps, lattice.rotation_deg, offset
            )
            for steps in _PRUNE_FROM_STEPS
        ]
        pruned = [prune_design(problem, floor, start) for start in starts if start is not None]
        evaluated += len(pruned)
        fewest = _fewest(pruned)
        if fewest is not None and fewest.beacon_count < lattice.beacon_count:
            best = fewest
            per_family.append(fewest)
    runner_ups = tuple(d for d in per_family if d is not best)
    return DesignResult(problem, best, runner_ups, "" if best.meets else _binding(problem, best),
                        _rule_of_thumb(problem, floor, lattice.layout), evaluated)  # fmt: skip


def _best_of_family(
    problem: DesignProblem, floor: FloatArray, densities: FloatArray, layout: str
) -> tuple[Design | None, int]:
    """One family's best design (:func:`design_room`'s search) and the candidates it evaluated."""
    centred: dict[int, Design | None] = {}  # by density index: the lattice centred and unrotated

    def at(index: int) -> Design | None:
        if index not in centred:
            centred[index] = _candidate(problem, floor, layout, float(densities[index]), 0.0, (0.0, 0.0))
        return centred[index]

    # bisection for the sparsest centred density that meets: lo fails (or is the sparsest), hi meets
    lo, hi = 0, len(densities) - 1
    densest, sparsest = at(hi), at(0)
    if sparsest is not None and sparsest.meets:
        hi = 0
    placed: list[Design | None] = []
    if densest is not None and densest.meets:
        while hi - lo > 1:
            middle = (lo + hi) // 2
            found = at(middle)
            lo, hi = (lo, middle) if found is not None and found.meets else (middle, hi)
        placed = [
            _candidate(problem, floor, layout, float(densities[index]), rotation, offset)
            for index in range(hi, max(hi - _PLACEMENTS_AT, -1), -1)
            for rotation in _ROTATIONS_DEG[layout]
            for offset in _OFFSETS
        ]
    tried = [d for d in (*centred.values(), *placed) if d is not None]
    best = (_fewest(tried) or _best_effort(tried)) if tried else None
    return best, len(centred) + len(placed)


def _binding(problem: DesignProblem, best: Design) -> str:
    """What keeps ``best`` from the requirement."""
    share = f"{100 * problem.coverage:g} %"
    if best.in_view_share < problem.coverage:
        return (
            f"field of view and height: even at {best.beacon_count} beacons only {100 * best.in_view_share:.1f} % of "
            f"the floor sees {problem.min_in_view} beacons inside the view that every tilt keeps, below the {share} "
            "required"
        )
    name = "sigma_p" if problem.measure == "sigma_p" else "a 95 % error of"
    return (
        f"angular error: {math.degrees(problem.sigma_rad):g} deg at {problem.ceiling_m - problem.heights_m[1]:g} m "
        f"below the ceiling reaches {name} {100 * best.error_at_coverage_m:.2f} cm at {share} of the floor with "
        f"{best.beacon_count} beacons ({100 * problem.required_m:g} cm asked)"
    )


def _rule_of_thumb(problem: DesignProblem, floor: FloatArray, layout: str) -> Design | None:
    """Paper 001's minimum ``h/a`` turned into a density, as a candidate."""
    ratio = min_height_ratio(layout, problem.guaranteed_fov)
    depth = problem.ceiling_m - problem.heights_m[1]
    densities = _densities(problem)
    a_m = depth / ratio if ratio > 0.0 else float(densities[0])
    if a_m < densities[-1]:  # denser than any design searched: more beacons than it considers
        return None
    return _candidate(problem, floor, layout, a_m, 0.0, (0.0, 0.0))


@dataclass(frozen=True, eq=False)
class DesignCheck:
    """A design checked by Monte Carlo with the real solver.

    Attributes
    ----------
    trials : int
        Receiver positions drawn uniformly over the floor, at heights uniform in the range, level.
    predicted_p95_m, simulated_p95_m : float
        95th percentile of the 3D position error [m]: drawn from each trial's Cramer-Rao bound, and
        the solver's over the same trials (fixes without a consistent position count as infinite).
    ratio : float
        Simulated over predicted.
    consistent_share : float
        Trials whose fix passed the solver's tests.
    predicted_errors_m, simulated_errors_m : ndarray, shape (trials,)
        The errors themselves [m] (``inf``: no consistent fix).
    """

    trials: int
    predicted_p95_m: float
    simulated_p95_m: float
    ratio: float
    consistent_share: float
    predicted_errors_m: FloatArray
    simulated_errors_m: FloatArray

    def as_dict(self) -> dict[str, Any]:
        """The figures, without the errors themselves."""
        return {key: value for key, value in self.__dict__.items() if not key.endswith("errors_m")}


def check_design(problem: DesignProblem, design: Design, trials: int = 1000, seed: int = 0) -> DesignCheck | None:
    """Monte Carlo of ``design`` with the real solver (``aoa`` or ``pose``), against its prediction.

    Bearings to the beacons inside the guaranteed field of view, with the problem's angular error
    (with a camera: the true directions projected to pixels, Gaussian centroid noise of ``sigma_px``
    per axis, and back, each bearing's sigma the camera's at its polar angle); the prediction for
    each trial is one draw from the covariance the design's error model states there
    (:func:`optiloc.design.information.position_covariances`, the Cramer-Rao bound), so that predicted
    and simulated errors are compared as distributions over the same points. At most ``50 trials``
    positions are drawn: where few of them see ``min_in_view`` beacons the check has fewer trials
    (``None`` when it has none).
    """
    from optiloc.camera import angular_sigma
    from optiloc.solve import aoa, pose

    if seed < 0 or trials < 1:
        raise InputError(f"a check needs trials >= 1 and a seed >= 0, got {trials} and {seed}")
    rng = np.random.default_rng(seed)
    low, high = problem.polygon_m.min(axis=0), problem.polygon_m.max(axis=0)
    level = Rotation.identity()
    fov = problem.guaranteed_fov
    predicted: list[float] = []
    simulated: list[float] = []
    consistent = 0
    for _ in range(50 * trials):  # bounded: a design that few points see with enough beacons gives fewer trials
        if len(predicted) == trials:
            break
        xy = rng.uniform(low, high)
        if not inside_polygon(xy[None], problem.polygon_m)[0]:
            continue
        truth = np.array([xy[0], xy[1], rng.uniform(*problem.heights_m)])
        offsets = design.beacons.positions - truth
        directions = offsets / np.linalg.norm(offsets, axis=1, keepdims=True)
        seen = np.flatnonzero(fov.contains(directions))
        if len(seen) < problem.min_in_view:
            continue
        camera = problem.camera
        if camera is not None:  # the centroids, noisy; one that the noise pushes off the sensor is lost
            projected = camera.project(directions[seen])
            seen = seen[projected.visible]
            pixels = projected.pixels[projected.visible] + rng.normal(0.0, problem.sigma_px, (len(seen), 2))
            on_sensor = camera.in_image(pixels)
            seen, pixels = seen[on_sensor], pixels[on_sensor]
            if len(seen) < problem.min_in_view:
                continue
        ids = [design.beacons.ids[k] for k in seen]

        def solve(bearings: Bearings) -> Any:
            if problem.method == "aoa":
                return aoa(bearings, design.beacons, orientation=level)
            return pose(bearings, design.beacons)

        if camera is None:
            sigma: float | FloatArray = problem.sigma_rad
            measured = perturb_directions(directions[seen], problem.sigma_rad, rng)
        else:
            sigma = angular_sigma(camera, np.arccos(directions[seen, 2]), problem.sigma_px).isotropic_rad
            measured = camera.unproject(pixels)
        sums, n_visible = floor_sums(problem.method, truth[None], design.beacons.positions[seen], EVERYWHERE,
                                     problem.bearing_weights)  # fmt: skip
        covariance, usable = position_covariances(problem.method, sums, n_visible, problem.min_in_view)
        exact = solve(Bearings(ids, directions[seen], sigma))
        if not (usable[0] and exact.status.consistent and np.all(np.isfinite(measured))):
            continue  # no bound at this point (a critical geometry): not a trial
        noisy = solve(Bearings(ids, measured, sigma))
        xx, yy, zz, xy, xz, yz = covariance[0]
        bound = problem.sigma_rad**2 * np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
        draw = rng.multivariate_normal(np.zeros(3), bound)
        predicted.append(float(np.linalg.norm(draw)))
        good = noisy.status.consistent
        consistent += good
        simulated.append(float(np.linalg.norm(noisy.position_m - truth)) if good else math.inf)
    if not predicted:
        return None
    p_predicted = float(np.quantile(predicted, 0.95))
    p_simulated = float(np.quantile(simulated, 0.95, method="higher"))
    drawn = len(predicted)
    return DesignCheck(drawn, p_predicted, p_simulated, p_simulated / p_predicted, consistent / drawn,
                       np.array(predicted), np.array(simulated))  # fmt: skip
