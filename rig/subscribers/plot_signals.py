"""The ``/signals`` topic: the signals a person plots, derived from the raw blocks as they come.

Foxglove's Plot panel draws one value per message against time, so ``/raw`` (one message per
block of 256 samples) cannot be plotted sample by sample. This stream carries, for every 16th
sample, the base acceleration (g), the beam velocity (mm/s) and displacement (mm) as the
vibrometer measures them, and the drive (V) at that sample, all four through the same causal
100 Hz low-pass (so they share its delay, about 3 ms at 16 Hz). It is for looking at; the
analysis reads ``/raw``.

A block's scaling, filtering, decimation and log times are one compiled call
(:func:`_block_samples`), its wire records another (:func:`analysis.wire._signals_records`): as
a dozen numpy calls they were about 50 us of every block, a fifth of a simulated run's time. The
tests compare it with the two parts it is made of, :class:`~analysis.filters.StreamingLowpass`
and :class:`~analysis.wire.SignalsWire`, each tested against scipy and protobuf.
"""

from __future__ import annotations

import numba
import numpy as np

from analysis.filters import StreamingLowpass, _sosfilt_rows
from analysis.log_messages import signals_fields
from analysis.logformat import SIGNALS_DECIMATION
from analysis.wire import SignalsWire, _signals_records
from drivers.base import STANDARD_GRAVITY, Role

#: (role, message field, scale from SI)
FIELDS = ((Role.BASE_ACCELERATION, "base_acceleration_g", 1.0 / STANDARD_GRAVITY),
          (Role.BEAM_VELOCITY, "beam_velocity_mm_s", 1e3),
          (Role.BEAM_DISPLACEMENT, "beam_displacement_mm", 1e3))


class PlotSignals:
    """Turns input and drive blocks into ``Signals`` messages and their log times.

    Parameters
    ----------
    sample_rate_hz : the inputs' rate
    roles : the role of each input row
    start_ns : the log time of sample 0 (a message's log time is its own sample's)
    """

    def __init__(self, sample_rate_hz: float, roles: list[str], start_ns: int = 0,
                 extra: tuple[tuple[int, str, float], ...] = ()):
        self._rate = float(sample_rate_hz)
        self._start_ns = int(start_ns)
        fields = signals_fields(tuple(name for _, name, _ in extra))
        rows = [(roles.index(role), name, scale) for role, name, scale in FIELDS
                if role in roles] + list(extra)
        self._rows = sorted(rows, key=lambda row: fields[row[1]])
        self._row_index = np.array([r for r, _, _ in self._rows], np.int64)
        self._scale = np.array([s for _, _, s in self._rows], np.float64)
        self._wire = SignalsWire([name for _, name, _ in self._rows] + ["drive_v"], fields)
        # the compiled call writes the rows in their order and the drive last: their field
        # numbers in that order (a further channel's field, 6 on, then comes before drive_v's
        # 5 on the wire, which protobuf decoders read in any order)
        self._numbers = np.array([fields[name] for _, name, _ in self._rows] +
                                 [fields["drive_v"]], np.int64)
        self._filter = StreamingLowpass(sample_rate_hz, channels=len(self._rows) + 1)
        self._drive = np.zeros(0, np.float32)
        self._drive_first = 0
        self._x = np.empty((len(self._rows) + 1, 0))
        self._out = np.empty((0, self._wire.record_size), np.uint8)
        self._times = np.empty(0, np.int64)
        self._t = np.empty(0)
        self._values = np.empty((len(self._rows) + 1, 0))
        # the compiled call is loaded (or compiled) now, not on a run's first block
        self._call(0, np.zeros((len(roles), 1)), self._filter.state.copy())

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

    def block(self, index: int, data: np.ndarray) -> tuple[list[int], list[bytes]]:
        """The block's plotted samples: their log times (ns) and their messages."""
        n = data.shape[1]
        lo = index - self._drive_first
        m = self._call(index, data, self._filter.state)
        self._drive = self._drive[max(lo + n, 0):]  # what later blocks still need
        self._drive_first = index + n if lo + n >= 0 else self._drive_first
        raw, size = self._out[:m].tobytes(), self._wire.record_size
        return self._times[:m].tolist(), [raw[k:k + size] for k in range(0, len(raw), size)]

    def _call(self, index: int, data: np.ndarray, state: np.ndarray) -> int:
        n = data.shape[1]
        if self._x.shape[1] != n:
            m = n // SIGNALS_DECIMATION + 1
            self._x = np.empty((len(self._rows) + 1, n))
            self._out = np.empty((m, self._wire.record_size), np.uint8)
            self._times = np.empty(m, np.int64)
            self._t = np.empty(m)
            self._values = np.empty((len(self._rows) + 1, m))
        if data.dtype != np.float64 or not data.flags.c_contiguous:
            data = np.ascontiguousarray(data, dtype=np.float64)
        m = _block_samples(data, self._row_index, self._scale, self._drive,
                           index - self._drive_first, self._filter.sos, state, index,
                           SIGNALS_DECIMATION, self._rate, self._start_ns, self._x, self._t,
                           self._values, self._times)
        # the records: their bytes viewed here, not in compiled code (see analysis.wire)
        t = np.ascontiguousarray(self._t[:m], "<f8")
        values = np.ascontiguousarray(self._values[:, :m], "<f4")
        _signals_records(t.view(np.uint8), values.view(np.uint8), self._numbers, self._out[:m])
        return m


@numba.njit(cache=True)
def _block_samples(data, rows, scale, drive, lo, sos, state, index, decimation, rate, start_ns,
                   x, t_s, values, times):  # pragma: no cover - compiled
    """Scale the ``rows`` of ``data`` (c, n) and add the drive from ``drive[lo]`` (zeros
    where it has none) as the last row of ``x``; low-pass all of them (``state`` carried);
    put every ``decimation``-th sample's time (s) into ``t_s``, its values into the columns
    of ``values`` and its log time (``start_ns + rint(i * 1e9 / rate)``, the encoder's integer
    rule) into ``times``; return their count. ``x``: (c + 1, n) scratch. The arithmetic of the
    streaming low-pass, in its order (the tests compare them)."""
    c = rows.shape[0]
    n = data.shape[1]
    for i in range(c):
        s = scale[i]
        for k in range(n):
            x[i, k] = data[rows[i], k] * s
    for k in range(n):
        j = lo + k
        x[c, k] = drive[j] if 0 <= j < drive.shape[0] else 0.0
    _sosfilt_rows(sos, x, state)
    first = (-index) % decimation
    m = (n - first + decimation - 1) // decimation if n > first else 0
    for q in range(m):
        k = first + q * decimation
        at = index + k
        t_s[q] = at / rate
        times[q] = start_ns + np.int64(np.rint(at * 1e9 / rate))
        for i in range(c + 1):
            values[i, q] = x[i, k]
    return m
