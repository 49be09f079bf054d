"""The phasors a phase lock and a resonance search measure, block by block: the base
acceleration's (its AC coupling undone) and the beam's velocity relative to its supports, at
the drive frequency, by the tracking DFT (:class:`analysis.chirp.ReferenceTracker`) over
``cycles`` whole drive cycles at the newest frequency, against the controller's own drive
phase. Pure: what it reads is the input block the engine hands over."""

from __future__ import annotations

import math

import numpy as np

from analysis.chirp import ReferenceTracker
from analysis.steady import relative_phasors
from drivers.base import Role


class BeamPhasors:
    def __init__(self, info, cycles: int, lowest_hz: float, rate: float) -> None:
        self._acc, self._vel = info.row(Role.BASE_ACCELERATION), info.row(Role.BEAM_VELOCITY)
        self._ac_hz = info.channels[self._acc].ac_coupling_hz
        self._lab = info.vibrometer_frame == "lab"
        self.cycles = cycles
        cap = math.ceil(cycles * rate / lowest_hz) + 1
        self._trackers = (ReferenceTracker(cap), ReferenceTracker(cap))
        self.window = 0  # the last window's length, samples

    def update(self, ctl, block) -> tuple[float, complex | None, complex | None]:
        """(the drive frequency at the window's end, Hz; the base acceleration's and the
        beam's relative velocity's phasors, or None while the window fills)."""
        idx = np.arange(block.index, block.index + block.n) - ctl.latency
        f = float(ctl.frequency_at(idx[-1]))
        self.window = round(self.cycles * ctl.rate / f)
        phase = ctl.phase_at(idx)
        ta, tv = self._trackers
        a = ta.update(np.asarray(block.data[self._acc], dtype=np.float64), phase, self.window)
        v = tv.update(np.asarray(block.data[self._vel], dtype=np.float64), phase, self.window)
        if not ta.ready(ta.window):
            return f, None, None
        a, v = relative_phasors(a, v, f, self._ac_hz, self._lab)
        return f, a, v
