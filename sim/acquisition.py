"""One compiled call per block: plant, sensors, ADC and the AI latency line.

Keeping the whole per-sample path inside numba leaves the backend's Python with a few
microseconds of bookkeeping per block, which is what makes 1000x real time possible.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from sim.plant import advance
from sim.sensors import sense


@njit(cache=True)
def acquire(state, drive, pp, substeps, phys, sp, sst, noise, faults, ring, ring_flags, ring_pos,
            out, flags, block_flags):
    """Advance the rig over ``len(drive)`` samples and fill ``out`` with the delayed readings.

    Parameters
    ----------
    state, drive, pp, substeps : as ``sim.plant.advance``
    phys : (6, >= n) scratch for the plant states (sim.plant.OUT_ROWS)
    sp, sst, noise, faults : as ``sim.sensors.sense``
    ring, ring_flags : (3, d) float64 / uint8, the latency line (d = latency in samples)
    ring_pos : (1,) int64, its read/write position
    out, flags : (3, n) readings and per-sample flags delivered by this call
    block_flags : (3,) uint8, set to the OR of ``flags`` over the block
    """
    n = drive.shape[0]
    ph = phys[:, :n]
    advance(state, drive, pp, substeps, ph)
    sense(ph, noise, sp, sst, faults, out, flags)
    d = ring.shape[1]
    if d > 0:
        pos = ring_pos[0]
        for k in range(n):
            for c in range(3):
                v = ring[c, pos]
                f = ring_flags[c, pos]
                ring[c, pos] = out[c, k]
                ring_flags[c, pos] = flags[c, k]
                out[c, k] = v
                flags[c, k] = f
            pos += 1
            if pos == d:
                pos = 0
        ring_pos[0] = pos
    for c in range(3):
        acc = np.uint8(0)
        for k in range(n):
            acc |= flags[c, k]
        block_flags[c] = acc
