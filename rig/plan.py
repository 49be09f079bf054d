"""The planner: a protocol becomes a list of typed steps, each a list of segments that the
engine performs one after another. A plan can be printed and dry-run without any I/O. Each
step's segments come from its step type (:mod:`rig.steps`); the planner adds what every step
shares: the peaks expected, checked against the limits, and the predicted response.

Segment kinds:

- ``check``: the loop check, open loop at a low level from the prior gain; the measured
  drive-to-acceleration gain must be plausible before anything louder happens;
- ``control``: closed-loop sine control on a target envelope (ramps, holds, triangles);
- ``free``: uncontrolled: the drive ramps from the amplitude the segment began with as the
  envelope says (a ring-down's drive-off), then stays off, and the inputs are recorded;
- ``open``: open loop at a fixed drive amplitude of ``envelope.a`` volts (``rig simulate``);
- ``prompt``: the drive is at 0 V until the operator confirms.

A ``control`` segment with a ``sweep`` (:class:`analysis.chirp.SweepLaw`) moves the drive
frequency along it, phase-continuously, from ``frequency_hz`` (its start) to its end.

Every control step starts with a loop check and ends by ramping to 0 V, so each step is safe
alone. Targets are base-acceleration amplitudes in m/s^2 at the drive frequency.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from analysis.chirp import SweepLaw
from drivers.base import STANDARD_GRAVITY

if TYPE_CHECKING:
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

    def at(self, t: float) -> float:
        """The target at one time: the arithmetic of ``__call__`` in Python floats (the same
        value to the bit; the engine asks twice a block, and numpy's call costs 2 us)."""
        if self.shape == "hold":
            return float(self.a)
        if self.shape == "ramp":
            x = min(max(t / self.duration_s, 0.0), 1.0) if self.duration_s > 0 else 1.0
            return self.a + (self.b - self.a) * x
        ph = (t * self.frequency_hz) % 1.0  # Python's float modulo is numpy's
        return self.a + (self.b - self.a) * (1.0 - abs(2.0 * ph - 1.0))

    @property
    def peak(self) -> float:
        return max(self.a, self.b) if self.shape != "hold" else self.a

    @property
    def rising(self) -> bool | None:
        """Whether the target rises at a time: None for a hold."""
        return None if self.shape == "hold" else self.b > self.a


@dataclass(frozen=True)
class Segment:
    kind: str  # check | control | free | open | prompt
    label: str
    frequency_hz: float
    duration_s: float
    envelope: Envelope
    record: bool = True
    text: str = ""
    #: a sweep in frequency across the segment (``frequency_hz`` is its start), or None
    sweep: SweepLaw | None = None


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
    from rig.steps.base import PlanContext

    motor = protocol.motor()
    head = protocol.head
    ctl = head.control
    rig = protocol.rig
    shaker = rig.shaker_model(motor)
    ctx = PlanContext(protocol, protocol.acceleration(ctl.check_level), ctl.check_time,
                      ctl.rate_limit, ctl.tracker_cycles)
    lim = head.limits
    steps = []
    for i, (step_type, step) in enumerate(protocol.steps):
        segs = tuple(step_type.segments(step, ctx))
        freqs = step_type.frequencies(step)
        lo_f, hi_f = step_type.levels(step, ctx)
        driven = [s for s in segs if s.kind in ("check", "control", "free")]
        peak_a = max((s.envelope.peak for s in driven), default=0.0)
        peak_drive = max((s.envelope.peak / shaker.gain_magnitude(f)
                          for s in driven if s.frequency_hz > 0 for f in _frequencies_of(s)),
                         default=0.0)
        resp = (0.0, 0.0)
        if predict and step_type.predicts_response():
            resp = _expected_response(motor, freqs, lo_f, hi_f)
        violations = []
        if peak_a > lim.base_acceleration * (1 + 1e-9):
            violations.append(f"peak base acceleration {peak_a / STANDARD_GRAVITY:.3g} g above the "
                              f"limit of {lim.base_acceleration / STANDARD_GRAVITY:.3g} g")
        if peak_drive > lim.drive * (1 + 1e-9):
            violations.append(f"expected drive {peak_drive:.3g} V above the limit of "
                              f"{lim.drive:.3g} V")
        notch = ctl.response_limit
        if notch is not None and notch.velocity is not None:  # the notch holds it there
            resp = (min(resp[0], notch.velocity), min(resp[1], notch.velocity))
        if resp[1] > lim.response_velocity:
            violations.append(f"expected response {resp[1] * 1e3:.0f} mm/s above the limit of "
                              f"{lim.response_velocity * 1e3:.0f} mm/s")
        steps.append(PlannedStep(
            index=i, kind=step_type.name, segments=segs, frequency_hz=freqs[0] if freqs else 0.0,
            peak_acceleration=peak_a, peak_drive=peak_drive, expected_response=resp,
            levels=(lo_f, hi_f), summary=step_type.summary(step, lo_f, hi_f),
            violations=tuple(violations),
        ))
    ramp_down = ctl.ramp_down if ctl.ramp_down is not None else rig.limits.ramp_down
    return Plan(protocol, tuple(steps), ramp_down)


def _frequencies_of(seg: Segment) -> np.ndarray:
    """The drive frequencies a segment passes (a sweep's, 64 points along it)."""
    if seg.sweep is None:
        return np.array([seg.frequency_hz])
    return np.geomspace(seg.sweep.f_start, seg.sweep.f_end, 64)


def _expected_response(motor, freqs, lo_f, hi_f) -> tuple[float, float]:
    """Least and greatest stable one-term velocity amplitude over the step's levels."""
    from analysis.prediction import predict_levels

    forces = np.linspace(lo_f, hi_f, 41) if hi_f > lo_f else np.array([hi_f])
    forces = forces[forces > 0]
    if forces.size == 0 or not freqs:
        return (0.0, 0.0)
    amps = []
    for f in freqs:
        for p in predict_levels(motor, f, forces, exact=False):
            if p.stable:
                amps.append(p.velocity_amplitude)
    return (min(amps), max(amps)) if amps else (0.0, 0.0)
