"""The planner: a protocol becomes a list of typed steps, each a list of segments that the
runner performs one after another. A plan can be printed and dry-run without any I/O.

Segment kinds:

- ``check``: the loop check, open loop at a low level from the shaker's nominal gain; the
  measured drive-to-acceleration gain must be plausible before anything louder happens;
- ``control``: closed-loop sine control on a target envelope (ramps, holds, triangles);
- ``free``: the drive is off (a ring-down's decay) and the inputs are recorded;
- ``prompt``: the drive is at 0 V until the operator confirms.

Every control step starts with a loop check and ends by ramping to 0 V, so each step is safe
alone. Targets are base-acceleration amplitudes in m/s^2 at the drive frequency.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from drivers.base import STANDARD_GRAVITY
from rig.protocol import Protocol


@dataclass(frozen=True)
class Envelope:
    """Target amplitude against time within a segment (seconds from the segment's start).

    ``shape``: ``"hold"`` (level a), ``"ramp"`` (a to b), ``"triangle"`` (a -> b -> a at
    ``frequency_hz``, ``cycles`` times).
    """

    shape: str
    a: float
    b: float = 0.0
    duration_s: float = 0.0
    frequency_hz: float = 0.0

    def __call__(self, t: np.ndarray | float) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        if self.shape == "hold":
            return np.full_like(t, self.a)
        if self.shape == "ramp":
            x = np.clip(t / self.duration_s, 0.0, 1.0) if self.duration_s > 0 else np.ones_like(t)
            return self.a + (self.b - self.a) * x
        ph = np.mod(t * self.frequency_hz, 1.0)
        return self.a + (self.b - self.a) * (1.0 - np.abs(2.0 * ph - 1.0))

    @property
    def peak(self) -> float:
        return max(self.a, self.b) if self.shape != "hold" else self.a

    @property
    def rising(self) -> bool | None:
        """Whether the target rises at a time: None for a hold."""
        return None if self.shape == "hold" else self.b > self.a


@dataclass(frozen=True)
class Segment:
    kind: str  # check | control | free | prompt
    label: str
    frequency_hz: float
    duration_s: float
    envelope: Envelope
    record: bool = True
    text: str = ""


@dataclass(frozen=True)
class PlannedStep:
    index: int
    kind: str
    segments: tuple[Segment, ...]
    frequency_hz: float
    peak_acceleration: float  # m/s^2
    peak_drive: float  # V, expected (nominal gain)
    expected_response: tuple[float, float]  # m/s, (least, greatest) stable amplitude expected
    levels: tuple[float, float]  # modal force range, N
    summary: str
    violations: tuple[str, ...] = ()

    @property
    def duration_s(self) -> float:
        return sum(s.duration_s for s in self.segments)


@dataclass(frozen=True)
class Plan:
    protocol: Protocol
    steps: tuple[PlannedStep, ...]
    ramp_down_s: float
    violations: tuple[str, ...] = field(default_factory=tuple)

    @property
    def duration_s(self) -> float:
        return sum(s.duration_s for s in self.steps)

    @property
    def ok(self) -> bool:
        return not self.violations and all(not s.violations for s in self.steps)


def plan(protocol: Protocol, *, predict: bool = True) -> Plan:
    """Turn a validated protocol into segments, with expected peaks checked against limits."""
    motor = protocol.motor()
    head = protocol.head
    ctl = head.control
    rig = protocol.rig
    shaker = rig.shaker_model(motor)
    check_level = protocol.acceleration(ctl.check_level)
    rate = ctl.rate_limit  # dB/s
    steps = []

    def ramp_time(a: float, b: float) -> float:
        lo = max(min(a, b), check_level, 1e-9)
        hi = max(a, b)
        return max(0.5, 20 * math.log10(max(hi / lo, 1.0)) / rate)

    def check_segment(f: float, level: float, duration: float) -> Segment:
        return Segment("check", "loop check", f, duration, Envelope("hold", level))

    for i, (kind, step) in enumerate(protocol.steps):
        segs: list[Segment] = []
        f = getattr(step, "frequency", 0.0)
        if kind == "prompt":
            segs.append(Segment("prompt", "prompt", 0.0, 0.0, Envelope("hold", 0.0),
                                record=False, text=step.text))
            lo_f = hi_f = 0.0
        elif kind == "loop_check":
            level = protocol.acceleration(step.level)
            segs.append(check_segment(f, level, step.duration))
            lo_f = hi_f = motor.modal_force(level)
        elif kind == "dwell" or kind == "ring_down":
            a = protocol.acceleration(step.excitation)
            segs.append(check_segment(f, min(check_level, a), ctl.check_time))
            segs.append(Segment("control", "ramp up", f, ramp_time(check_level, a),
                                Envelope("ramp", min(check_level, a), a,
                                         ramp_time(check_level, a)), record=False))
            if step.settle > 0:
                segs.append(Segment("control", "settle", f, step.settle, Envelope("hold", a),
                                    record=False))
            if kind == "dwell":
                segs.append(Segment("control", "record", f, step.record, Envelope("hold", a)))
                segs.append(Segment("control", "ramp down", f, ramp_time(a, 0.0),
                                    Envelope("ramp", a, 0.0, ramp_time(a, 0.0)), record=False))
            else:
                segs.append(Segment("control", "dwell", f, 1.0, Envelope("hold", a)))
                segs.append(Segment("free", "drive off", f, step.ramp_off,
                                    Envelope("ramp", a, 0.0, step.ramp_off)))
                segs.append(Segment("free", "free decay", f, step.record, Envelope("hold", 0.0)))
            lo_f = hi_f = motor.modal_force(a)
        elif kind == "level_sweep":
            a = protocol.acceleration(step.excitation.from_)
            b = protocol.acceleration(step.excitation.to)
            segs.append(check_segment(f, check_level, ctl.check_time))
            if a > 0:
                segs.append(Segment("control", "ramp to start", f, ramp_time(check_level, a),
                                    Envelope("ramp", check_level, a, ramp_time(check_level, a)),
                                    record=False))
            else:
                segs.append(Segment("control", "ramp to zero", f, 0.25,
                                    Envelope("ramp", check_level, 0.0, 0.25), record=False))
            dur = step.cycles / step.modulation_frequency
            segs.append(Segment("control", "sweep", f, dur,
                                Envelope("triangle", a, b, dur, step.modulation_frequency)))
            if a > 0:
                segs.append(Segment("control", "ramp down", f, ramp_time(a, 0.0),
                                    Envelope("ramp", a, 0.0, ramp_time(a, 0.0)), record=False))
            lo_f, hi_f = motor.modal_force(min(a, b)), motor.modal_force(max(a, b))
        elif kind == "stepped_sine":
            a = protocol.acceleration(step.excitation)
            for j, fj in enumerate(step.frequencies):
                segs.append(check_segment(fj, min(check_level, a),
                                          ctl.check_time if j == 0 else 0.5))
                r = ramp_time(check_level, a)
                segs.append(Segment("control", f"ramp up {fj:g} Hz", fj, r,
                                    Envelope("ramp", min(check_level, a), a, r), record=False))
                if step.settle > 0:
                    segs.append(Segment("control", f"settle {fj:g} Hz", fj, step.settle,
                                        Envelope("hold", a), record=False))
                segs.append(Segment("control", f"record {fj:g} Hz", fj, step.record,
                                    Envelope("hold", a)))
                segs.append(Segment("control", f"ramp down {fj:g} Hz", fj, ramp_time(a, 0.0),
                                    Envelope("ramp", a, 0.0, ramp_time(a, 0.0)), record=False))
            f = step.frequencies[0]
            lo_f = hi_f = motor.modal_force(a)
        else:  # pragma: no cover - the protocol loader knows every kind
            raise ValueError(f"unknown step kind {kind}")

        peak_a = max((s.envelope.peak for s in segs if s.kind != "prompt"), default=0.0)
        peak_drive = 0.0
        for s in segs:
            if s.kind in ("check", "control", "free") and s.frequency_hz > 0:
                g = shaker.gain_magnitude(s.frequency_hz)
                peak_drive = max(peak_drive, s.envelope.peak / g)
        resp = (0.0, 0.0)
        if predict and kind in ("dwell", "level_sweep", "stepped_sine", "ring_down"):
            resp = _expected_response(motor, kind, step, lo_f, hi_f)
        violations = []
        lim = head.limits
        if peak_a > lim.base_acceleration * (1 + 1e-9):
            violations.append(f"peak base acceleration {peak_a / STANDARD_GRAVITY:.3g} g above the "
                              f"limit of {lim.base_acceleration / STANDARD_GRAVITY:.3g} g")
        if peak_drive > lim.drive * (1 + 1e-9):
            violations.append(f"expected drive {peak_drive:.3g} V above the limit of "
                              f"{lim.drive:.3g} V")
        if resp[1] > lim.response_velocity:
            violations.append(f"expected response {resp[1] * 1e3:.0f} mm/s above the limit of "
                              f"{lim.response_velocity * 1e3:.0f} mm/s")
        steps.append(PlannedStep(
            index=i, kind=kind, segments=tuple(segs), frequency_hz=f, peak_acceleration=peak_a,
            peak_drive=peak_drive, expected_response=resp, levels=(lo_f, hi_f),
            summary=_summary(kind, step, lo_f, hi_f), violations=tuple(violations),
        ))
    ramp_down = ctl.ramp_down if ctl.ramp_down is not None else rig.limits.ramp_down
    return Plan(protocol, tuple(steps), ramp_down)


def _expected_response(motor, kind, step, lo_f, hi_f) -> tuple[float, float]:
    """Least and greatest stable one-term velocity amplitude over the step's levels."""
    from analysis.prediction import predict_levels

    freqs = step.frequencies if kind == "stepped_sine" else [step.frequency]
    forces = np.linspace(lo_f, hi_f, 41) if hi_f > lo_f else np.array([hi_f])
    forces = forces[forces > 0]
    if forces.size == 0:
        return (0.0, 0.0)
    amps = []
    for f in freqs:
        for p in predict_levels(motor, f, forces, exact=False):
            if p.stable:
                amps.append(p.velocity_amplitude)
    return (min(amps), max(amps)) if amps else (0.0, 0.0)


def _summary(kind, step, lo_f, hi_f) -> str:
    if kind == "prompt":
        return step.text
    if kind == "level_sweep":
        return (f"{step.frequency:g} Hz, {lo_f * 1e3:.3g} -> {hi_f * 1e3:.3g} mN, triangle at "
                f"{step.modulation_frequency:g} Hz x {step.cycles}")
    if kind == "stepped_sine":
        fs = ", ".join(f"{f:g}" for f in step.frequencies)
        return f"{fs} Hz at {hi_f * 1e3:.3g} mN"
    if kind == "loop_check":
        return f"{step.frequency:g} Hz at {hi_f * 1e3:.3g} mN"
    return f"{step.frequency:g} Hz at {hi_f * 1e3:.3g} mN"
