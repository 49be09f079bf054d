"""A drive frequency that a loop sets as the run goes (the phase lock), phase continuous.

The sine controller plays a sweep through two functions of the time since its start, the
frequency and the cycles (the frequency's integral: :class:`analysis.chirp.SweepLaw`). A
:class:`FrequencyPath` has the same two, for a frequency that is not known ahead: it is
constant across each piece, a piece begins where :meth:`FrequencyPath.set` was called (a drive
block's first sample), and the cycles are summed piece by piece, so the synthesised drive's
phase is continuous at every change and does not depend on how the run is cut into blocks.

Only the latest :data:`KEPT_PIECES` pieces are kept: the controller asks for the phase of drive
samples no older than what its trackers' windows and the queue hold (a few seconds); a time
before the oldest piece kept is taken at that piece's frequency.
"""

from __future__ import annotations

from collections import deque

import numpy as np

#: Pieces kept (one a drive block: 1.9 s of blocks of 64 samples at 4266.67 S/s, 7.7 s of 256;
#: the controller looks back by the queue, the latency and a tracker's window, under 0.6 s).
KEPT_PIECES = 128


class FrequencyPath:
    """A frequency set piece by piece from ``f_start`` (Hz) at time 0; ``f_lowest`` is the
    lowest it may reach (the trackers' windows are sized for it)."""

    def __init__(self, f_start: float, f_lowest: float) -> None:
        if not (f_start > 0 and 0 < f_lowest <= f_start):
            raise ValueError(f"a frequency path needs 0 < f_lowest <= f_start, got "
                             f"{f_lowest!r}, {f_start!r}")
        self.f_start = float(f_start)
        self.f_lowest = float(f_lowest)
        # (start time s, cycles at the start, frequency Hz) of each piece kept
        self._pieces: deque = deque([(0.0, 0.0, self.f_start)], maxlen=KEPT_PIECES)
        self._array = None  # the pieces as (3, n) arrays, made on the first query after a set

    @property
    def f_end(self) -> float:
        """The frequency now (of the newest piece)."""
        return self._pieces[-1][2]

    def set(self, t: float, frequency_hz: float) -> None:
        """The frequency is ``frequency_hz`` from ``t`` s on (``t`` not before the newest
        piece's start; a piece set again at the same time is replaced)."""
        if not frequency_hz > 0:
            raise ValueError(f"a drive frequency must be > 0, got {frequency_hz!r}")
        self._array = None
        t0, c0, f0 = self._pieces[-1]
        if t < t0:
            raise ValueError(f"the path's frequency was set at {t0} s already; {t} s is earlier")
        if t == t0:
            self._pieces.pop()
            self._pieces.append((t0, c0, float(frequency_hz)))
        else:
            self._pieces.append((float(t), c0 + f0 * (t - t0), float(frequency_hz)))

    def _arrays(self):
        if self._array is None:
            self._array = np.array(self._pieces).T
        return self._array

    def _piece(self, t):
        starts, cycles, freqs = self._arrays()
        k = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, starts.size - 1)
        return starts[k], cycles[k], freqs[k]

    def frequency(self, t):
        """The frequency (Hz) at ``t`` s from the path's start."""
        t = np.asarray(t, dtype=float)
        if t.ndim == 0:
            for t0, _, f in reversed(self._pieces):
                if t >= t0:
                    return f
            return self._pieces[0][2]
        return self._piece(t)[2]

    def cycles(self, t):
        """Cycles from the path's start to ``t`` s (negative before it)."""
        t = np.asarray(t, dtype=float)
        t0, c0, f = self._piece(t)
        return c0 + f * (t - t0)
