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

    def _law_time(self, t: np.ndarray) -> np.ndarray:
        """The law's own time at ``t`` as played: each hold's length taken out of it."""
        return t - sum(np.clip(t - start, 0.0, d) for start, d in self.holds)

    def frequency(self, t):
        return self.law.frequency(self._law_time(np.asarray(t, dtype=float)))

    def cycles(self, t):
        """The law's cycles at its own time, and each hold's, at the frequency it held."""
        t = np.asarray(t, dtype=float)
        held = 0.0
        at = []  # each hold's start in the law's time
        for start, d in self.holds:
            at.append(start - held)
            held += d
        return self.law.cycles(self._law_time(t)) + sum(
            self.law.frequency(s) * np.clip(t - start, 0.0, d)
            for s, (start, d) in zip(at, self.holds, strict=True))
