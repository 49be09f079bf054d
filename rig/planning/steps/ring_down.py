"""``ring_down``: dwell at a level, switch the drive off quickly, record the free decay; the
decay gives the motor's loss factor eta and its damped frequency.

    - ring_down: {frequency: 48 Hz, excitation: 10 mN, settle: 3 s, record: 5 s}

Segments: loop check, ramp up, settle, a 1 s recorded dwell, the drive-off ramp
(``ramp_off``), the free decay (``record``).
"""

from __future__ import annotations

from rig.files.schema import Frequency, Level, Model, Q, Seconds
from rig.planning.plan import Segment
from rig.planning.steps.base import StepType
from rig.planning.steps.dwell import approach
from rig.planning.steps.steady import steady_item
from rig.run.programs import Envelope, SineControl, SineFree

#: The recorded dwell just before the drive goes off, s.
DWELL_BEFORE_S = 1.0
FREE_DECAY = "free decay"


class RingDownStep(Model):
    frequency: Frequency
    excitation: Level
    settle: Seconds = "3 s"
    ramp_off: Q("time", unit="s", gt=0, le=1) = "0.02 s"
    record: Q("time", unit="s", gt=0, le=600) = "5 s"


class RingDown(StepType):
    name = "ring_down"
    model = RingDownStep

    def segments(self, step, ctx):
        f, a = step.frequency, ctx.acceleration(step.excitation)
        segs = approach(ctx, f, a, step.settle)
        segs.append(Segment(SineControl(f, Envelope("hold", a)), "dwell", DWELL_BEFORE_S))
        segs.append(Segment(SineFree(f, Envelope("ramp", a, 0.0, step.ramp_off)), "drive off",
                            step.ramp_off))
        segs.append(Segment(SineFree(f, Envelope("hold", 0.0)), FREE_DECAY, step.record))
        return segs

    def analyze(self, data):
        from analysis.identify import ring_down
        from analysis.steady import relative_motion

        res = super().analyze(data)
        for seg in data.segments:
            if seg.kind == "control":
                item, res.series = steady_item(data, seg)
                res.results.append(item)
            elif seg.label == FREE_DECAY:
                # the drive is off: the table stands still, so the vibrometer sees the beam
                # relative to its supports whatever its frame
                v, _ = relative_motion(seg.acceleration, seg.velocity, seg.displacement,
                                       data.rate, max(seg.frequency_hz, 1.0), frame="table")
                try:
                    rd = ring_down(v, data.rate)
                    motor = data.motor()
                    res.results.append({
                        "sigma_per_s": rd.sigma_fit,
                        "eta": rd.eta(motor.omega0),
                        "eta_log_decrement": rd.eta(motor.omega0, fit=False),
                        "zeta": rd.zeta_fit, "frequency_hz": rd.frequency_hz,
                        "peaks": rd.peaks})
                except ValueError as exc:
                    res.note = f"ring-down not identified: {exc}"
                res.series = {"t": seg.t, "velocity": v}
        return res

    def figure(self, result, data):
        import numpy as np

        from analysis.step_figures import ring_down_figure, specimen_title

        decay = next((r for r in result.results if "sigma_per_s" in r), None)
        s = result.series
        if decay is None or s is None:
            return None
        v, t = s["velocity"], s["t"]
        first = int(data.rate / max(decay["frequency_hz"], 1.0))  # one cycle
        return ring_down_figure(t, v, sigma=decay["sigma_per_s"],
                               start=float(np.max(np.abs(v[:max(first, 1)]))),
                               title=specimen_title(data.motor(),
                                                    f"{decay['frequency_hz']:.2f} Hz damped",
                                                    f"ring-down, eta {decay['eta']:.4f}"))
