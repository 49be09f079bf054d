"""Phase-continuous sine synthesis from the integer sample counter.

The phase of sample ``k`` is ``2 pi frac(f k / rate) + phase0``: computed from the counter, never
accumulated, so it neither drifts nor depends on how the run is cut into blocks. The amplitude
moves linearly from its value at the end of the previous block to its new value across the
block, so a controller's correction never steps the drive.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _fill(out, start, rate, frequency_hz, phase0, amp_from, amp_to):
    n = out.shape[0]
    step = (amp_to - amp_from) / n
    ratio = frequency_hz / rate
    for k in range(n):
        cycles = (start + k) * ratio
        cycles -= math.floor(cycles)
        out[k] = (amp_from + step * (k + 1)) * math.cos(2.0 * math.pi * cycles + phase0)


def sine(
    start: int,
    n: int,
    rate: float,
    frequency_hz: float,
    amplitude_from: float,
    amplitude_to: float | None = None,
    phase0: float = 0.0,
) -> np.ndarray:
    """Samples ``start .. start+n`` of ``A(k) cos(2 pi f k / rate + phase0)``.

    ``A`` goes linearly from ``amplitude_from`` (the value just before ``start``) to
    ``amplitude_to`` (reached at the last sample); a constant amplitude if ``amplitude_to`` is
    None.
    """
    out = np.empty(n)
    amp_to = amplitude_from if amplitude_to is None else amplitude_to
    _fill(out, int(start), float(rate), float(frequency_hz), float(phase0),
          float(amplitude_from), float(amp_to))
    return out

