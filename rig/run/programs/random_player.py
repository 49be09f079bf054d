"""The random programs' player (:mod:`rig.run.programs.random`): one controller for consecutive
random programs of one reference, its updates published and judged against the alarm and
abort lines."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from analysis.psd import frame_length
from drivers.base import STANDARD_GRAVITY, Role
from rig.control.random import RandomController, RandomSettings, RandomUpdate
from rig.control.sine import ControlState
from rig.run.outcome import RunAbortError
from rig.run.programs.base import DriveProgram, PlayContext, Player
from rig.run.records import ControlUpdate

if TYPE_CHECKING:
    from rig.run.programs.random import RandomProgram

#: Below this share of the expected rms coming back (for the hold time) the loop is open.
OPEN_LOOP_RATIO = 0.1
#: Frames measured since a level change before an update is judged.
SETTLE_FRAMES = 4


class RandomFamily:
    """One random controller for consecutive random programs of one reference."""

    def __init__(self, ctx: PlayContext, program: RandomProgram) -> None:
        s = ctx.settings
        self.ctx = ctx
        self.key = program.key
        self.controller = RandomController(ctx.rate, RandomSettings(
            profile=program.profile, nfft=frame_length(ctx.rate, program.resolution),
            drive_limit_v=s.control.drive_limit_v, clip_sigma=program.clip_sigma,
            averages=program.averages, seed=program.seed), ctx.latency, s.prior_gain)
        self.acc_row = ctx.info.row(Role.BASE_ACCELERATION)
        self.silent = True  # faded out, or not started
        self.alarm = False
        self.beyond_abort_s = 0.0
        self.open_s = 0.0

    @classmethod
    def of(cls, ctx: PlayContext, program: RandomProgram) -> RandomFamily:
        fam = ctx.shared.get("random")
        if fam is None or fam.key != program.key:
            fam = ctx.shared["random"] = cls(ctx, program)
        return fam


class RandomPlayer(Player):
    def __init__(self, program: RandomProgram, family: RandomFamily) -> None:
        self.program = program
        self.fam = family
        self.ctl = family.controller

    @property
    def level(self) -> float:
        return 0.0 if self.fam.silent else self.ctl.peak

    def continues_into(self, program: DriveProgram) -> bool:
        return program.kind == "random" and program.key == self.fam.key

    def begin(self, at_index: int) -> None:
        self.ctl.set_level(self.program.level_db)
        self.fam.silent = False
        self.fam.beyond_abort_s = self.fam.open_s = 0.0

    def block(self, start: int, n: int, t0: float, t1: float) -> np.ndarray:
        return self.ctl.next(n)

    def fade(self):
        ctl, fam = self.ctl, self.fam
        last = [1.0]

        def block(start: int, n: int, fraction: float) -> np.ndarray:
            ramp = last[0] + (fraction - last[0]) * np.arange(1, n + 1) / n
            last[0] = fraction
            if fraction <= 0:
                fam.silent = True
            return ctl.next(n) * ramp

        return block

    def observe(self, block, checks: bool, step: int, segment) -> None:
        fam = self.fam
        playing = segment is not None and segment.program is self.program
        for u in self.ctl.measure(block.data[fam.acc_row], block.index,
                                  equalise=playing and not fam.silent):
            status = self._judge(u, checks and playing)
            ready = u.settled >= SETTLE_FRAMES and u.frames >= max(2, self.program.averages // 2)
            state = ControlState(frequency_hz=0.0, target=u.target_rms, measured=u.measured_rms,
                                 drive=u.drive_rms, gain=math.nan, ready=ready,
                                 saturated=u.saturated)
            fam.ctx.publish(ControlUpdate(u.index, step, segment.label if segment else "",
                                          state, status))

    def on_gap(self, at_index: int) -> None:
        self.ctl.restart_average()

    def _judge(self, u: RandomUpdate, checks: bool) -> str:
        p, fam = self.program, self.fam
        if not checks or u.settled < SETTLE_FRAMES or u.frames < max(2, p.averages // 2):
            return "saturated" if u.saturated else "ok"
        dt = self.ctl.nfft / 2 / self.ctl.rate
        hold = fam.ctx.settings.safety.hold_s
        if u.measured_rms < OPEN_LOOP_RATIO * u.target_rms:
            fam.open_s += dt
            if fam.open_s >= hold:
                raise RunAbortError(
                    f"loop open: {u.drive_rms:.3g} V rms of random drive and "
                    f"{u.measured_rms / STANDARD_GRAVITY:.2g} g rms measured against "
                    f"{u.target_rms / STANDARD_GRAVITY:.2g} g rms expected for "
                    f"{fam.open_s:.2f} s", code="open_loop")
        else:
            fam.open_s = 0.0
        dev = u.deviation_db
        finite = np.isfinite(dev)
        lines = int(dev.size)
        beyond_alarm = int(np.count_nonzero(~finite | (np.abs(dev) > p.alarm_db)))
        beyond_abort = int(np.count_nonzero(~finite | (np.abs(dev) > p.abort_db)))
        rms_err = u.rms_error_db
        status = "ok"
        if p.level_db == 0.0 and (beyond_abort > p.abort_fraction * lines or
                                  abs(rms_err) > p.rms_abort_db):
            fam.beyond_abort_s += dt
            if fam.beyond_abort_s >= hold:
                raise RunAbortError(
                    f"out of tolerance: {beyond_abort} of {lines} lines beyond the abort lines "
                    f"(+-{p.abort_db:g} dB; at most {p.abort_fraction:.0%}), rms "
                    f"{rms_err:+.1f} dB (abort +-{p.rms_abort_db:g} dB) for "
                    f"{fam.beyond_abort_s:.2f} s", code="tolerance")
        else:
            fam.beyond_abort_s = 0.0
        if beyond_alarm or abs(rms_err) > p.rms_alarm_db:
            status = "alarm"
            if not fam.alarm:
                fam.alarm = True
                worst = int(np.nanargmax(np.abs(np.where(finite, dev, np.inf))))
                f_worst = float(self.ctl.frequencies[self.ctl.band][worst])
                fam.ctx.event("alarm", f"alarm: {beyond_alarm} of {lines} lines beyond the "
                              f"alarm lines (+-{p.alarm_db:g} dB; worst {dev[worst]:+.1f} dB "
                              f"at {f_worst:.1f} Hz), rms {rms_err:+.1f} dB")
        else:
            fam.alarm = False
        if u.saturated:
            status = "saturated"
        return status
