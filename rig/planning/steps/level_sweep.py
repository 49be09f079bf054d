"""``level_sweep``: the paper's slow triangular sweep of the excitation level at one frequency.

    - level_sweep: {frequency: 16 Hz, excitation: {from: 0 mN, to: 40 mN},
                    modulation: triangle, modulation_frequency: 0.003 Hz, cycles: 1}

Segments: loop check, ramp to the start level, the triangle (``cycles`` times at
``modulation_frequency``: one up and one down per cycle), ramp down. ``rig analyze`` gives the
response against excitation per window, up and down, the jumps between steady branches and
the stretches that are not periodic at the drive frequency, and plots them over the theory.
"""

from __future__ import annotations

import functools
import math
from typing import Literal

from pydantic import Field, model_validator

from rig.files.schema import MAX_STEP_S, Count, Frequency, Level, Model, Q
from rig.planning.plan import Segment
from rig.planning.steps.base import StepType
from rig.run.programs import Envelope, SineControl

#: From a zero start level the loop check's level is ramped away over this time, s.
RAMP_TO_ZERO_S = 0.25


class Range(Model):
    from_: Level = Field(alias="from")
    to: Level

    model_config = Model.model_config | {"populate_by_name": True}


class LevelSweepStep(Model):
    frequency: Frequency
    excitation: Range
    modulation: Literal["triangle"] = "triangle"
    modulation_frequency: Q("frequency", unit="Hz", ge=1e-4, le=1) = "0.003 Hz"
    cycles: Count = Field(1, ge=1, le=1000)

    @model_validator(mode="after")
    def _duration(self):
        if self.cycles / self.modulation_frequency > MAX_STEP_S:
            raise ValueError(f"{self.cycles} cycles at {self.modulation_frequency:g} Hz last "
                             f"longer than {MAX_STEP_S / 86400:g} days")
        return self


class LevelSweep(StepType):
    name = "level_sweep"
    model = LevelSweepStep

    def _ends(self, step, ctx):
        return ctx.acceleration(step.excitation.from_), ctx.acceleration(step.excitation.to)

    def segments(self, step, ctx):
        f = step.frequency
        a, b = self._ends(step, ctx)
        segs = [ctx.check(f, ctx.check_level, ctx.check_time)]
        if a > 0:
            segs.append(ctx.ramp("ramp to start", f, ctx.check_level, a))
        else:
            segs.append(Segment(SineControl(f, Envelope("ramp", ctx.check_level, 0.0,
                                                     RAMP_TO_ZERO_S)),
                                "ramp to zero", RAMP_TO_ZERO_S, record=False))
        dur = step.cycles / step.modulation_frequency
        segs.append(Segment(SineControl(f, Envelope("triangle", a, b, dur,
                                             step.modulation_frequency)), "sweep", dur))
        if a > 0:
            segs.append(ctx.ramp("ramp down", f, a, 0.0))
        return segs

    def levels(self, step, ctx):
        a, b = self._ends(step, ctx)
        m = ctx.motor
        return m.modal_force(min(a, b)), m.modal_force(max(a, b))

    def summary(self, step, lo, hi) -> str:
        return (f"{step.frequency:g} Hz, {lo * 1e3:.3g} -> {hi * 1e3:.3g} mN, triangle at "
                f"{step.modulation_frequency:g} Hz x {step.cycles}")

    def analyze(self, data):
        from analysis.sweep import sweep_curve_of
        from rig.planning.steps.orbit_labels import label_sweep

        res = super().analyze(data)
        for seg in data.segments:
            def read(c0, c1, seg=seg):  # a piece at a time: a long sweep is never held whole
                p = seg.pieces(c0, c1)
                return ((p["acceleration"], p["velocity"], p["displacement"]),
                        seg.target(data.latency, data.rate, t=p["t"]))

            curve = sweep_curve_of(read, seg.columns, data.rate, seg.frequency_hz,
                                   data.participation, frame=data.frame,
                                   ac_coupling_hz=data.ac_coupling_hz,
                                   first_index=seg.first_index,
                                   displacement_reference=data.rest_displacement,
                                   by_target=True)
            res.curve = curve
            res.windows = curve.windows()
            res.aperiodic = [{"direction": s.direction,
                              "excitation_from_mN": s.excitation_from * 1e3,
                              "excitation_to_mN": s.excitation_to * 1e3,
                              "windows": s.windows} for s in curve.aperiodic]
            res.theory = _exact_diagram(data, seg.frequency_hz, curve)
            res.jumps = [_jump_row(j, res.theory) for j in curve.jumps]
            label_sweep(res, curve)
            if seg.cut:
                res.note = "the sweep was cut short by the end of the run"
        return res

    def figure(self, result, data):
        from analysis.plots import response_figure
        from analysis.step_figures import specimen_title
        from rig.planning.steps.validity import validity_suffix

        curve = result.curve
        if curve is None or not len(curve):
            return None
        import numpy as np

        branches = result.theory.branches if result.theory is not None else None
        off = np.array([bool(w.get("steady")) and not w.get("orbit", {}).get("on_orbit", True)
                        for w in result.windows]) if result.windows else None
        invalid = np.array([w.get("valid") is False for w in result.windows]) \
            if result.windows else None
        return response_figure(branches, curve, off_orbit=off, invalid=invalid,
                               title=specimen_title(data.motor(), f"{result.frequency_hz:g} Hz",
                                                    "level sweep, measured and exact theory")
                               + validity_suffix(result))


def _exact_diagram(data, frequency_hz, curve):
    """The exact diagram of the specimen over the sweep's range (None if it is not known)."""
    motor = data.motor()
    if motor is None or not len(curve):
        return None
    # the range rounded up to 0.1 mN: an archive's logs of one specimen and drive share it,
    # and the diagram is computed once per process (rig reanalyze, a campaign's worker)
    top = math.ceil(float(curve.excitation.max()) * 1.05 / DIAGRAM_STEP_N) * DIAGRAM_STEP_N
    return _diagram(motor, float(frequency_hz), top)


#: The grid the exact diagram's range is rounded up to, N.
DIAGRAM_STEP_N = 1e-4


@functools.lru_cache(maxsize=32)
def _diagram(motor, frequency_hz: float, force_max: float):
    """The exact diagram, kept for the next log of the same specimen, drive and range: it is
    computed from these alone (deterministic), and nothing changes it once made. A diagram
    holds about 75 kB: 32 of them are what the paper's 24 sweeps need."""
    from analysis.exact import excitation_diagram

    return excitation_diagram(motor, frequency_hz, force_max)


def _jump_row(j, theory) -> dict:
    """A jump, with the exact fold it follows and the lag: a sweep at a finite rate passes a
    fold before the response leaves the branch, so an up sweep jumps above its fold and a down
    sweep below it."""
    row = {"direction": j.direction, "time_s": j.time_s,
           "excitation_mN": j.excitation * 1e3,
           "excitation_uncertainty_mN": j.uncertainty * 1e3,
           "velocity_before_mm_s": j.velocity_before * 1e3,
           "velocity_after_mm_s": j.velocity_after * 1e3}
    if theory is not None:
        folds = [b.excitation for b in theory.bifurcations
                 if b.kind == "fold" and b.period == 1]
        passed = [f for f in folds if (f <= j.excitation if j.direction == "up"
                                       else f >= j.excitation)]
        if passed or folds:
            fold = min(passed or folds, key=lambda f: abs(f - j.excitation))
            row["exact_fold_mN"] = fold * 1e3
            row["lag_mN"] = abs(j.excitation - fold) * 1e3
    return row
