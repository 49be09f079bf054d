"""``loop_check``: open loop at a low level on the prior gain; the measured drive-to-
acceleration gain must be plausible (the run aborts otherwise).

    - loop_check: {frequency: 16 Hz, level: 0.02 g, duration: 2 s}

(Every other driven step starts with a loop check of its own.)
"""

from __future__ import annotations

from rig.files.schema import Frequency, Level, Model, Q
from rig.planning.steps.base import StepType


class LoopCheckStep(Model):
    frequency: Frequency
    level: Level = "0.02 g"
    duration: Q("time", unit="s", ge=0.25, le=60) = "2 s"


class LoopCheck(StepType):
    name = "loop_check"
    model = LoopCheckStep

    def segments(self, step, ctx):
        return [ctx.check(step.frequency, ctx.acceleration(step.level), step.duration)]

    def levels(self, step, ctx):
        f = ctx.motor.modal_force(ctx.acceleration(step.level))
        return f, f

    def predicts_response(self) -> bool:
        return False
