"""The sine programs' player: one :class:`~rig.control.sine.SineController` for the run, the
response limiter and the tolerance bands, driving whichever sine program plays
(:mod:`rig.run.programs.sine`)."""

from __future__ import annotations

import math

import numpy as np

from drivers.base import STANDARD_GRAVITY, Role
from rig.control.control_channels import ControlChannels
from rig.control.distortion import distortion
from rig.control.limiting import Limiters, ResponseLimiter
from rig.control.safety import ABORT, ALARM
from rig.control.sine import SineController
from rig.run.outcome import RunAbortError
from rig.run.programs.base import DriveProgram, PlayContext, Player
from rig.run.records import ControlUpdate

#: The kinds this player plays (:mod:`rig.run.programs.sine`); it knows them by kind, so that the
#: programs' module, which imports this one when a run plays one, is not imported back.
SINE_KINDS = ("check", "control", "free", "open")


class SineFamily:
    """The sine programs' state for one run: the controller, the response limiter and the
    guard that keeps tolerance verdicts off until the tracker's window holds the new drive."""

    def __init__(self, ctx: PlayContext) -> None:
        s, info = ctx.settings, ctx.info
        self.ctx = ctx
        self.controller = SineController(ctx.rate, s.control, info.ai_latency_samples,
                                         s.prior_gain)
        limits = ([s.response_limit] if s.response_limit is not None else []) + \
            list(s.limit_channels)
        ahead = (ctx.queue_samples + info.ai_latency_samples) / ctx.rate
        self.limiter = None if not limits else Limiters([ResponseLimiter(
            lim, info.channels, info.vibrometer_frame, ctx.rate, ahead) for lim in limits])
        self.acc_row = info.row(Role.BASE_ACCELERATION)
        self.guard_until = 0
        names = s.control_channels
        self.channels = None if not names else ControlChannels(
            names, tuple(next(i for i, c in enumerate(info.channels) if c.name == n)
                         for n in names), s.control_strategy)

    def measure(self, block):
        """The controller's measurement of this input block: the base accelerometer, or the
        control channels combined."""
        ctl, ch = self.controller, self.channels
        if ch is None:
            return ctl.measure(block.data[self.acc_row], block.index)
        over = ch.measure(ctl, block.data, block.index)
        return ctl.measure(block.data[self.acc_row], block.index, override=over)

    def channel_fields(self) -> dict:
        """A ControlUpdate's fields of the control channels (none for the base alone)."""
        ch = self.channels
        if ch is None or not ch.amplitudes:
            return {}
        return {"control_channels": tuple(zip(ch.names, ch.amplitudes, strict=True)),
                "controlled_by": ch.chosen}

    @classmethod
    def of(cls, ctx: PlayContext) -> SineFamily:
        fam = ctx.shared.get("sine")
        if fam is None:
            fam = ctx.shared["sine"] = cls(ctx)
        return fam

    def targets(self, lo: float, hi: float, start: int, n: int) -> tuple[float, float]:
        """A closed-loop block's targets (m/s^2) across drive samples ``start .. start + n``:
        the schedule's, times the operator's level offset, lowered by the response limit's
        notch (its start or end logged as an event)."""
        req = self.ctx.requests
        if req is not None:  # the operator's level step (x1.0 else)
            lo, hi = lo * req.offset.factor(start), hi * req.offset.factor(start + n)
        lim = self.limiter
        if lim is not None:
            lo, hi, changes = lim.notched(lo, hi, n, self.ctx.r, self.controller.frequency_hz)
            for kind, message, fields in changes:
                self.ctx.event(kind, message, **fields)
        return lo, hi

    def fade(self):
        """A fade from the controller's drive as it is now (``Player.fade``)."""
        ctl = self.controller
        start = ctl.amplitude
        return lambda first, n, fraction: ctl.ramp_block(first, n, start * fraction)

    def judge(self, state, block, checks: bool, controlling: bool,
              bands_db: tuple[float, float] | None = None):
        """The response limit's measurement, the control signal's distortion and the safety
        monitor's verdict on one input block of closed-loop control: ``(state, status)``;
        an abort is raised. ``bands_db``: (alarm, abort) in place of the protocol's."""
        ctl, status = self.controller, "ok"
        lim = self.limiter
        if lim is not None and controlling:
            lim.observe(ctl, block)
            if lim.notch_db > 0.01:
                status = "notched"
        if controlling:
            state = state.with_distortion(distortion(
                block.data[self.acc_row], self.ctx.rate, ctl.frequency_hz, block.index))
        if checks:
            if controlling and block.index >= self.guard_until:
                d = self.ctx.safety.check_control(state, block.n / self.ctx.rate,
                                                  ctl.nominal_gain(ctl.frequency_hz), bands_db)
                if d.level == ABORT:
                    raise RunAbortError(d.reason, code=d.code)
                if d.level == ALARM:
                    self.ctx.event("alarm", d.reason)
                    status = "alarm"
            if state.saturated:
                status = "saturated"
        return state, status

    def limit_fields(self) -> tuple:
        """The response limit's fields of a ControlUpdate (none without a limit): the deepest
        notch and its response."""
        lim = self.limiter
        return () if lim is None else (lim.notch_db, lim.response)

    def limiting_fields(self) -> dict:
        """Which limit lowers the target, where there are several."""
        lim = self.limiter
        return {} if lim is None or len(lim.limiters) < 2 else {"limiting": lim.limiting}

    def guard(self, at_index: int) -> None:
        """No tolerance verdicts until the tracker's window holds only the drive from
        ``at_index``."""
        ctl = self.controller
        self.guard_until = at_index + ctl.window + self.ctx.latency + self.ctx.block_size
        self.ctx.safety.reset_bands()


class SinePlayer(Player):
    def __init__(self, program, family: SineFamily) -> None:
        self.program = program
        self.fam = family
        self.ctl = family.controller
        self._u0 = 0.0
        self._search = None
        self._holding = False  # a sweep the operator holds

    @property
    def level(self) -> float:
        return self.ctl.amplitude

    def continues_into(self, program: DriveProgram) -> bool:
        # a phase lock takes the drive over as it is, from the frequency it holds
        return program.kind in (*SINE_KINDS, "phase_lock") and \
            program.frequency_hz == self.ctl.frequency_hz and not self.ctl.sweeping

    def begin(self, at_index: int) -> None:
        p, ctl, fam = self.program, self.ctl, self.fam
        if p.frequency != ctl.frequency_hz:  # the engine faded the drive out before
            ctl.set_frequency(p.frequency, at_index)
            fam.guard(at_index)
        if p.kind == "check":
            fam.ctx.safety.reset_bands()
        if p.sweep is not None:
            ctl.start_sweep(p.sweep, at_index)
            if getattr(p, "search", False):
                from rig.run.programs.resonance_search import ResonanceSearch

                self._search = ResonanceSearch(fam.ctx, ctl)
        if fam.limiter is not None:
            fam.limiter.restart(ctl)
        self._u0 = ctl.amplitude

    def block(self, start: int, n: int, t0: float, t1: float) -> np.ndarray:
        p, ctl = self.program, self.ctl
        env = p.envelope
        if p.sweep is not None:  # the operator's hold stops the schedule, the sweep with it
            held = t1 == t0
            if held and not self._holding:
                ctl.hold_sweep(start)
            elif self._holding and not held:
                ctl.resume_sweep(start)
            self._holding = held
        if p.kind == "free":
            # uncontrolled: the drive-off ramp scales the amplitude the segment began with
            frac = env.at(t1) / env.a if env.shape == "ramp" and env.a > 0 else 0.0
            return ctl.ramp_block(start, n, self._u0 * frac)
        if p.kind == "open":
            return ctl.fixed_block(start, n, env.a)
        lo, hi = env.at(t0), env.at(t1)
        if getattr(p, "profile", None) is not None:  # the level the frequency asks for
            lo = p.profile.acceleration(float(ctl.frequency_at(start)))
            hi = p.profile.acceleration(float(ctl.frequency_at(start + n)))
        if p.kind == "control":
            lo, hi = self.fam.targets(lo, hi, start, n)
        return ctl.drive_block(start, n, lo, hi, open_loop=p.kind == "check")

    def fade(self):
        return self.fam.fade()

    def observe(self, block, checks: bool, step: int, segment) -> None:
        ctl, fam = self.ctl, self.fam
        if ctl.frequency_hz <= 0:
            return
        state = fam.measure(block)
        if self._search is not None and segment is not None:
            self._search.observe(block)
        controlling = segment is not None and segment.kind == "control"
        bands = self._bands(block)
        state, status = fam.judge(state, block, checks, controlling, bands)
        fam.ctx.publish(ControlUpdate(
            block.index, step, segment.label if segment is not None else "", state, status,
            *fam.limit_fields(), bands_db=bands, open_loop=self.program.kind == "check",
            **fam.channel_fields(), **fam.limiting_fields()))

    def _bands(self, block) -> tuple[float, float] | None:
        """The profile's bands at the frequency this block measured, where its piece has its
        own (None: the protocol's)."""
        profile = getattr(self.program, "profile", None)
        if profile is None:
            return None
        f = float(self.ctl.frequency_at(block.index + block.n - self.ctl.latency))
        piece = profile.piece(f)
        if math.isnan(piece.alarm_db) and math.isnan(piece.abort_db):
            return None
        lim = self.fam.ctx.safety.limits
        return piece.bands(lim.alarm_band_db, lim.abort_band_db)

    def end(self, at_index: int) -> None:
        if self._search is not None:
            self._search.finish()
        if self.program.sweep is not None:
            if self._holding:  # held to the segment's end: it ends where it held
                self.ctl.resume_sweep(at_index)
                self._holding = False
            self.ctl.end_sweep(at_index)

    def after(self) -> None:
        if self.program.kind != "check":
            return
        verdict = self.ctl.check_verdict()
        self.fam.ctx.event("loop_check", verdict.message, ok=verdict.ok,
                           gain_g_per_v=verdict.gain / STANDARD_GRAVITY, ratio=verdict.ratio)
        if not verdict.ok:
            raise RunAbortError(f"loop check failed: {verdict.message}", code="loop_check")
        self.fam.guard(self.fam.ctx.w)

    def on_gap(self, at_index: int) -> None:
        self.fam.guard(at_index)
