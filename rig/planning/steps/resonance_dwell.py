"""``resonance_dwell``: lock the phase at the resonance and dwell there, the frequency following
the resonance as the specimen changes (the track-and-dwell of commercial sine controllers).

    - resonance_dwell: {excitation: 5 mN, frequency: 48 Hz, dwell: 30 s}
    - resonance_dwell: {excitation: 5 mN, search: {from: 40 Hz, to: 60 Hz}, dwell: 30 s}

``frequency`` is where the lock starts (default: the rig file's identified mode, else the
specimen model's linear resonance). ``search`` finds it first: a swept sine at the loop check's
level across the range (``rate``, 2 oct/min unless given) whose largest velocity over base
acceleration is the resonance (:mod:`rig.run.programs.resonance_search`); the lock starts there
(at ``frequency`` if the search found no peak inside the range). ``phase`` is the target
(default -90 deg: phase resonance, the displacement in quadrature with the modal force);
``dwell`` a time, or ``cycles`` a count of drive cycles. Segments: loop check, ramp up (or the
search), lock (until locked and settled, at most ``settle``; it ramps the level up after a
search), dwell (recorded), ramp down (locked). ``rig analyze`` gives the frequency and phase
against time and the response.
"""

from __future__ import annotations

from pydantic import Field

from analysis.chirp import SweepLaw
from rig.files.schema import Level, Phase, Q, SweepRate
from rig.planning.plan import Segment
from rig.planning.steps.phase_plan import (
    FrequencyRange,
    LockedStep,
    LockKeys,
    approach,
    lock_segment,
    ramp_down,
    start_frequency,
    unheld,
)
from rig.run.programs import Envelope


class Search(FrequencyRange):
    rate: SweepRate = "2 oct/min"


class ResonanceDwellStep(LockKeys):
    excitation: Level
    search: Search | None = None
    phase: Phase = "-90 deg"
    dwell: Q("time", unit="s", gt=0, le=7 * 24 * 3600) | None = None
    cycles: int | None = Field(None, ge=1, le=10_000_000)


class ResonanceDwell(LockedStep):
    name = "resonance_dwell"
    model = ResonanceDwellStep

    def _dwell_s(self, step, ctx) -> float:
        if step.dwell is not None:
            return step.dwell
        if step.cycles is not None:
            return step.cycles / start_frequency(step, ctx)
        return 30.0

    def segments(self, step, ctx):
        from rig.run.programs import SineControl

        a = ctx.acceleration(step.excitation)
        hold = Envelope("hold", a)
        if step.search is None:
            first = [*approach(step, ctx, a), lock_segment(
                step, ctx, "lock", hold, step.phase, step.settle, until="settled",
                record=False, judged=False)]
        else:
            rate, law = step.search.rate
            sweep = SweepLaw(law, step.search.from_, step.search.to, rate)
            low = min(ctx.check_level, a)
            ramp = ctx.ramp_time(low, a)
            first = [ctx.check(sweep.f_start, low, ctx.check_time),
                     Segment(SineControl(sweep.f_start, Envelope("hold", low), sweep=sweep,
                                         search=True), "search", sweep.duration_s,
                             record=False),
                     lock_segment(step, ctx, "lock", Envelope("ramp", low, a, ramp),
                                  step.phase, max(step.settle, ramp), until="settled",
                                  record=False, judged=False, start=sweep.f_end,
                                  from_search=True)]
        return [*first,
                lock_segment(step, ctx, "dwell", hold, step.phase, self._dwell_s(step, ctx)),
                ramp_down(step, ctx, a, step.phase)]

    def problems(self, step, ctx):
        return unheld(step, ctx, [step.phase], ctx.acceleration(step.excitation))

    def summary(self, step, lo, hi) -> str:
        return f"{hi * 1e3:.3g} mN, phase {_deg(step.phase)} deg, frequency free"

    def analyze(self, data):
        from rig.planning.steps.phase_points import lock_results

        return lock_results(data, series=True)

    def figure(self, result, data):
        from analysis.phase_figure import track_figure

        return track_figure(result, data)


def _deg(rad: float) -> str:
    import math

    return f"{math.degrees(rad):.4g}"
