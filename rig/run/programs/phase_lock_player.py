"""The player of ``phase_lock`` (:mod:`rig.run.programs.phase_lock`): the sine controller of the
run holds the level along a :class:`~rig.control.frequency_path.FrequencyPath`, and a
:class:`~rig.control.phase_lock.PhaseLoop` sets that path's frequency block by block from the
phase it measures."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import replace

import numpy as np

from rig.control.beam_phasors import BeamPhasors
from rig.control.frequency_path import FrequencyPath
from rig.control.phase_lock import PhaseLoop, displacement_phase
from rig.run.outcome import RunAbortError
from rig.run.programs.base import DriveProgram, PlayContext, Player
from rig.run.programs.sine_player import SINE_KINDS, SineFamily
from rig.run.records import ControlUpdate

#: Below these amplitudes (m/s^2, m/s) the phase is not measured (noise).
MIN_ACCELERATION, MIN_VELOCITY = 0.005, 1e-5
#: The level is settled when the controller's error stays within this (dB).
LEVEL_SETTLED_DB = 0.25
#: The share of a level step's predicted frequency change fed forward: the secant over-predicts
#: a backbone that flattens, and beyond the resonance of a hardening mode lies its fold (the
#: response would jump down), so the frequency comes from below and the loop does the rest.
LEVEL_STEP_SHARE = 0.75


class LockFamily:
    """The loop, its frequency path and its trackers, shared by a step's phase_lock segments."""

    def __init__(self, ctx: PlayContext, program, sine: SineFamily, at_index: int) -> None:
        ctl = sine.controller
        start = program.frequency
        if program.from_search:
            from rig.run.programs.resonance_search import KEY

            start = ctx.shared.pop(KEY, start)  # one search, one lock
        if start != ctl.frequency_hz or ctl.sweeping:
            ctl.set_frequency(start, at_index)
            sine.guard(at_index)
        self.path = FrequencyPath(ctl.frequency_hz, min(program.f_min, ctl.frequency_hz))
        ctl.start_sweep(self.path, at_index)
        sine.guard(at_index)  # the level's tracker starts afresh along the path
        self.loop = PhaseLoop(program.settings(), ctl.frequency_hz)
        #: settled points: (target rad, level m/s^2, frequency Hz)
        self.points: list[tuple[float, float, float]] = []
        self.shifts: dict[float, float] = {}  # the model's backbone shift (Hz) at a level
        self.phasors = BeamPhasors(ctx.info, program.cycles, self.path.f_lowest, ctx.rate)

    @classmethod
    def of(cls, ctx: PlayContext, program, sine: SineFamily, at_index: int) -> LockFamily:
        fam = ctx.shared.get("phase_lock")
        if fam is None or sine.controller.sweep_law is not fam.path:
            fam = ctx.shared["phase_lock"] = cls(ctx, program, sine, at_index)
        fam.loop.settings = program.settings()
        return fam


class PhaseLockPlayer(Player):
    def __init__(self, program, ctx: PlayContext) -> None:
        self.program = program
        self.ctx = ctx
        self.sine = SineFamily.of(ctx)
        self.ctl = self.sine.controller
        self.lock: LockFamily | None = None
        self._history: deque = deque()  # (input index, |error| rad, |V| m/s, level error dB)
        self._settled = False
        self._alarmed = False
        self._ever_locked = False
        self.stop_step = ""
        self._begin_w = 0
        self._step_hz = 0.0  # a level step's predicted frequency change
        self._expected = self._fed = 0.0

    @property
    def level(self) -> float:
        return self.ctl.amplitude

    def continues_into(self, program: DriveProgram) -> bool:
        if program.kind == "phase_lock":
            return True
        return program.kind in SINE_KINDS and program.frequency_hz == self.ctl.frequency_hz

    def begin(self, at_index: int) -> None:
        self._begin_w = at_index
        self.lock = LockFamily.of(self.ctx, self.program, self.sine, at_index)
        self.lock.loop.retarget(self.program.phase, self._predicted())
        e = self.program.envelope
        self._step_hz = self._level_step() if e.shape == "ramp" and e.a != e.b else 0.0
        self._expected, self._fed = e.a, 0.0  # the amplitude expected (as a level), Hz fed
        self._ever_locked = self.lock.loop.locked
        if self.sine.limiter is not None:
            self.sine.limiter.restart(self.ctl)

    def _predicted(self) -> float:
        """The frequency change (Hz) a new phase target needs, predicted: the secant through
        the last two settled points, else the linear mode's slope ``df/dphi = -1 / (2 pi tau
        sin^2 phi)`` at the mean phase (at most a tenth of the frequency either way)."""
        loop, p = self.lock.loop, self.program
        d = p.phase - loop.goal
        if d == 0:
            return 0.0
        pts = [(ph, f) for ph, _, f in self.lock.points]
        if len(pts) >= 2 and pts[-1][0] != pts[-2][0]:
            (p0, f0), (p1, f1) = pts[-2], pts[-1]
            slope = (f1 - f0) / (p1 - p0)
        elif p.mode_time_s > 0:
            mid = 0.5 * (p.phase + loop.goal)
            slope = -1.0 / (2 * math.pi * p.mode_time_s * max(math.sin(mid) ** 2, 1e-3))
        else:
            return 0.0
        cap = 0.1 * loop.frequency_hz
        return float(np.clip(slope * d, -cap, cap))

    def _level_step(self) -> float:
        """The frequency change (Hz) this segment's level step needs at its phase, predicted
        (a backbone's continuation): the secant through the last two settled points at this
        phase in the level's square (a backbone bends as the amplitude squared), else the
        model's bend from the last point; 0 with none. :data:`LEVEL_STEP_SHARE` of it."""
        p, fam = self.program, self.lock
        here = [(a, f) for ph, a, f in fam.points if ph == p.phase]
        if not here or here[-1][0] == self.program.envelope.end:
            return 0.0
        a1, f1 = here[-1]
        new = self.program.envelope.end
        if len(here) >= 2 and here[-2][0] != a1:
            a0, f0 = here[-2]
            guess = (f1 - f0) / (a1 * a1 - a0 * a0) * (new * new - a1 * a1)
        else:
            guess = p.backbone_shift_hz - fam.shifts.get(a1, p.backbone_shift_hz)
        cap = 0.1 * fam.loop.frequency_hz
        return float(np.clip(LEVEL_STEP_SHARE * guess, -cap, cap))

    def _feed_forward(self, t: float, dt: float) -> None:
        """Move the loop's integrator along the predicted level step as the amplitude is
        expected to follow the level (a first-order lag of the mode's decay time): open loop,
        so that it cannot oscillate with the loop; the loop corrects what it misses."""
        e, tau = self.program.envelope, max(self.program.mode_time_s, 1e-3)
        x = self._expected
        x += (e.at(t) - x) * min(1.0, dt / tau)
        self._expected = x
        a0, a1 = e.a, e.b
        share = (x * x - a0 * a0) / (a1 * a1 - a0 * a0)
        feed = self._step_hz * min(max(share, 0.0), 1.5)
        self.lock.loop.shift(feed - self._fed)
        self._fed = feed

    def block(self, start: int, n: int, t0: float, t1: float) -> np.ndarray:
        ctl, p = self.ctl, self.program
        self.lock.path.set(ctl.sweep_time(start), self.lock.loop.frequency_hz)
        lo, hi = self.sine.targets(p.envelope.at(t0), p.envelope.at(t1), start, n)
        return ctl.drive_block(start, n, lo, hi)

    def fade(self):
        return self.sine.fade()

    def done(self) -> bool:
        return self.program.until == "settled" and self._settled

    def _phase(self, block) -> tuple[float, float, float]:
        """(phase rad or nan, |V| m/s, frequency Hz) of this input block's window."""
        f, a, v = self.lock.phasors.update(self.ctl, block)
        if a is None:
            return math.nan, math.nan, f
        if abs(a) < MIN_ACCELERATION or abs(v) < MIN_VELOCITY:
            return math.nan, abs(v), f
        return displacement_phase(a, v), abs(v), f

    def observe(self, block, checks: bool, step: int, segment) -> None:
        ctl, sine, p = self.ctl, self.sine, self.program
        state = sine.measure(block)
        phase, vel, f_meas = self._phase(block)
        loop = self.lock.loop
        locked = loop.locked
        if segment is not None and not math.isnan(phase):
            if self._step_hz:
                self._feed_forward((block.index + block.n - self._begin_w) / ctl.rate,
                                   block.n / ctl.rate)
            ls = loop.update(phase, block.n / ctl.rate)
            locked = ls.locked
            self._ever_locked |= locked
            self._note(block.index, abs(ls.error), vel, state.error_db)
            judged = checks and p.judged
            if judged and ls.alarm and not self._alarmed:
                self.ctx.event("alarm", f"phase lock: error {math.degrees(ls.error):+.1f} deg, "
                               f"beyond +-{math.degrees(loop.settings.lock_band):g} deg at "
                               f"{f_meas:.4g} Hz")
            self._alarmed = ls.alarm
            if judged and ls.lost:
                raise RunAbortError(
                    f"loss of phase lock: error {math.degrees(ls.error):+.1f} deg beyond "
                    f"+-{math.degrees(loop.settings.lock_band):g} deg for "
                    f"{loop.settings.loss_hold_s:g} s at {f_meas:.4g} Hz", code="phase_lock")
            if p.stop_velocity > 0 and locked and vel >= p.stop_velocity and not self.stop_step:
                self.stop_step = (f"the response reached {vel * 1e3:.4g} mm/s (stop at "
                                  f"{p.stop_velocity * 1e3:.4g} mm/s)")
        state, status = sine.judge(state, block, checks, segment is not None)
        state = replace(state, frequency_hz=f_meas)
        self.ctx.publish(ControlUpdate(
            block.index, step, segment.label if segment is not None else "", state, status,
            *sine.limit_fields(), phase=phase, phase_target=loop.target, locked=locked,
            **sine.channel_fields()))

    def _note(self, index: int, error: float, vel: float, level_db: float) -> None:
        """Keep the settle window's history; settled when all of it is within bounds."""
        p = self.program
        hist = self._history
        hist.append((index, error, vel, level_db))
        span = round(p.settle_cycles * self.ctl.rate / self.lock.loop.frequency_hz)
        while len(hist) > 1 and hist[0][0] < index - span:
            hist.popleft()
        if hist[-1][0] - hist[0][0] < span - self.ctx.block_size or not self.lock.loop.locked:
            self._settled = False
            return
        errs = [h[1] for h in hist]
        vels = [h[2] for h in hist]
        levels = [h[3] for h in hist]
        half = len(vels) // 2
        first, second = sum(vels[:half]) / max(half, 1), sum(vels[half:]) / (len(vels) - half)
        mean = 0.5 * (first + second)
        self._settled = (max(errs) <= p.settle_band and mean > 0
                         and abs(second - first) <= p.settle_tolerance * mean
                         and all(abs(x) <= LEVEL_SETTLED_DB for x in levels
                                 if not math.isnan(x)))

    def end(self, at_index: int) -> None:
        if self.program.until == "settled" and not self._ever_locked:
            raise RunAbortError(
                f"phase lock not found: the phase did not come within "
                f"+-{math.degrees(self.lock.loop.settings.lock_band):g} deg of "
                f"{math.degrees(self.program.phase):.4g} deg between {self.program.f_min:g} and "
                f"{self.program.f_max:g} Hz", code="phase_lock")
        if self.program.until == "settled" and self._settled:
            level = self.program.envelope.end
            self.lock.points.append((self.program.phase, level, self.lock.loop.frequency_hz))
            self.lock.shifts[level] = self.program.backbone_shift_hz
        if self.program.until == "settled" and not self._settled:
                self.ctx.event("not_settled", f"{self.program.describe()}: the response had not "
                           f"settled after {(at_index - self._begin_w) / self.ctl.rate:.3g} s; "
                           f"the next segment starts as it is")

    def on_gap(self, at_index: int) -> None:
        self.sine.guard(at_index)
        self._history.clear()
        self._settled = False
