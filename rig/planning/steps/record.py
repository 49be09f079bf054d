"""``record``: the inputs recorded with the drive at 0 V: a reference source on a sensor (a
handheld accelerometer calibrator), or the background noise of the rig.

    - record: {duration: 5 s, frequency: 159.2 Hz}

``frequency`` is that of the signal expected (the controller's tracker follows it; nothing is
driven). ``rig analyze`` gives each channel's amplitude at that frequency and its noise.
"""

from __future__ import annotations

from rig.files.schema import Frequency, Model, Q
from rig.planning.plan import Segment
from rig.planning.steps.base import StepResult, StepType
from rig.run.programs import Envelope, SineFree


class RecordStep(Model):
    duration: Q("time", unit="s", gt=0, le=3600) = "5 s"
    frequency: Frequency = "100 Hz"


class Record(StepType):
    name = "record"
    model = RecordStep

    def segments(self, step, ctx):
        return [Segment(SineFree(step.frequency, Envelope("hold", 0.0)), "record", step.duration)]

    def predicts_response(self) -> bool:
        return False

    def summary(self, step, lo, hi) -> str:
        return f"{step.duration:g} s at 0 V, reference at {step.frequency:g} Hz"

    def analyze(self, data):
        from analysis.harmonics import fit_harmonics

        res = StepResult(data.index, data.kind, data.summary, data.frequency_hz)
        for seg in data.segments:
            for name, x in (("acceleration", seg.acceleration), ("velocity", seg.velocity)):
                fit = fit_harmonics(x, data.rate, seg.frequency_hz, n_harmonics=1,
                                    first_index=seg.first_index)
                res.results.append({"channel": name, "frequency_hz": seg.frequency_hz,
                                    "amplitude": fit.amplitude,
                                    "residual_rms": fit.residual_rms})
        return res
