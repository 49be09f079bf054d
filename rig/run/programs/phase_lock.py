"""``phase_lock``: a sine whose frequency a phase-locked loop moves
(:mod:`rig.control.phase_lock`), while the sine controller holds the base acceleration's
amplitude on its envelope as in ``control``.

The loop holds the phase of the beam's displacement against the modal force at ``phase`` (rad;
``-pi/2``: phase resonance). Consecutive ``phase_lock`` segments of a step share one loop and one
frequency path: the frequency, its integrator and the drive's phase carry from one to the next,
only the phase target and the envelope change. The step's first ``phase_lock`` segment starts at
the frequency the drive has (a ``control`` segment before it, at ``frequency``, has ramped the
level up there), or with ``from_search`` at the frequency a resonance search before it found
(:mod:`rig.run.programs.resonance_search`; at ``frequency`` if it found none).

A segment with ``until="settled"`` ends as soon as the lock holds and the response has settled
(over ``settle_cycles`` drive cycles: the phase error within ``settle_band``, the velocity
amplitude's mean over the second half within ``settle_tolerance`` of the first half's, a drift
and not the noise, and the level within 0.25 dB), at the latest after its
duration; the engine logs a ``segment_done`` event where it ended. One that never locked ends
the run (``aborted``, code ``phase_lock``). ``stop_velocity`` (m/s, 0: none) ends the step's
remaining segments once the locked response reaches it (a backbone's stop criterion). A
segment with ``judged=False`` (the ramp down) keeps the lock but raises no alarm on its error.
A new phase target is approached at ``phase_rate`` rather than stepped. A settle whose level
steps predicts the frequency it needs (a backbone's continuation): the secant through the last
two settled points in the square of the level, else the model's ``backbone_shift_hz``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from drivers.base import STANDARD_GRAVITY
from rig.run.programs.base import DriveProgram, Peaks, PlayContext, Player
from rig.run.programs.envelope import Envelope

#: The frequencies the planner checks a phase-locked segment's drive at.
CHECK_POINTS = 32


@dataclass(frozen=True)
class PhaseLock(DriveProgram):
    """See the module docstring. SI units: Hz, rad, s, m/s^2 (the envelope), m/s."""

    kind: ClassVar[str] = "phase_lock"
    closed_loop: ClassVar[bool] = True

    frequency: float
    envelope: Envelope
    phase: float
    f_min: float
    f_max: float
    kp_hz_per_rad: float
    ti_s: float
    rate_hz_s: float = 2.0
    lock_band: float = math.radians(10.0)
    lock_time_s: float = 0.25
    loss_hold_s: float = 1.0
    cycles: int = 2
    until: str = ""
    settle_band: float = math.radians(0.5)
    settle_tolerance: float = 0.003
    settle_cycles: int = 16
    stop_velocity: float = 0.0
    #: the mode's decay time (s), for the predictor of a phase step (0: no predictor)
    mode_time_s: float = 0.0
    #: whether a phase error is judged (alarm, loss of lock); not while the level ramps to 0
    judged: bool = True
    #: how fast a new target is approached (rad/s)
    phase_rate: float = math.radians(10.0)
    #: the model's backbone: how far (Hz) the phase resonance sits above the linear one at the
    #: segment's final level (the predictor of a level step)
    backbone_shift_hz: float = 0.0
    #: start at the frequency a resonance search before it found (else at ``frequency``)
    from_search: bool = False

    @property
    def frequency_hz(self) -> float:
        return self.frequency

    def peaks(self, prior_gain) -> Peaks:
        a = self.envelope.peak
        fs = np.geomspace(self.f_min, self.f_max, CHECK_POINTS)
        return Peaks(max(a / prior_gain(f) for f in fs), a)

    def settings(self):
        from rig.control.phase_lock import PhaseLockSettings

        return PhaseLockSettings(self.kp_hz_per_rad, self.ti_s, self.f_min, self.f_max,
                                 self.rate_hz_s, self.lock_band, self.lock_time_s,
                                 self.loss_hold_s, self.cycles, self.phase_rate)

    @classmethod
    def from_fields(cls, fields) -> DriveProgram:
        f = dict(fields)
        f["envelope"] = Envelope(**f["envelope"])
        return cls(**f)

    def describe(self) -> str:
        e = self.envelope
        return (f"phase_lock {math.degrees(self.phase):.4g} deg from {self.frequency:g} Hz "
                f"({self.f_min:g}-{self.f_max:g} Hz) {e.shape} {e.peak / STANDARD_GRAVITY:.3g} g")

    def player(self, ctx: PlayContext, label: str, previous: Player | None) -> Player:
        from rig.run.programs.phase_lock_player import PhaseLockPlayer

        return PhaseLockPlayer(self, ctx)
