"""The planner: a protocol becomes a list of typed steps, each a list of segments that the
engine performs one after another. A plan can be printed and dry-run without any I/O. Each
step's segments come from its step type (:mod:`rig.planning.steps`); the planner adds what every
step
shares: the peaks expected, checked against the limits, and the predicted response.

Each segment carries a typed drive program (:mod:`rig.run.programs`: the sine programs
``check``, ``control``, ``free`` and ``open``, ``random``, ``prompt``); a program of a kind
the registry does not know is refused here, naming the step's file, line and key. The peaks
each step will reach are what its programs say (:meth:`rig.run.programs.DriveProgram.peaks`),
checked against the protocol's limits whatever the waveform.

Every control step starts with a loop check and ends by ramping to 0 V, so each step is safe
alone. Sine targets are base-acceleration amplitudes in m/s^2 at the drive frequency.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from analysis.chirp import SweepLaw
from drivers.base import STANDARD_GRAVITY
from rig.run.programs import (
    DriveProgram,
    Envelope,
    ProgramRegistry,
    SineCheck,
    SineControl,
    UnknownProgramError,
)

if TYPE_CHECKING:
    from rig.files.protocol import Protocol


#: What a segment without a sine envelope reports as its envelope (nothing to hold).
NO_ENVELOPE = Envelope("hold", 0.0)


@dataclass(frozen=True)
class Segment:
    """One stretch of a step: a drive program played for ``duration_s``, recorded or not."""

    program: DriveProgram
    label: str
    duration_s: float
    record: bool = True

    @property
    def kind(self) -> str:
        return self.program.kind

    @property
    def frequency_hz(self) -> float:
        return self.program.frequency_hz

    @property
    def envelope(self) -> Envelope:
        return getattr(self.program, "envelope", NO_ENVELOPE)

    @property
    def sweep(self) -> SweepLaw | None:
        return getattr(self.program, "sweep", None)

    @property
    def text(self) -> str:
        return getattr(self.program, "text", "")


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


@dataclass(frozen=True)
class PlanContext:
    """What planning a step needs from its protocol (SI units)."""

    protocol: Any  # rig.files.protocol.Protocol
    check_level: float  # m/s^2, the loop check's level
    check_time: float  # s
    rate_limit_db_s: float
    tracker_cycles: int = 4
    @property
    def motor(self):
        return self.protocol.motor()

    def acceleration(self, level: tuple[float, str]) -> float:
        return self.protocol.acceleration(level)

    def ramp_time(self, a: float, b: float) -> float:
        """Seconds to ramp from a to b (m/s^2) at the rate limit, at least 0.5 s."""
        lo = max(min(a, b), self.check_level, 1e-9)
        hi = max(a, b)
        return max(0.5, 20 * math.log10(max(hi / lo, 1.0)) / self.rate_limit_db_s)

    def check(self, frequency_hz: float, level: float, duration_s: float) -> Segment:
        """The loop check: open loop at ``level`` from the prior gain, at least long enough
        for the tracker's window and two cycles more at a low frequency."""
        duration_s = max(duration_s, (self.tracker_cycles + 2) / frequency_hz)
        return Segment(SineCheck(frequency_hz, Envelope("hold", level)), "loop check", duration_s)

    def ramp(self, label: str, frequency_hz: float, a: float, b: float, *,
             record: bool = False) -> Segment:
        r = self.ramp_time(a, b)
        return Segment(SineControl(frequency_hz, Envelope("ramp", a, b, r)), label, r,
                       record=record)


def plan(protocol: Protocol, *, predict: bool = True,
         programs: ProgramRegistry | None = None) -> Plan:
    """Turn a validated protocol into segments, with expected peaks checked against limits.

    ``programs``: the drive programs a segment may carry (default: the built-in ones and those
    installed packages declare); any other is a :class:`~rig.files.yamlfile.FileError` at the step.
    """
    from rig.files.yamlfile import FileError, key_path

    programs = programs or ProgramRegistry.default()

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
        loc = ("steps", i, step_type.name)
        for seg in segs:
            try:
                programs.check(seg.program)
            except UnknownProgramError as exc:
                raise FileError(protocol.doc.path, [(
                    protocol.doc.line_of(loc), key_path(loc),
                    f"the {step_type.name} step's segment {seg.label!r}: {exc}")]) from None
        freqs = step_type.frequencies(step)
        lo_f, hi_f = step_type.levels(step, ctx)
        peaks = [seg.program.peaks(shaker.gain_magnitude) for seg in segs]
        peak_a = max((p.acceleration for p in peaks), default=0.0)
        peak_drive = max((p.drive_v for p in peaks), default=0.0)
        resp = (0.0, 0.0)
        if predict and step_type.predicts_response():
            resp = _expected_response(motor, freqs, lo_f, hi_f,
                                      stable_only=not step_type.holds_every_branch)
        violations = list(step_type.problems(step, ctx))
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


def _expected_response(motor, freqs, lo_f, hi_f, *, stable_only: bool = True
                       ) -> tuple[float, float]:
    """Least and greatest stable one-term velocity amplitude over the step's levels (every
    branch's, for a step that holds the unstable ones too)."""
    from analysis.prediction import predict_levels

    forces = np.linspace(lo_f, hi_f, 41) if hi_f > lo_f else np.array([hi_f])
    forces = forces[forces > 0]
    if forces.size == 0 or not freqs:
        return (0.0, 0.0)
    amps = []
    for f in freqs:
        for p in predict_levels(motor, f, forces, exact=False):
            if p.stable or not stable_only:
                amps.append(p.velocity_amplitude)
    return (min(amps), max(amps)) if amps else (0.0, 0.0)
