"""The beacon map: which beacons exist and where they are."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optiloc._validate import LARGEST_COORDINATE_M, float_array
from optiloc.errors import InputError

__all__ = ["LARGEST_COORDINATE_M", "MAX_BEACONS", "BeaconMap", "MapEntryError", "check_map_entries"]


MAX_BEACONS = 1_000_000
"""Most beacons a map holds (a map of 10^6 takes 24 MB; generated layouts stop there too)."""


class MapEntryError(InputError):
    """A problem with one entry of a beacon map (``index``), before the map exists.

    File readers turn ``index`` into a line number or a field path.
    """

    def __init__(self, index: int | None, field_name: str, message: str) -> None:
        self.index = index
        self.field_name = field_name
        self.message = message
        where = "the map" if index is None else f"beacon {index}"
        suffix = f".{field_name}" if field_name else ""
        super().__init__(f"beacon map: {where}{suffix}: {message}")


def check_map_entries(ids: Sequence[str], positions: NDArray[np.float64]) -> None:
    """Raise :class:`MapEntryError` for the first thing wrong with a map's ids and positions.

    Checks: at least one beacon and at most :data:`MAX_BEACONS`, ids are non-empty strings without
    duplicates, positions have shape ``(n, 3)``, are finite and within :data:`LARGEST_COORDINATE_M` of
    the origin, and no two beacons share a position.
    """
    if len(ids) == 0:
        raise MapEntryError(None, "", "the map is empty; at least one beacon is expected")
    if len(ids) > MAX_BEACONS:
        raise MapEntryError(None, "", f"{len(ids)} beacons; a map holds at most {MAX_BEACONS:.0e}")
    if positions.shape != (len(ids), 3):
        raise MapEntryError(None, "positions", f"expected shape ({len(ids)}, 3), got {positions.shape}")
    first_seen: dict[str, int] = {}
    for index, beacon_id in enumerate(ids):
        if not isinstance(beacon_id, str) or not beacon_id.strip():
            raise MapEntryError(index, "id", f"expected a non-empty string, got {beacon_id!r}")
        if beacon_id in first_seen:
            raise MapEntryError(
                index,
                "id",
                f"duplicate id {beacon_id!r} (first used by beacon {first_seen[beacon_id]})",
            )
        first_seen[beacon_id] = index
    finite = np.isfinite(positions)
    if not finite.all():
        index = int(np.flatnonzero(~finite.all(axis=1))[0])
        axis = "xyz"[int(np.flatnonzero(~finite[index])[0])]
        raise MapEntryError(index, f"{axis}_m", f"expected a finite coordinate [m], got {positions[index]}")
    beyond = np.abs(positions) > LARGEST_COORDINATE_M
    if beyond.any():
        index = int(np.flatnonzero(beyond.any(axis=1))[0])
        axis = "xyz"[int(np.flatnonzero(beyond[index])[0])]
        raise MapEntryError(
            index,
            f"{axis}_m",
            f"{positions[index, 'xyz'.index(axis)]:g} m is beyond the +-{LARGEST_COORDINATE_M:g} m limit",
        )
    _, first, counts = np.unique(positions, axis=0, return_index=True, return_counts=True)
    if np.any(counts > 1):
        shared = positions[first[np.argmax(counts > 1)]]
        index = int(np.flatnonzero(np.all(positions == shared, axis=1))[1])
        raise MapEntryError(index, "", f"at the same position as another beacon ({shared.tolist()} m)")


@dataclass(frozen=True, init=False, eq=False, repr=False)
class BeaconMap:
    """Beacon ids, their positions and, optionally, their identifier codes.

    Parameters
    ----------
    ids : sequence of str
        Unique beacon ids.
    positions : array_like, shape (n, 3)
        Beacon positions in the global frame [m].
    codes : mapping, optional
        Identifier code per beacon id (a mapping each; its fields belong to the identification
        module). Beacons without a code are simply absent.

    Raises
    ------
    InputError
        Empty map, duplicate or empty ids, wrong shape, non-finite coordinates, codes for unknown ids.
    """

    ids: tuple[str, ...]
    positions: NDArray[np.float64]
    codes: Mapping[str, Mapping[str, Any]]
    row_of: Mapping[str, int]
    """The row of each id in :attr:`positions` (read-only)."""

    def __init__(
        self,
        ids: Iterable[str],
        positions: ArrayLike,
        codes: Mapping[str, Mapping[str, Any]] | None = None,
    ) -> None:
        id_tuple = tuple(ids)
        array = float_array(positions, "beacon map: positions").copy()
        check_map_entries(id_tuple, array)
        code_map = {str(k): dict(v) for k, v in (codes or {}).items()}
        unknown = sorted(set(code_map) - set(id_tuple))
        if unknown:
            raise MapEntryError(None, "codes", f"codes given for ids not in the map: {', '.join(unknown)}")
        array.setflags(write=False)  # frozen means frozen: the positions cannot be edited in place either
        object.__setattr__(self, "ids", id_tuple)
        object.__setattr__(self, "positions", array)
        object.__setattr__(self, "codes", code_map)
        object.__setattr__(self, "row_of", MappingProxyType({beacon_id: row for row, beacon_id in enumerate(id_tuple)}))

    def __len__(self) -> int:
        return len(self.ids)

    def __reduce__(self) -> tuple[type[BeaconMap], tuple[Any, ...]]:
        # rebuilt from what defines it (its read-only lookup cannot be pickled): to worker processes too
        return BeaconMap, (self.ids, np.array(self.positions), dict(self.codes))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, BeaconMap):
            return NotImplemented
        return (
            self.ids == other.ids
            and np.array_equal(self.positions, other.positions)
            and dict(self.codes) == dict(other.codes)
        )

    __hash__ = None  # type: ignore[assignment]  # equality compares arrays: no hash consistent with it

    def __repr__(self) -> str:
        return f"BeaconMap({len(self)} beacons: {', '.join(self.ids[:6])}{', ...' if len(self) > 6 else ''})"

    def indices(self, ids: Iterable[str]) -> NDArray[np.intp]:
        """Row indices of ``ids`` in :attr:`positions`.

        Raises
        ------
        InputError
            Naming every id that is not in the map.
        """
        lookup = self.row_of
        wanted = list(ids)
        # dict.fromkeys: each missing id named once, in the order asked
        missing = list(dict.fromkeys(beacon_id for beacon_id in wanted if beacon_id not in lookup))
        if missing:
            raise InputError(f"beacon ids not in the map: {', '.join(map(str, missing))}")
        return np.array([lookup[beacon_id] for beacon_id in wanted], dtype=np.intp)

    def positions_of(self, ids: Iterable[str]) -> NDArray[np.float64]:
        """Positions ``(k, 3)`` [m] of the given ids, in their order."""
        return np.asarray(self.positions[self.indices(ids)])

    def subset(self, ids: Iterable[str]) -> BeaconMap:
        """A new map with only the given ids (in their order), codes kept."""
        wanted = list(ids)
        return BeaconMap(
            wanted,
            self.positions_of(wanted),
            {beacon_id: self.codes[beacon_id] for beacon_id in wanted if beacon_id in self.codes},
        )
