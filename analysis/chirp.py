"""Sine sweeps in frequency: the sweep law, and the tracking filter that reads them.

A sweep goes from ``f_start`` to ``f_end`` either logarithmically (``law="log"``, ``rate`` in
octaves per second: ``f(t) = f_start 2^(s r t)`` with ``s = +-1``) or linearly (``"linear"``,
``rate`` in Hz/s: ``f(t) = f_start + s r t``). Its phase is the closed form of the integral of
``f``, so the synthesised drive is phase-continuous and neither drifts nor depends on how the
run is cut into blocks.

The tracking filter demodulates a signal against the sweep's own phase and low-passes the
product with a zero-phase Butterworth filter of the given bandwidth: the complex amplitude of
the signal's component at the instantaneous drive frequency, sample by sample. Harmonics,
offsets and noise fall outside the bandwidth. Two signals' estimates divided give their transfer
function at each instant, whatever the reference's own phase.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

LAWS = ("log", "linear")
#: Order of the tracking filter's Butterworth low-pass (applied forwards and backwards).
TRACKING_ORDER = 4


@dataclass(frozen=True)
class SweepLaw:
    """One monotonic sweep: from ``f_start`` to ``f_end`` (Hz) at ``rate`` (oct/s or Hz/s)."""

    law: str
    f_start: float
    f_end: float
    rate: float

    def __post_init__(self) -> None:
        if self.law not in LAWS:
            raise ValueError(f"sweep law must be one of {LAWS}, got {self.law!r}")
        if not (self.f_start > 0 and self.f_end > 0 and self.rate > 0):
            raise ValueError("a sweep needs positive frequencies and a positive rate")
        if self.f_start == self.f_end:
            raise ValueError("a sweep's start and end frequencies must differ")

    @property
    def sign(self) -> float:
        return 1.0 if self.f_end > self.f_start else -1.0

    @property
    def direction(self) -> str:
        return "up" if self.sign > 0 else "down"

    @property
    def duration_s(self) -> float:
        if self.law == "log":
            return abs(math.log2(self.f_end / self.f_start)) / self.rate
        return abs(self.f_end - self.f_start) / self.rate

    def frequency(self, t):
        """Instantaneous frequency (Hz) at ``t`` s from the sweep's start (held at the ends)."""
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.duration_s)
        if self.law == "log":
            return self.f_start * np.exp2(self.sign * self.rate * t)
        return self.f_start + self.sign * self.rate * t

    def cycles(self, t):
        """Cycles of the sweep from its start to ``t`` s (the integral of the frequency); before
        the start it runs at ``f_start``, after the end at ``f_end`` (negative before 0)."""
        t = np.asarray(t, dtype=float)
        tc = np.clip(t, 0.0, self.duration_s)
        if self.law == "log":
            k = self.sign * self.rate * math.log(2.0)
            c = self.f_start * np.expm1(k * tc) / k
        else:
            c = self.f_start * tc + 0.5 * self.sign * self.rate * tc * tc
        return c + self.f_end * np.maximum(t - self.duration_s, 0.0) + \
            self.f_start * np.minimum(t, 0.0)

    def time_at(self, frequency_hz):
        """When the sweep passes ``frequency_hz`` (s from its start)."""
        f = np.asarray(frequency_hz, dtype=float)
        if self.law == "log":
            return np.log2(f / self.f_start) / (self.sign * self.rate)
        return (f - self.f_start) / (self.sign * self.rate)


def tracking_filter(x: np.ndarray, phase: np.ndarray, sample_rate_hz: float,
                    bandwidth_hz: float) -> np.ndarray:
    """Complex amplitude of ``x`` (shape (n,) or (C, n)) at the reference phase, per sample.

    ``x ~ Re(X(t) e^{j phase})`` with ``X`` varying slowly: the estimate is
    ``2 LP[(x - mean) e^{-j phase}]``, LP a zero-phase Butterworth low-pass of cut-off
    ``bandwidth_hz`` (order :data:`TRACKING_ORDER` each way). The first and last ``2 /
    bandwidth_hz`` seconds carry the filter's start-up and are best left out.
    """
    data = np.atleast_2d(np.asarray(x, dtype=np.float64))
    if not 0 < bandwidth_hz < sample_rate_hz / 4:
        raise ValueError(f"tracking bandwidth {bandwidth_hz!r} Hz out of range")
    base = data - data.mean(axis=1, keepdims=True)
    mixed = base * np.exp(-1j * np.asarray(phase, dtype=np.float64))[None, :]
    from scipy import signal  # here, not at import: planning and `rig check` need the law only

    sos = signal.butter(TRACKING_ORDER, bandwidth_hz, fs=sample_rate_hz, output="sos")
    pad = min(mixed.shape[1] - 1, int(3 * sample_rate_hz / bandwidth_hz))
    est = 2.0 * (signal.sosfiltfilt(sos, mixed.real, axis=1, padlen=pad) +
                 1j * signal.sosfiltfilt(sos, mixed.imag, axis=1, padlen=pad))
    return est[0] if np.ndim(x) == 1 else est


class ReferenceTracker:
    """Streaming complex amplitude of a signal against a reference phase given per sample.

    The controller's measurement during a sweep (and of the response it limits): over the
    latest ``window`` samples, ``2/window sum x_k e^{-j phase_k}``. With the window a whole
    number of the reference's cycles, the offset and the harmonics are rejected as in the
    fixed-frequency :class:`analysis.spectral.Tracker`.

    Parameters
    ----------
    capacity : the longest window it will be asked for, samples
    """

    def __init__(self, capacity: int) -> None:
        self.capacity = max(4, int(capacity))
        self._x = np.zeros(self.capacity)
        self._ref = np.zeros(self.capacity, dtype=np.complex128)
        self._filled = 0
        self.window = 0
        self.phasor = 0j

    def ready(self, window: int) -> bool:
        return self._filled >= window

    def update(self, x: np.ndarray, phase: np.ndarray, window: int) -> complex:
        """Take the next samples and their reference phases; return the latest phasor."""
        m = x.size
        c = self.capacity
        if m >= c:
            self._x[:] = x[-c:]
            self._ref[:] = np.exp(-1j * phase[-c:])
        else:
            self._x[:-m] = self._x[m:]
            self._ref[:-m] = self._ref[m:]
            self._x[-m:] = x
            self._ref[-m:] = np.exp(-1j * phase)
        self._filled = min(c, self._filled + m)
        w = max(4, min(int(window), c))
        self.window = w
        self.phasor = complex(2.0 * (self._x[-w:] @ self._ref[-w:]) / w)
        return self.phasor
