"""The steady analysis of a record read a piece at a time, so a long dwell (a soak of an hour)
is never held whole.

What :func:`analysis.steady.steady_response` and the fits beside it make of a whole record,
made of pieces of :data:`PIECE_S` seconds in two passes over the record:

1. the base accelerometer's fits: its harmonics for the base motion (a lab-frame vibrometer's
   reading less the base's is the beam's motion relative to its supports), its amplitude
   (the excitation) and its fundamental (the phase reference); and each further channel's
   fundamental;
2. the relative velocity and displacement, piece by piece from those harmonics, and their
   fits; the velocity low-passed by the 100 Hz zero-phase filter over the piece and
   :data:`analysis.sweep.PIECE_MARGIN_S` on either side (the filter's slowest pole decays as
   exp(-163 t), so a piece's inside is the whole record's filtered to far below the last
   bit), and its fits over the whole record and over each half.

Each fit is :class:`analysis.harmonic_sums.HarmonicSums`: the whole record's least squares
from the pieces' sums. The last :data:`KEEP_S` seconds of the relative motion are kept for the
figures. ``tests/rig/test_steady_pieces.py`` holds a dwell analysed this way against the same
dwell analysed whole (1e-9), and its memory under a part of the samples' size.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from analysis.harmonic_sums import HarmonicSums
from analysis.steady import (
    N_HARMONICS,
    SteadyResponse,
    _lowpassed,
    base_phasors,
    coupled_out,
    motion_of,
    steady_verdict,
)
from analysis.sweep import PIECE_MARGIN_S

#: Seconds of the record read at a time.
PIECE_S = 16.0
#: The last seconds of the relative motion kept for the figures.
KEEP_S = 10.0


@dataclass
class SteadyOfPieces:
    """A steady record's analysis: the response, the base acceleration's fundamental amplitude
    (m/s^2, the AC coupling taken out), the fundamental phasors of the relative velocity, of
    the base acceleration (as measured) and of each further channel, and the last
    :data:`KEEP_S` seconds of ``t`` (s), velocity and displacement (relative)."""

    response: SteadyResponse
    base_amplitude: float
    velocity_phasor: complex
    acceleration_phasor: complex
    further: dict[str, complex]
    tail: dict[str, np.ndarray]


def steady_of_pieces(read: Callable[[int, int], dict], columns: int, rate: float,
                     frequency_hz: float, *, frame: str, first_index: int,
                     ac_coupling_hz: float | None, displacement_reference: float = 0.0,
                     further: tuple[str, ...] = (), piece_s: float | None = None
                     ) -> SteadyOfPieces:
    """``read(c0, c1)``: the record's columns [c0, c1) as ``t``, ``acceleration``,
    ``velocity``, ``displacement`` and ``channels`` (by name)."""
    if frame not in ("lab", "table"):
        raise ValueError(f"frame must be 'lab' or 'table', got {frame!r}")
    step = max(64, int((piece_s or PIECE_S) * rate))
    spans = [(a, min(a + step, columns)) for a in range(0, columns, step)]
    # pass 1: the accelerometer's 15 harmonics (whose leading 3 and 1 are the excitation's and
    # the phase reference's fits) and each further channel's, one design for all of them
    inputs = HarmonicSums(rate, frequency_hz, N_HARMONICS, 1 + len(further))
    for a, b in spans:
        p = read(a, b)
        inputs.add(np.vstack([p["acceleration"], *(p["channels"][n] for n in further)]),
                   first_index + a)
    base = base_phasors(inputs.fit(), ac_coupling_hz) if frame == "lab" else None
    # pass 2: the relative velocity, displacement and low-passed velocity (one design), and
    # the low-passed velocity's first half (its second half is the whole less the first)
    motion = HarmonicSums(rate, frequency_hz, N_HARMONICS, 3)
    first_half = HarmonicSums(rate, frequency_hz, N_HARMONICS)
    margin, half = int(round(PIECE_MARGIN_S * rate)), columns // 2
    tail_from = max(0, columns - int(round(KEEP_S * rate)))  # read at the call, as PIECE_S
    tail: dict[str, list] = {"t": [], "velocity": [], "displacement": []}
    for a, b in spans:
        lo, hi = max(a - margin, 0), min(b + margin, columns)
        p = read(lo, hi)
        v, d = p["velocity"], p["displacement"]
        if base is not None:
            bv, bd = motion_of(base, (first_index + np.arange(lo, hi)) / rate, frequency_hz)
            v, d = v - bv, d - bd
        filtered = _lowpassed(v, rate)
        inner = slice(a - lo, b - lo)
        motion.add(np.vstack([v[inner], d[inner], filtered[inner]]), first_index + a)
        if a < half:
            first_half.add(filtered[a - lo:min(b, half) - lo], first_index + a)
        if b > tail_from:
            keep = slice(max(a, tail_from) - lo, b - lo)
            for key, x in (("t", p["t"]), ("velocity", v), ("displacement", d)):
                tail[key].append(np.array(x[keep]))
    second_half = motion.signal(2).minus(first_half)
    response = steady_verdict(motion.fit(0), motion.fit(1), motion.fit(2),
                              (first_half.fit().amplitude, second_half.fit().amplitude),
                              displacement_reference=displacement_reference)
    return SteadyOfPieces(
        response=response,
        base_amplitude=coupled_out(inputs.fit(0, 3).amplitude, frequency_hz, ac_coupling_hz),
        velocity_phasor=complex(motion.fit(0, 1).phasors[0]),
        acceleration_phasor=complex(inputs.fit(0, 1).phasors[0]),
        further={name: complex(inputs.fit(1 + i, 1).phasors[0])
                 for i, name in enumerate(further)},
        tail={key: np.concatenate(parts) if parts else np.empty(0)
              for key, parts in tail.items()})
