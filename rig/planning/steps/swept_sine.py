"""``swept_sine``: a closed-loop sine sweep in frequency at a controlled base acceleration, the
resonance search of every sine controller.

    - swept_sine: {from: 5 Hz, to: 80 Hz, rate: 1 oct/min, direction: both,
                   excitation: 0.02 g}
    - swept_sine: {from: 5 Hz, to: 100 Hz, rate: 2 oct/min, sweeps: 2,
                   profile: [{displacement: 0.2 mm}, {acceleration: 0.05 g}]}

``rate`` is logarithmic in octaves per minute (``oct/min``, ``oct/s``) or linear in Hz per
second (``Hz/s``, ``Hz/min``); ``direction`` is ``up`` (from the lower frequency), ``down`` or
``both`` (up, then straight back down), ``sweeps`` times. Instead of one ``excitation``, a
``profile`` gives the level against frequency (:mod:`rig.planning.steps.profile_keys`: pieces
X
frequency, the sweep(s) under closed-loop control (the controller carries its gain correction
along the sweep), ramp down at the last frequency.

``rig analyze`` gives, by tracking filter (:mod:`analysis.swept`; its bandwidth is
``rig analyze --bandwidth``, 1 Hz unless said), the
amplitude and phase of every channel against frequency, the drive-to-acceleration gain, and a
linear mode fitted to the resonance (its natural frequency and loss factor eta), with the
theory's exact frequency response overlaid in the figure.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, model_validator

from analysis.chirp import SweepLaw
from rig.files.schema import MAX_STEP_S, Frequency, Level, Model, Seconds, SweepRate
from rig.planning.plan import Segment
from rig.planning.steps.base import StepType
from rig.planning.steps.dwell import approach
from rig.planning.steps.profile_keys import ProfileEntry, ProfileLevels
from rig.run.programs import Envelope, SineControl

#: Frequencies shown in the table of ``rig analyze``: this many per octave.
TABLE_PER_OCTAVE = 6


class SweptSineStep(ProfileLevels, Model):
    from_: Frequency = Field(alias="from")
    to: Frequency
    rate: SweepRate = "1 oct/min"
    direction: Literal["up", "down", "both"] = "up"
    sweeps: int = Field(1, ge=1, le=1000)
    excitation: Level | None = None
    profile: list[ProfileEntry] | None = Field(None, min_length=1, max_length=64)
    settle: Seconds = "2 s"

    model_config = Model.model_config | {"populate_by_name": True}

    @model_validator(mode="after")
    def _range(self):
        if self.from_ == self.to:
            raise ValueError("from and to must differ")
        self.check_level()
        if sum(w.duration_s for w in self.laws()) > MAX_STEP_S:
            raise ValueError("the sweep lasts longer than a week")
        return self

    def laws(self) -> list[SweepLaw]:
        lo, hi = sorted((self.from_, self.to))
        rate, law = self.rate
        up, down = SweepLaw(law, lo, hi, rate), SweepLaw(law, hi, lo, rate)
        return {"up": [up], "down": [down], "both": [up, down]}[self.direction] * self.sweeps

    def profile_range(self) -> tuple[float, float]:
        return tuple(sorted((self.from_, self.to)))


class SweptSine(StepType):
    name = "swept_sine"
    model = SweptSineStep

    def segments(self, step, ctx):
        laws = step.laws()
        f0 = laws[0].f_start
        profile = step.sine_profile()
        segs = approach(ctx, f0, step.level_at(ctx, f0), step.settle)
        a = ctx.acceleration(step.excitation) if profile is None else step.level_at(ctx, f0)
        many = step.sweeps > 1
        segs += [Segment(SineControl(w.f_start, Envelope("hold", a), sweep=w, profile=profile),
                         f"sweep {w.direction}" + (f" {k + 1}" if many else ""), w.duration_s)
                 for k, w in enumerate(laws)]
        f_end = laws[-1].f_end
        segs.append(ctx.ramp("ramp down", f_end, step.level_at(ctx, f_end), 0.0))
        return segs

    def levels(self, step, ctx):
        if step.profile is None:
            return super().levels(step, ctx)
        return step.forces_at(ctx, self.frequencies(step))

    def frequencies(self, step):
        lo, hi = sorted((step.from_, step.to))
        n = max(2, math.ceil(4 * math.log2(hi / lo)) + 1)
        return tuple(lo * (hi / lo) ** (k / (n - 1)) for k in range(n))

    def summary(self, step, lo, hi) -> str:
        rate, law = step.rate
        shown = f"{rate * 60:g} oct/min" if law == "log" else f"{rate:g} Hz/s"
        times = f" x{step.sweeps}" if step.sweeps > 1 else ""
        span = f"{min(step.from_, step.to):g}-{max(step.from_, step.to):g} Hz {step.direction}"
        if step.profile is not None:
            return f"{span}{times} at {shown}, {step.profile_summary()}"
        return f"{span}{times} at {shown}, {hi * 1e3:.3g} mN"

    def analyze(self, data):
        from rig.planning.steps.swept_analysis import analyze_sweeps

        return analyze_sweeps(data)

    def figure(self, result, data):
        from rig.planning.steps.swept_analysis import sweep_figure

        return sweep_figure(result, data)
