"""How distorted the control signal is: the base acceleration's harmonics and noise against its
fundamental over one block.

A least-squares fit of a mean and the drive frequency's cosine and sine, their amplitudes
changing linearly along the block (a level being ramped is not distortion), to the block (any
length: no whole number of cycles needed) leaves the residual: every harmonic, the noise and
whatever else the table does. Its rms over the fundamental's rms (amplitude / sqrt 2) is the
distortion, THD+N as a ratio: 0 for a clean sine, 0.1 for a 10% third harmonic. An amplifier
that clips, a table that rattles or a specimen that hammers it raise it; the safety monitor
(rig.control.safety) alarms and then aborts when it stays beyond the rig file's limit.
"""

from __future__ import annotations

import functools
import math

import numpy as np


def distortion(x: np.ndarray, rate_hz: float, frequency_hz: float, first_index: int) -> float:
    """rms(x - its fit by a mean and the ramped fundamental) / rms of the fundamental; NaN for a
    block too short, or without a fundamental. ``first_index`` does not change the result: the
    fit's columns at the block's own phase span the same space as at the run's (a rotation of
    the cosine and the sine), so one projector per block length and frequency serves every
    block (180 us a block with a fit of its own, 10 us with the projector)."""
    n = x.size
    if n < 8 or frequency_hz <= 0:
        return math.nan
    basis, pinv = _projector(n, frequency_hz / rate_hz)
    coef = pinv @ x
    fundamental = math.hypot(coef[1], coef[2]) / math.sqrt(2)  # at the block's middle
    if not fundamental > 0:
        return math.nan
    residual = x - basis @ coef
    return float(math.sqrt(float(residual @ residual) / n) / fundamental)


@functools.lru_cache(maxsize=32)
def _projector(n: int, cycles_per_sample: float) -> tuple[np.ndarray, np.ndarray]:
    """The fit's columns (a mean, the cosine and sine, each of those times a ramp from -1 to 1
    along the block) and their pseudo-inverse."""
    w = 2 * math.pi * cycles_per_sample * np.arange(n)
    ramp = np.linspace(-1.0, 1.0, n)  # the amplitude's change along the block
    c, s = np.cos(w), np.sin(w)
    basis = np.column_stack([np.ones(n), c, s, ramp * c, ramp * s])
    return basis, np.linalg.pinv(basis)
