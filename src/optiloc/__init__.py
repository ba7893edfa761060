"""optiloc: optical (visible-light) indoor positioning.

Beacon maps and layouts (:mod:`optiloc.beacons`), angle conventions (:mod:`optiloc.geometry`),
dilution of precision (:mod:`optiloc.dop`, whose main function is ``optiloc.dop.dop``) and room
design (:mod:`optiloc.planning`).
"""

from importlib.metadata import PackageNotFoundError, version

from optiloc.beacons import BeaconMap, load_beacons, save_beacons
from optiloc.dop import Convention, DopResult
from optiloc.errors import FileFormatError, InputError, OptilocError
from optiloc.geometry import FieldOfView, azimuth_polar, direction_from_azimuth_polar

try:
    __version__ = version("optiloc")
except PackageNotFoundError:  # pragma: no cover - running from a source tree without installing
    __version__ = "0+unknown"

__all__ = [
    "BeaconMap",
    "Convention",
    "DopResult",
    "FieldOfView",
    "FileFormatError",
    "InputError",
    "OptilocError",
    "__version__",
    "azimuth_polar",
    "direction_from_azimuth_polar",
    "load_beacons",
    "save_beacons",
]
