"""Position solvers: ``Bearings`` in, ``Fix`` out.

``METHODS`` maps each method's name to its function; every function takes ``(bearings, beacons,
**options)`` and returns a :class:`Fix`, and has a batch form over a leading axis of epochs.
"""

from optiloc.solve.aoa import aoa, aoa_batch, aoa_gauss_newton, aoa_gauss_newton_batch
from optiloc.solve.fix import Fix, FixBatch, FixStatus

__all__ = [
    "Fix",
    "FixBatch",
    "FixStatus",
    "aoa",
    "aoa_batch",
    "aoa_gauss_newton",
    "aoa_gauss_newton_batch",
]
