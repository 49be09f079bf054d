"""``stepped_sine``: a dwell at each of a list of frequencies, at one level.

    - stepped_sine: {frequencies: [16 Hz, 20 Hz, 26 Hz], excitation: 10 mN, settle: 3 s,
                     record: 5 s}

Segments per frequency: loop check (the first full length, then 0.5 s), ramp up, settle,
record, ramp down. ``rig analyze`` gives the steady response at each frequency.
"""

from __future__ import annotations

from pydantic import Field

from rig.files.schema import Frequency, Level, Model, Q, Seconds
from rig.planning.steps.base import StepType
from rig.planning.steps.dwell import hold_segments
from rig.planning.steps.steady import frequency_response_plot, steady_results

#: The loop check at every frequency after the first, s.
LATER_CHECK_S = 0.5


class SteppedSineStep(Model):
    frequencies: list[Frequency] = Field(min_length=1, max_length=1000)
    excitation: Level
    settle: Seconds = "3 s"
    record: Q("time", unit="s", gt=0, le=3600) = "5 s"


class SteppedSine(StepType):
    name = "stepped_sine"
    model = SteppedSineStep

    def segments(self, step, ctx):
        a = ctx.acceleration(step.excitation)
        segs = []
        for j, f in enumerate(step.frequencies):
            segs += hold_segments(ctx, f, a, step.settle, step.record, suffix=f" {f:g} Hz",
                                  check_time=None if j == 0 else LATER_CHECK_S)
        return segs

    def frequencies(self, step):
        return tuple(step.frequencies)

    def analyze(self, data):
        return steady_results(data)

    def figure(self, result, data):
        return frequency_response_plot(result, data)
