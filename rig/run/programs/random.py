"""``random``: band-limited Gaussian random vibration, the base acceleration's PSD held on a
reference profile by the closed-loop controller of :mod:`rig.control.random`, played by
:mod:`rig.run.programs.random_player`.

A random step's segments are programs of this kind at levels below the reference (the
start-up, not recorded) and at 0 dB (the test, recorded); they share one controller for the
step (kept in the play context), so its equalisation carries from one level to the next and a
level step hands the drive over without a fade. Each update (every half frame) the player:

- publishes a control update: target, measured and drive are rms values over the band (m/s^2,
  m/s^2, V) and the frequency is 0 (no single one);
- raises an alarm (an event, once on entering) when a line of the estimate leaves the alarm
  lines (+-``alarm_db`` around the reference), or the rms leaves +-``rms_alarm_db``;
- at the test level aborts (``tolerance``) when more than ``abort_fraction`` of the lines are
  beyond the abort lines (+-``abort_db``), or the rms beyond +-``rms_abort_db``, for the hold
  time; at any level it aborts (``open_loop``) when less than a tenth of the expected rms comes
  back for the hold time.

Its fade scales the random drive that goes on playing linearly to 0 V.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from analysis.psd import Profile
from drivers.base import STANDARD_GRAVITY
from rig.run.programs.base import DriveProgram, Peaks, PlayContext, Player


@dataclass(frozen=True)
class RandomProgram(DriveProgram):
    """The reference (``frequencies`` in Hz, ``levels`` in (m/s^2)^2/Hz at 0 dB) played
    ``level_db`` decibels (PSD) from it; tolerances in dB; ``resolution`` the line spacing
    asked (Hz; the frame is the nearest power of two)."""

    frequencies: tuple[float, ...]
    levels: tuple[float, ...]
    level_db: float = 0.0
    resolution: float = 2.0
    alarm_db: float = 3.0
    abort_db: float = 6.0
    abort_fraction: float = 0.1
    rms_alarm_db: float = 1.0
    rms_abort_db: float = 3.0
    clip_sigma: float = 3.0
    averages: int = 16
    seed: int = 0

    kind: ClassVar[str] = "random"
    closed_loop: ClassVar[bool] = True

    @property
    def profile(self) -> Profile:
        return Profile(tuple(self.frequencies), tuple(self.levels))

    @property
    def key(self) -> tuple:
        """What must agree for two random programs to share one controller."""
        return (tuple(self.frequencies), tuple(self.levels), self.resolution, self.clip_sigma,
                self.averages, self.seed)

    @classmethod
    def from_fields(cls, fields) -> RandomProgram:
        f = dict(fields)
        f["frequencies"], f["levels"] = tuple(f["frequencies"]), tuple(f["levels"])
        return cls(**f)

    def rms(self) -> float:
        """The base acceleration's rms at this level (m/s^2), in closed form."""
        return self.profile.rms() * 10 ** (self.level_db / 20)

    def peaks(self, prior_gain) -> Peaks:
        """The drive is clipped at ``clip_sigma`` rms; the acceleration, the plant's filtering
        of it, is expected at the same crest factor (the safety monitor checks its samples)."""
        prof = self.profile
        lo, hi = prof.band
        f = np.geomspace(lo, hi, 512)
        drive_psd = prof(f) / np.array([prior_gain(x) for x in f]) ** 2
        area = float(np.sum(0.5 * (drive_psd[1:] + drive_psd[:-1]) * np.diff(f)))
        drive_rms = math.sqrt(area) * 10 ** (self.level_db / 20)
        return Peaks(self.clip_sigma * drive_rms, self.clip_sigma * self.rms())

    def describe(self) -> str:
        lo, hi = self.profile.band
        return (f"random {lo:g}-{hi:g} Hz, {self.rms() / STANDARD_GRAVITY:.3g} g rms "
                f"({self.level_db:+g} dB)")

    def player(self, ctx: PlayContext, label: str, previous: Player | None) -> Player:
        from rig.run.programs.random_player import RandomFamily, RandomPlayer

        return RandomPlayer(self, RandomFamily.of(ctx, self))
