"""The sine programs: what every sine step is made of.

- ``check`` (:class:`SineCheck`): the loop check, open loop at a low level from the prior
  gain; the measured drive-to-acceleration gain must be plausible before anything louder;
- ``control`` (:class:`SineControl`): closed-loop sine control of the base acceleration's
  amplitude on a target envelope (ramps, holds, triangles), optionally along a sweep in
  frequency (:class:`analysis.chirp.SweepLaw`, phase continuous), and then optionally on a
  profile against frequency (:class:`rig.control.sine_profile.SineProfile`);
- ``free`` (:class:`SineFree`): uncontrolled: the drive ramps from the amplitude the segment
  began with as the envelope says (a ring-down's drive-off), then stays off;
- ``open`` (:class:`SineOpen`): open loop at a fixed drive amplitude (``envelope.a`` volts).

All four share one :class:`~rig.control.sine.SineController` for the run (kept in the play
context by :mod:`rig.run.programs.sine_player`, imported only when a run plays one: planning and
``rig check`` load no controller): its phase and its learnt gain carry from the loop check
into the control segments and along a step. A sine player hands the drive over to the next
sine program at the same frequency without a fade; anything else is faded out first by the
engine. Targets are base-acceleration amplitudes in m/s^2 at the drive frequency.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from analysis.chirp import SweepLaw
from drivers.base import STANDARD_GRAVITY
from rig.control.sine_profile import SineProfile
from rig.run.programs.base import DriveProgram, Peaks, PlayContext, Player
from rig.run.programs.envelope import Envelope

#: The sweep frequencies the planner checks a swept segment's drive at.
SWEEP_POINTS = 64


@dataclass(frozen=True)
class _Sine(DriveProgram):
    """Fields every sine program has: its frequency (Hz) and its envelope."""

    frequency: float
    envelope: Envelope

    segment_kind: ClassVar[str] = ""

    @property
    def frequency_hz(self) -> float:
        return self.frequency

    @property
    def sweep(self) -> SweepLaw | None:
        return None

    def frequencies(self) -> np.ndarray:
        """The drive frequencies it passes."""
        return np.array([self.frequency])

    def peaks(self, prior_gain) -> Peaks:
        a = self.envelope.peak
        if self.frequency <= 0:
            return Peaks(0.0, a)
        return Peaks(max(a / prior_gain(f) for f in self.frequencies()), a)

    @classmethod
    def from_fields(cls, fields: dict[str, Any]) -> DriveProgram:
        f = dict(fields)
        f["envelope"] = Envelope(**f["envelope"])
        if f.get("sweep") is not None:
            f["sweep"] = SweepLaw(**f["sweep"])
        if f.get("profile") is not None:
            f["profile"] = SineProfile.from_fields(f["profile"])
        return cls(**f)

    def describe(self) -> str:
        e = self.envelope
        return f"{self.kind} {self.frequency:g} Hz {e.shape} {e.a / STANDARD_GRAVITY:.3g} g"

    def player(self, ctx: PlayContext, label: str, previous: Player | None) -> Player:
        from rig.run.programs.sine_player import SineFamily, SinePlayer

        return SinePlayer(self, SineFamily.of(ctx))


@dataclass(frozen=True)
class SineCheck(_Sine):
    kind: ClassVar[str] = "check"


@dataclass(frozen=True)
class SineControl(_Sine):
    kind: ClassVar[str] = "control"
    closed_loop: ClassVar[bool] = True
    #: a sweep in frequency across the segment (``frequency`` is its start), or None
    sweep: SweepLaw | None = None
    #: the sweep is a resonance search (:mod:`rig.run.programs.resonance_search`)
    search: bool = False
    #: the target against the drive frequency (:class:`rig.control.sine_profile.SineProfile`)
    #: instead of the envelope's level; None: the envelope
    profile: SineProfile | None = None

    def frequencies(self) -> np.ndarray:
        if self.sweep is None:
            return np.array([self.frequency])
        fs = np.geomspace(self.sweep.f_start, self.sweep.f_end, SWEEP_POINTS)
        if self.profile is not None:  # the corners, where the drive peaks
            fs = np.union1d(fs, [f for f in self.profile.crossovers
                                 if min(self.sweep.f_start, self.sweep.f_end) < f <
                                 max(self.sweep.f_start, self.sweep.f_end)])
        return fs

    def target(self, f: float) -> float:
        """The target (m/s^2) at the drive frequency ``f``, before the envelope's shape."""
        return self.envelope.a if self.profile is None else self.profile.acceleration(f)

    def peaks(self, prior_gain) -> Peaks:
        if self.profile is None:
            return super().peaks(prior_gain)
        fs = self.frequencies()
        return Peaks(max(self.target(f) / prior_gain(f) for f in fs),
                     max(self.target(f) for f in fs))


@dataclass(frozen=True)
class SineFree(_Sine):
    kind: ClassVar[str] = "free"


@dataclass(frozen=True)
class SineOpen(_Sine):
    """Open loop at ``envelope.a`` volts (``rig simulate``)."""

    kind: ClassVar[str] = "open"

    def peaks(self, prior_gain) -> Peaks:
        v = self.envelope.a
        return Peaks(v, v * prior_gain(self.frequency) if self.frequency > 0 else 0.0)

    def describe(self) -> str:
        return f"open {self.frequency:g} Hz {self.envelope.a:.3g} V"


SINE_PROGRAMS = (SineCheck, SineControl, SineFree, SineOpen)
