"""The resonance search of a swept sine (``SineControl(search=True)``): while the sweep plays,
each block's ratio of the beam's velocity amplitude (relative to its supports) to the base
acceleration's, both at the drive frequency by the tracking DFT over a few drive cycles; the
frequency of the largest is the velocity resonance, where a linear mode's displacement lags the
force by 90 deg. At the sweep's end it is left in ``ctx.shared["resonance_search"]`` for the
phase lock that follows (:mod:`rig.run.programs.phase_lock_player`) and logged as an event.

A sweep at a finite rate finds the peak late by about the mode's decay time times the sweep
rate (0.2 Hz at 1 Hz/s for a decay time of 0.16 s); the phase lock takes it from there. A
largest ratio at an end of the sweep is no peak: the event says so and nothing is left."""

from __future__ import annotations

import math

from rig.control.beam_phasors import BeamPhasors

#: Drive cycles in the estimator's window.
CYCLES = 4
#: ``ctx.shared``'s key for the frequency found (Hz).
KEY = "resonance_search"


class ResonanceSearch:
    def __init__(self, ctx, controller) -> None:
        self.ctx, self.ctl = ctx, controller
        law = controller.sweep_law
        self._phasors = BeamPhasors(ctx.info, CYCLES, min(law.f_start, law.f_end), ctx.rate)
        self._best = (-math.inf, math.nan)  # (ratio, frequency Hz)
        self._seen = []  # (frequency Hz, ratio), every block

    def observe(self, block) -> None:
        ctl = self.ctl
        _, a, v = self._phasors.update(ctl, block)
        if a is None or abs(a) <= 0:
            return
        end = block.index + block.n - 1 - ctl.latency
        f_mid = float(ctl.frequency_at(end - self._phasors.window // 2))  # the window's middle
        ratio = abs(v) / abs(a)
        self._seen.append((f_mid, ratio))
        if ratio > self._best[0]:
            self._best = (ratio, f_mid)

    def finish(self) -> float:
        """The frequency found (Hz), or nan; left in ``ctx.shared`` and logged."""
        ratio, f = self._best
        fs = [x for x, _ in self._seen]
        if not fs:
            self.ctx.event("resonance_search", "no resonance found: the sweep was too short "
                           "to measure")
            return math.nan
        lo, hi = min(fs), max(fs)
        edge = (hi - lo) * 0.02
        if not (lo + edge < f < hi - edge):
            self.ctx.event("resonance_search", f"no resonance between {lo:.4g} and {hi:.4g} "
                           f"Hz: the response is largest at the sweep's end ({f:.4g} Hz)",
                           frequency_hz=f)
            return math.nan
        self.ctx.shared[KEY] = f
        self.ctx.event("resonance_search", f"resonance at {f:.4g} Hz (velocity over base "
                       f"acceleration {ratio * 1e3:.3g} ms, largest of {len(fs)} blocks between "
                       f"{lo:.4g} and {hi:.4g} Hz)", frequency_hz=f)
        return f
