"""``random``: band-limited random vibration, the base acceleration's PSD controlled to a
reference profile (breakpoints in g^2/Hz, slopes in dB/octave), as IEC 60068-2-64 tests are
written::

    - random:
        profile:
          - {frequency: 10 Hz, psd: 0.0005 g^2/Hz}
          - {frequency: 20 Hz, slope: 6 dB/oct}
          - {frequency: 150 Hz, psd: 0.002 g^2/Hz}
          - {frequency: 200 Hz, slope: -12 dB/oct}
        duration: 60 s                      # the test time at full level
        start: {level: -12 dB, step: 3 dB, time: 4 s}
        tolerance: 3 dB                     # alarm lines, +- around the reference
        abort: 6 dB                         # abort lines
        clipping: 3                         # the drive is clipped at 3 sigma

Segments: the start-up at reduced levels (``start.level`` up to 0 dB in ``start.step``
steps, each ``start.time``; not recorded), then the test at 0 dB (recorded). ``rig analyze``
gives the control PSD against the reference with its tolerance bands, each channel's PSD, the
rms values, the share of lines within the alarm lines, and the estimate's resolution and
degrees of freedom (Welch: Hann windows overlapping by half); ``--plot`` draws them.
"""

from __future__ import annotations

import math

from pydantic import Field, model_validator

from drivers.base import STANDARD_GRAVITY
from rig.files.schema import Count, Frequency, Model, Q
from rig.planning.plan import Segment
from rig.planning.steps.base import StepType
from rig.run.programs import RandomProgram

#: What the analysis leaves out at the start of the test segment, s: the last level step's
#: frames still in the controller's average.
SETTLE_S = 2.0


class Breakpoint(Model):
    frequency: Frequency
    psd: Q("acceleration_psd", unit="g^2/Hz", gt=0, le=100 * STANDARD_GRAVITY ** 2) | None = None
    slope: Q("slope", unit="dB/oct", ge=-60, le=60) | None = None

    @model_validator(mode="after")
    def _one(self):
        if (self.psd is None) == (self.slope is None):
            raise ValueError("give the breakpoint's psd or its slope (exactly one)")
        return self


class StartUp(Model):
    level: Q("decibel", ge=-30, le=0) = "-12 dB"
    step: Q("decibel", gt=0, le=12) = "3 dB"
    time: Q("time", unit="s", ge=0.5, le=600) = "4 s"


class RandomStep(Model):
    profile: list[Breakpoint] = Field(min_length=2, max_length=64)
    duration: Q("time", unit="s", gt=0, le=7 * 24 * 3600)
    resolution: Q("frequency", unit="Hz", ge=0.25, le=20) = "2 Hz"
    tolerance: Q("decibel", ge=0.5, le=12) = "3 dB"
    abort: Q("decibel", ge=1, le=20) = "6 dB"
    abort_lines: Q("dimensionless", ge=0, le=1) = 0.1
    rms_tolerance: Q("decibel", ge=0.1, le=6) = "1 dB"
    rms_abort: Q("decibel", ge=0.5, le=12) = "3 dB"
    clipping: Q("dimensionless", ge=2, le=6) = 3
    averages: Count = Field(16, ge=2, le=256)
    start: StartUp = StartUp()
    seed: Count = Field(0, ge=0)

    @model_validator(mode="after")
    def _check(self):
        f = [b.frequency for b in self.profile]
        if any(not b > a for a, b in zip(f, f[1:], strict=False)):
            raise ValueError("the profile's frequencies must increase")
        if self.profile[0].psd is None:
            raise ValueError("the profile's first breakpoint needs a psd (a slope needs a "
                             "level before it)")
        if self.abort <= self.tolerance or self.rms_abort <= self.rms_tolerance:
            raise ValueError("the abort lines must be wider than the alarm lines")
        return self

    def program(self, level_db: float) -> RandomProgram:
        from analysis.psd import Profile

        prof = Profile.from_breakpoints([(b.frequency, b.psd, b.slope) for b in self.profile])
        return RandomProgram(
            prof.frequencies_hz, prof.levels, level_db=level_db, resolution=self.resolution,
            alarm_db=self.tolerance, abort_db=self.abort, abort_fraction=self.abort_lines,
            rms_alarm_db=self.rms_tolerance, rms_abort_db=self.rms_abort,
            clip_sigma=float(self.clipping), averages=self.averages, seed=self.seed)

    def start_levels(self) -> list[float]:
        n = math.ceil(-self.start.level / self.start.step - 1e-9)
        return [-(n - k) * self.start.step for k in range(n)]


class Random(StepType):
    name = "random"
    model = RandomStep

    def segments(self, step, ctx):
        segs = [Segment(step.program(db), f"start {db:+g} dB", step.start.time, record=False)
                for db in step.start_levels()]
        return [*segs, Segment(step.program(0.0), "test", step.duration)]

    def frequencies(self, step):
        return ()

    def levels(self, step, ctx):
        return 0.0, 0.0

    def predicts_response(self) -> bool:
        return False

    def summary(self, step, lo, hi):
        p = step.program(0.0)
        f0, f1 = p.profile.band
        return (f"random {f0:g}-{f1:g} Hz, {p.rms() / STANDARD_GRAVITY:.3g} g rms for "
                f"{step.duration:g} s (start {step.start.level:+g} dB)")

    def analyze(self, data):
        from rig.planning.steps.random_analysis import random_results

        return random_results(data, SETTLE_S)

    def figure(self, result, data):
        from analysis.psd_figure import psd_figure

        return psd_figure(result.extra.get("psd"), title=f"step {result.index + 1}: "
                          f"{result.summary}")
