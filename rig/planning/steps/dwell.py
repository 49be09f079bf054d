"""``dwell``: hold one frequency and level, settle, record; the steady state is analysed.

    - dwell: {frequency: 26 Hz, excitation: 30.4 mN, settle: 5 s, record: 10 s}

Segments: loop check, ramp up, settle, record, ramp down. ``rig analyze`` gives the steady
response of the recorded stretch (fundamental and half peak-to-peak velocity, offset,
harmonics) and plots its last half second with the phase portrait.
"""

from __future__ import annotations

from rig.files.schema import Frequency, Level, Model, Q, Seconds
from rig.planning.plan import Segment
from rig.planning.steps.base import StepType
from rig.planning.steps.steady import dwell_plot, steady_results
from rig.run.programs import Envelope, SineControl


class DwellStep(Model):
    frequency: Frequency
    excitation: Level
    settle: Seconds = "5 s"
    record: Q("time", unit="s", gt=0, le=7 * 24 * 3600) = "10 s"


def approach(ctx, f: float, a: float, settle: float, *, suffix: str = "",
             check_time: float | None = None) -> list[Segment]:
    """Loop check, ramp up and settle at one frequency, to the level ``a`` (m/s^2)."""
    segs = [ctx.check(f, min(ctx.check_level, a),
                      ctx.check_time if check_time is None else check_time),
            ctx.ramp(f"ramp up{suffix}", f, min(ctx.check_level, a), a)]
    if settle > 0:
        segs.append(Segment(SineControl(f, Envelope("hold", a)), f"settle{suffix}", settle,
                            record=False))
    return segs


def hold_segments(ctx, f: float, a: float, settle: float, record: float, *, suffix: str = "",
                  check_time: float | None = None) -> list[Segment]:
    """Loop check, ramp up, settle, record and ramp down at one frequency and level."""
    segs = approach(ctx, f, a, settle, suffix=suffix, check_time=check_time)
    segs.append(Segment(SineControl(f, Envelope("hold", a)), f"record{suffix}", record))
    segs.append(ctx.ramp(f"ramp down{suffix}", f, a, 0.0))
    return segs


class Dwell(StepType):
    name = "dwell"
    model = DwellStep

    def segments(self, step, ctx):
        return hold_segments(ctx, step.frequency, ctx.acceleration(step.excitation),
                             step.settle, step.record)

    def analyze(self, data):
        return steady_results(data)

    def figure(self, result, data):
        return dwell_plot(result, data)
