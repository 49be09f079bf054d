"""``backbone``: the resonance frequency against the response amplitude (the nonlinear normal
mode's backbone), measured with the phase locked at resonance while the level is stepped.

    - backbone: {excitation: {from: 1 mN, to: 20 mN, points: 10}, frequency: 48 Hz,
                 record: 1 s, stop: 800 mm/s}

``excitation``: a range (``points`` levels, spaced logarithmically) or a list of levels.
Segments: loop check, ramp up at ``frequency``, then for each level a settle (the level ramped,
until locked and settled, at most ``settle``) and a recorded point. ``stop`` (a velocity) ends
the step after the point whose response reaches it. ``rig analyze`` gives frequency against
amplitude, with the exact phase-resonance orbit of eq 4.10 at each level.
"""

from __future__ import annotations

import math

from pydantic import Field, model_validator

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


class LevelRange(Model):
    from_: Level = Field(alias="from")
    to: Level
    points: int = Field(8, ge=2, le=200)

    model_config = Model.model_config | {"populate_by_name": True}


class BackboneStep(LockKeys):
    excitation: LevelRange | list[Level]
    phase: Phase = "-90 deg"
    record: Q("time", unit="s", gt=0, le=3600) = "1 s"
    stop: Q("velocity", unit="mm/s", gt=0) | None = None

    @model_validator(mode="after")
    def _levels(self):
        if isinstance(self.excitation, list) and not 1 <= len(self.excitation) <= 200:
            raise ValueError("a backbone takes 1 to 200 levels")
        return self


def levels_of(step, ctx) -> list[float]:
    """The levels as base accelerations (m/s^2), in order."""
    e = step.excitation
    if isinstance(e, list):
        return [ctx.acceleration(x) for x in e]
    a, b = ctx.acceleration(e.from_), ctx.acceleration(e.to)
    if a <= 0:
        raise ValueError("a backbone's levels must be above 0")
    return [a * (b / a) ** (k / (e.points - 1)) for k in range(e.points)]


class Backbone(LockedStep):
    name = "backbone"
    model = BackboneStep

    def segments(self, step, ctx):
        levels = levels_of(step, ctx)
        segs = approach(step, ctx, levels[0])
        prev = levels[0]
        for k, a in enumerate(levels, 1):
            ramp = ctx.ramp_time(prev, a) if a != prev else 0.0
            env = Envelope("ramp", prev, a, ramp) if ramp > 0 else Envelope("hold", a)
            segs += settle_and_point(step, ctx, k, env, Envelope("hold", a), step.phase,
                                     max(step.settle, ramp), stop_velocity=step.stop or 0.0)
            prev = a
        segs.append(ramp_down(step, ctx, prev, step.phase))
        return segs

    def levels(self, step, ctx):
        m = ctx.motor
        levels = levels_of(step, ctx)
        return m.modal_force(min(levels)), m.modal_force(max(levels))

    def problems(self, step, ctx):
        return [m for a in levels_of(step, ctx) for m in unheld(step, ctx, [step.phase], a)][:1]

    def summary(self, step, lo, hi) -> str:
        n = len(step.excitation) if isinstance(step.excitation, list) else step.excitation.points
        return (f"{lo * 1e3:.3g} -> {hi * 1e3:.3g} mN in {n} levels, phase "
                f"{math.degrees(step.phase):.4g} deg")

    def analyze(self, data):
        from rig.planning.steps.phase_points import lock_results

        return lock_results(data, theory="phase")

    def figure(self, result, data):
        from analysis.phase_figure import points_figure

        return points_figure(result, data, "backbone: resonance frequency against amplitude")
