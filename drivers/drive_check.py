"""The drive check every backend applies before a sample reaches its output.

One compiled pass over the block finds a NaN, an inf or a sample beyond the AO range; numpy's
two reductions and the finiteness test it replaces took about 2 us of every 60 ms block on
the simulated rig, whose whole chain runs thousands of times faster than real time.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from drivers.base import DriveRejectedError

_GOOD, _NOT_FINITE, _BEYOND = range(3)


@njit(cache=True)
def _verdict(arr, lim):
    """_NOT_FINITE if any sample is NaN or inf, else _BEYOND if any is beyond +- lim."""
    beyond = False
    for v in arr:
        if not (v <= lim and v >= -lim):  # a NaN fails both comparisons
            if not np.isfinite(v):
                return _NOT_FINITE
            beyond = True
    return _BEYOND if beyond else _GOOD


def check_drive(drive: np.ndarray, ao_range_v: float) -> np.ndarray:
    """Returns the block as a contiguous float64 copy (the caller may reuse its buffer); raises
    :class:`DriveRejectedError` for a wrong shape, NaN, inf or a sample beyond +- ``ao_range_v``.
    """
    arr = np.array(drive, dtype=np.float64)
    if arr.ndim != 1 or arr.size == 0:
        raise DriveRejectedError(f"drive must be a non-empty 1-D array, got shape {arr.shape}")
    verdict = _verdict(arr, ao_range_v * (1 + 1e-9))
    if verdict == _NOT_FINITE:
        raise DriveRejectedError("drive contains NaN or inf (not written)")
    if verdict == _BEYOND:
        raise DriveRejectedError(f"drive sample beyond the AO range of +-{ao_range_v:g} V "
                                 "(not written)")
    return arr
