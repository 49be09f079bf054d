"""``phase_sweep``: at a fixed level, step the phase target across a range: the frequency
response traced through its folds, the branch that no fixed-frequency test can hold included
(experimental continuation).

    - phase_sweep: {excitation: 10 mN, frequency: 40 Hz,
                    phase: {from: -10 deg, to: -170 deg, points: 17}, record: 1 s}

Segments: loop check, ramp up at ``frequency`` (where the first phase is expected), then for
each phase a settle (until locked and settled, at most ``settle``) and a recorded point.
``rig analyze`` gives the points over the exact frequency response of eq 4.10 at the level
(its branches unstable under a fixed frequency drawn dashed), each point with the exact orbit
at its own level and phase.
"""

from __future__ import annotations

import math

from pydantic import Field

from rig.files.schema import Level, Model, Phase, Q
from rig.planning.steps.phase_plan import (
    LockedStep,
    LockKeys,
    approach,
    ramp_down,
    settle_and_point,
    unheld,
)
from rig.run.programs import Envelope


class PhaseRange(Model):
    from_: Phase = Field(alias="from")
    to: Phase
    points: int = Field(9, ge=2, le=500)

    model_config = Model.model_config | {"populate_by_name": True}


class PhaseSweepStep(LockKeys):
    excitation: Level
    phase: PhaseRange
    record: Q("time", unit="s", gt=0, le=3600) = "1 s"


def phases_of(step) -> list[float]:
    p = step.phase
    return [p.from_ + (p.to - p.from_) * k / (p.points - 1) for k in range(p.points)]


class PhaseSweep(LockedStep):
    name = "phase_sweep"
    model = PhaseSweepStep

    def segments(self, step, ctx):
        a = ctx.acceleration(step.excitation)
        hold = Envelope("hold", a)
        segs = approach(step, ctx, a)
        for k, phi in enumerate(phases_of(step), 1):
            segs += settle_and_point(step, ctx, k, hold, hold, phi, step.settle)
        segs.append(ramp_down(step, ctx, a, phi))
        return segs

    def problems(self, step, ctx):
        return unheld(step, ctx, phases_of(step), ctx.acceleration(step.excitation))

    def summary(self, step, lo, hi) -> str:
        p = step.phase
        return (f"{hi * 1e3:.3g} mN, phase {math.degrees(p.from_):.4g} -> "
                f"{math.degrees(p.to):.4g} deg in {p.points} points")

    def analyze(self, data):
        from rig.planning.steps.phase_points import lock_results

        return lock_results(data, theory="frequency")

    def figure(self, result, data):
        from analysis.phase_figure import points_figure

        return points_figure(result, data, "phase sweep: the frequency response, folds included")
