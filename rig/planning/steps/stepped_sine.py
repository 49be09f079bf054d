"""``stepped_sine``: a dwell at each of a list of frequencies, at one level or on a profile.

    - stepped_sine: {frequencies: [16 Hz, 20 Hz, 26 Hz], excitation: 10 mN, settle: 3 s,
                     record: 5 s}
    - stepped_sine: {frequencies: [5 Hz, 10 Hz, 20 Hz, 40 Hz],
                     profile: [{displacement: 0.2 mm}, {acceleration: 0.05 g}]}

A ``profile`` (:mod:`rig.planning.steps.profile_keys`) gives each frequency its level: pieces at
a constant displacement, velocity or acceleration, the crossovers computed.

Segments per frequency: loop check (the first full length, then 0.5 s), ramp up, settle,
record, ramp down. ``rig analyze`` gives the steady response at each frequency.
"""

from __future__ import annotations

from pydantic import Field, model_validator

from rig.files.schema import Frequency, Level, Model, Q, Seconds
from rig.planning.steps.base import StepType
from rig.planning.steps.dwell import hold_segments
from rig.planning.steps.profile_keys import ProfileEntry, ProfileLevels
from rig.planning.steps.steady import frequency_response_plot, steady_results

#: The loop check at every frequency after the first, s.
LATER_CHECK_S = 0.5


class SteppedSineStep(ProfileLevels, Model):
    frequencies: list[Frequency] = Field(min_length=1, max_length=1000)
    excitation: Level | None = None
    profile: list[ProfileEntry] | None = Field(None, min_length=1, max_length=64)
    settle: Seconds = "3 s"
    record: Q("time", unit="s", gt=0, le=3600) = "5 s"

    @model_validator(mode="after")
    def _level(self):
        self.check_level()
        return self

    def profile_range(self) -> tuple[float, float]:
        lo, hi = min(self.frequencies), max(self.frequencies)
        return lo, (hi if hi > lo else lo * 1.000001)  # one frequency: a piece around it


class SteppedSine(StepType):
    name = "stepped_sine"
    model = SteppedSineStep

    def segments(self, step, ctx):
        segs = []
        for j, f in enumerate(step.frequencies):
            segs += hold_segments(ctx, f, step.level_at(ctx, f), step.settle, step.record,
                                  suffix=f" {f:g} Hz",
                                  check_time=None if j == 0 else LATER_CHECK_S)
        return segs

    def levels(self, step, ctx):
        if step.profile is None:
            return super().levels(step, ctx)
        return step.forces_at(ctx, step.frequencies)

    def summary(self, step, lo, hi) -> str:
        fs = ", ".join(f"{f:g}" for f in step.frequencies)
        if step.profile is None:
            return f"{fs} Hz at {hi * 1e3:.3g} mN"
        return f"{fs} Hz, {step.profile_summary()}"

    def frequencies(self, step):
        return tuple(step.frequencies)

    def analyze(self, data):
        return steady_results(data)

    def figure(self, result, data):
        return frequency_response_plot(result, data)
