"""The ``/signals`` topic: the signals a person plots, derived from the raw blocks as they come.

Foxglove's Plot panel draws one value per message against time, so ``/raw`` (one message per
block of 256 samples) cannot be plotted sample by sample. This stream carries, for every 16th
sample, the base acceleration (g), the beam velocity (mm/s) and displacement (mm) as the
vibrometer measures them, and the drive (V) at that sample, all four through the same causal
100 Hz low-pass (so they share its delay, about 3 ms at 16 Hz). It is for looking at; the
analysis reads ``/raw``.
"""

from __future__ import annotations

import numpy as np

from analysis.filters import StreamingLowpass
from analysis.log_messages import SIGNALS_FIELDS
from analysis.logformat import SIGNALS_DECIMATION
from analysis.wire import SignalsWire
from drivers.base import STANDARD_GRAVITY, Role

#: (role, message field, scale from SI)
FIELDS = ((Role.BASE_ACCELERATION, "base_acceleration_g", 1.0 / STANDARD_GRAVITY),
          (Role.BEAM_VELOCITY, "beam_velocity_mm_s", 1e3),
          (Role.BEAM_DISPLACEMENT, "beam_displacement_mm", 1e3))


class PlotSignals:
    """Turns input and drive blocks into ``Signals`` messages and their sample indices."""

    def __init__(self, sample_rate_hz: float, roles: list[str]):
        self._rate = sample_rate_hz
        self._rows = sorted(((roles.index(role), name, scale) for role, name, scale in FIELDS
                             if role in roles), key=lambda row: SIGNALS_FIELDS[row[1]])
        self._row_index = [r for r, _, _ in self._rows]
        self._scale = np.array([[s] for _, _, s in self._rows])
        self._wire = SignalsWire([name for _, name, _ in self._rows] + ["drive_v"])  # the
        # rows in its order: drive_v is the last field
        self._scratch = np.empty((len(self._rows) + 1, 0))
        self._filter = StreamingLowpass(sample_rate_hz, channels=len(self._rows) + 1)
        self._drive = np.zeros(0, np.float32)
        self._drive_first = 0

    def drive(self, index: int, samples: np.ndarray) -> None:
        """Keep the drive written ahead, from the oldest sample an input block can still ask."""
        if self._drive.size == 0:
            self._drive_first = index
        end = self._drive_first + self._drive.size
        if index > end:  # a gap: zeros (the output held at 0 V)
            self._drive = np.concatenate([self._drive, np.zeros(index - end, np.float32)])
        elif index < end:
            samples = samples[end - index:]
        self._drive = np.concatenate([self._drive, samples.astype(np.float32)])

    def block(self, index: int, data: np.ndarray) -> tuple[np.ndarray, list[bytes]]:
        """The block's plotted samples: their sample indices and their messages."""
        n = data.shape[1]
        x = self._scratch
        if x.shape[1] != n:
            x = self._scratch = np.empty((len(self._rows) + 1, n))
        np.multiply(data[self._row_index], self._scale, out=x[:-1])
        lo = index - self._drive_first
        x[-1] = 0.0
        if 0 <= lo < self._drive.size:
            part = self._drive[lo:lo + n]
            x[-1, :part.size] = part
        self._drive = self._drive[max(lo + n, 0):]  # what later blocks still need
        self._drive_first = index + n if lo + n >= 0 else self._drive_first
        y = self._filter.filter(x)
        first = (-index) % SIGNALS_DECIMATION
        y = y[:, first::SIGNALS_DECIMATION]
        at = np.arange(index + first, index + n, SIGNALS_DECIMATION)
        return at, self._wire.encode(at / self._rate, y)
