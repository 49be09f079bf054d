"""A sweep as it was played with the operator's holds in it: the law stands still at the
frequency it had reached for each hold, phase continuous, and goes on from there (what the
controller does: ``rig.control.sine.SineController.hold_sweep``). It answers as its law does
(``frequency``, ``cycles``, ``duration_s``, ``direction``), in seconds of the segment as played.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from analysis.chirp import SweepLaw


@dataclass(frozen=True)
class HeldSweep:
    law: SweepLaw
    holds: tuple[tuple[float, float], ...]  # (start s as played, length s), in order

    @property
    def direction(self) -> str:
        return self.law.direction

    @property
    def duration_s(self) -> float:
        return self.law.duration_s + sum(d for _, d in self.holds)

    def _law_time(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(the law's own time at ``t`` as played, the time held so far within a hold)."""
        tl, inside = t.copy(), np.zeros_like(t)
        for start, d in self.holds:
            after = t >= start + d
            during = (t >= start) & ~after
            inside = np.where(during, t - start, inside)
            tl = np.where(after, tl - d, np.where(during, tl - (t - start), tl))
        return tl, inside

    def frequency(self, t):
        tl, _ = self._law_time(np.asarray(t, dtype=float))
        return self.law.frequency(tl)

    def cycles(self, t):
        t = np.asarray(t, dtype=float)
        tl, inside = self._law_time(t)
        c = self.law.cycles(tl) + self.law.frequency(tl) * inside
        for start, d in self.holds:  # each hold passed adds its cycles at its frequency
            c = c + np.where(t >= start + d, self.law.frequency(self._law_time(
                np.array([start]))[0][0]) * d, 0.0)
        return c
