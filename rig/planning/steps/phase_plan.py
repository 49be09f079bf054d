"""What the phase-locked step types (``resonance_dwell``, ``backbone``, ``phase_sweep``) share in
planning: their common keys, the approach (loop check and ramp up at the start frequency), and
the ``phase_lock`` programs with their gains designed from the mode, the model and the rig.

The gains (:func:`rig.control.lock_design.design`, for each target phase) come from the mode's
decay time, the backbone's stretch at the step's level and the loop's delay. The decay time is
the rig file's identified mode of the protocol's specimen where ``rig calibrate mode`` wrote one
(:mod:`rig.files.mode`), else the specimen's model: eq 4.10's linear damping ``eta g'`` decays at
``eta omega_0 / 2`` whatever the compression, so ``tau = 2 / (eta omega_0)``. The stretch is the
model's (:func:`rig.control.lock_design.stretch`). The delay is the rig's: drive queued, AO-to-AI
latency, half a block and half the estimator's window at the start frequency.
"""

from __future__ import annotations

import math

from pydantic import Field, model_validator

from rig.files.schema import MAX_STEP_S, Frequency, Model, Phase, Q
from rig.planning.plan import Segment
from rig.planning.steps.base import StepType
from rig.run.programs import Envelope, PhaseLock

#: The frequencies checked for the peaks and the predicted response of a phase-locked step.
CHECK_POINTS = 64
#: The default range of the frequency about the start frequency (a factor each way).
DEFAULT_RANGE = 1.5


class FrequencyRange(Model):
    from_: Frequency = Field(alias="from")
    to: Frequency

    model_config = Model.model_config | {"populate_by_name": True}

    @model_validator(mode="after")
    def _order(self):
        if not self.from_ < self.to:
            raise ValueError(f"the range's 'from' ({self.from_:g} Hz) must be below its 'to' "
                             f"({self.to:g} Hz)")
        return self


class LockKeys(Model):
    """Keys every phase-locked step has (people's units in the file, SI here)."""

    frequency: Frequency | None = None  # the start; default: the mode's (start_frequency)
    range: FrequencyRange | None = None  # where the frequency may go
    band: Phase = "10 deg"  # the lock band
    loss_hold: Q("time", unit="s", gt=0, le=60) = "1 s"
    settle: Q("time", unit="s", gt=0, le=3600) = "20 s"  # the longest wait for a settled point
    settle_cycles: int = Field(16, ge=4, le=10000)
    settle_band: Phase = "0.5 deg"
    rate: Q("frequency", unit="Hz", gt=0, le=50) = "5 Hz"  # the frequency's rate, Hz per s


def start_frequency(step, ctx) -> float:
    """The step's start frequency: as written, else the natural frequency of the rig file's
    identified mode (``rig calibrate mode``), else the specimen model's linear resonance (of
    the well it sits in: ``sqrt(A)`` or ``sqrt(-2A)`` times the uncompressed one)."""
    from rig.files.mode import mode_of

    if step.frequency is not None:
        return step.frequency
    m = ctx.motor
    mode = mode_of(ctx.protocol.rig, m)
    if mode is not None:
        return mode.natural_frequency
    a = m.linear_coefficient
    return m.natural_frequency_hz * math.sqrt(a if a > 0 else -2 * a)


def frequency_range(step, ctx) -> tuple[float, float]:
    if step.range is not None:
        return step.range.from_, step.range.to
    f = start_frequency(step, ctx)
    return f / DEFAULT_RANGE, f * DEFAULT_RANGE


def planned_frequencies(step) -> tuple[float, ...]:
    """The frequencies the planner predicts the response at: across the range when the step
    gives one, else its start frequency (none when neither is written)."""
    if step.range is not None:
        lo, hi = step.range.from_, step.range.to
        return tuple(lo * (hi / lo) ** (k / (CHECK_POINTS - 1)) for k in range(CHECK_POINTS))
    return () if step.frequency is None else (step.frequency,)


def mode_time(ctx) -> float:
    """The mode's decay time tau = 1 / (zeta omega_n), s: the rig file's identified mode, else
    the model's (see the module docstring)."""
    from rig.files.mode import mode_of

    m = ctx.motor
    mode = mode_of(ctx.protocol.rig, m)
    if mode is not None:
        return mode.decay_time_s
    return 2.0 / (m.eta * m.omega0)


def loop_delay(step, ctx) -> float:
    """The loop's delay (s) for this step on this rig (see the module docstring)."""
    from rig.control.phase_lock import loop_delay as delay

    daq = ctx.protocol.rig.daq
    return delay(daq.queue_blocks * daq.block_size, daq.ai_latency, daq.block_size,
                 daq.sample_rate, CYCLES, start_frequency(step, ctx))


def stretch(ctx, a: float) -> float:
    """The model's backbone stretch (rad/s) at phase resonance for the level ``a`` (m/s^2)."""
    from rig.control.lock_design import stretch as of_model

    m = ctx.motor
    z = float(m.z_from_force(m.modal_force(a)))
    return of_model(m.linear_coefficient, m.cubic_coefficient, m.eta, m.eta_a, m.omega0, z)


def lock_gains(step, ctx, phase: float, a: float):
    """The PI gains for this step at the target ``phase`` (rad) and level ``a`` (m/s^2)."""
    from rig.control.lock_design import design

    return design(mode_time(ctx), loop_delay(step, ctx), phase, stretch(ctx, a))


def unheld(step, ctx, phases, a: float) -> list[str]:
    """Why the loop cannot hold some of ``phases`` (rad) at the level ``a`` (m/s^2) on this rig:
    its designed loop does not decay there (see :mod:`rig.control.lock_design`); none if it
    can."""
    from rig.control.lock_design import unstable_pole

    bad = [p for p in phases if not lock_gains(step, ctx, p, a).decay_per_s > 0]
    if not bad:
        return []
    s, tau = stretch(ctx, a), mode_time(ctx)
    pole = max(unstable_pole(p, tau, s) for p in bad)
    degs = ", ".join(f"{math.degrees(p):.4g}" for p in bad)
    return [f"the phase loop cannot hold {degs} deg: with this rig's loop delay of "
            f"{loop_delay(step, ctx) * 1e3:.0f} ms it is too slow for that branch, which a "
            f"fixed frequency leaves at up to {pole:.2g} 1/s; a smaller daq.block_size or "
            f"queue_blocks shortens the delay"]


#: Drive cycles in the phase estimator's window.
CYCLES = 2


def approach(step, ctx, a: float) -> list[Segment]:
    """Loop check and ramp up to ``a`` (m/s^2) at the start frequency."""
    f = start_frequency(step, ctx)
    return [ctx.check(f, min(ctx.check_level, a), ctx.check_time),
            ctx.ramp("ramp up", f, min(ctx.check_level, a), a)]


def ramp_down(step, ctx, a: float, phase: float) -> Segment:
    """The level ramped from ``a`` to 0 with the lock held (the step's last segment)."""
    r = ctx.ramp_time(a, 0.0)
    return lock_segment(step, ctx, "ramp down", Envelope("ramp", a, 0.0, r), phase, r,
                        record=False, judged=False)


def lock_segment(step, ctx, label: str, envelope: Envelope, phase: float, duration: float, *,
                 until: str = "", record: bool = True, stop_velocity: float = 0.0,
                 judged: bool = True, start: float | None = None,
                 from_search: bool = False) -> Segment:
    """A ``phase_lock`` segment of this step (``start``: the frequency it takes the drive
    over at, the step's start frequency unless given; ``from_search``: see
    :class:`~rig.run.programs.PhaseLock`)."""
    g = lock_gains(step, ctx, phase, envelope.peak)
    final = envelope.end
    lo, hi = frequency_range(step, ctx)
    program = PhaseLock(
        frequency=start_frequency(step, ctx) if start is None else start, envelope=envelope,
        phase=phase, f_min=lo,
        f_max=hi, kp_hz_per_rad=g.kp_hz_per_rad,
        ti_s=g.ti_s, rate_hz_s=step.rate,
        lock_band=step.band, loss_hold_s=step.loss_hold, cycles=CYCLES, until=until,
        settle_band=step.settle_band, settle_cycles=step.settle_cycles,
        stop_velocity=stop_velocity, judged=judged, mode_time_s=g.mode_time_s,
        backbone_shift_hz=stretch(ctx, final) / (4 * math.pi) if final > 0 else 0.0,
        from_search=from_search)
    return Segment(program, label, min(duration, MAX_STEP_S), record=record)


def settle_and_point(step, ctx, k: int, settle: Envelope, hold: Envelope, phase: float,
                     settle_s: float, **point) -> list[Segment]:
    """Point ``k`` of a backbone or a phase sweep: its settle (until locked and settled, at
    most ``settle_s``; not recorded nor judged), then the recorded point at ``hold``."""
    return [lock_segment(step, ctx, f"settle {k}", settle, phase, settle_s, until="settled",
                         record=False, judged=False),
            lock_segment(step, ctx, f"point {k}", hold, phase, step.record, **point)]


class LockedStep(StepType):
    """What the phase-locked step types share: they hold branches a fixed frequency cannot,
    and the planner predicts their response across their range."""

    holds_every_branch = True

    def frequencies(self, step):
        return planned_frequencies(step)
