""":func:`analysis.harmonics.fit_harmonics` of a record given a piece at a time.

The least-squares fit of the offset and the harmonics depends on the record only through the
sums ``A^T A``, ``A^T x``, ``x^T x``, ``sum x`` and the count (``A`` the design matrix of the
offset, cosines and sines at each sample's time on the run's clock), and each sum is the sum
of its pieces'. :class:`HarmonicSums` adds a piece's sums and solves the normal equations at
the end: the same fit as the whole record's (``tests/analysis/test_harmonic_sums.py`` holds it
to 1e-9 of the whole record's), in memory of one piece. The residual comes from the sums too
(``x^T x - c^T A^T x``): in double precision that is exact to about 1e-12 of the signal's
power, far below the shares the steady analysis tells apart.
"""

from __future__ import annotations

import math

import numpy as np

from analysis.harmonics import HarmonicFit, _design

#: Samples whose design matrix is made at once (31 columns for 15 harmonics: 1 MB).
CHUNK = 4096


class HarmonicSums:
    """The sums of one fit, added a piece at a time (pieces in any order, each once)."""

    def __init__(self, sample_rate_hz: float, frequency_hz: float, n_harmonics: int) -> None:
        if not 0 < frequency_hz < sample_rate_hz / 2:
            raise ValueError(f"frequency {frequency_hz:g} Hz outside (0, Nyquist="
                             f"{sample_rate_hz / 2:g} Hz)")
        self.rate = float(sample_rate_hz)
        self.frequency_hz = float(frequency_hz)
        # as fit_harmonics: the harmonics at or above Nyquist are dropped
        self.n_h = max(1, min(n_harmonics, math.ceil(sample_rate_hz / 2 / frequency_hz) - 1))
        m = 2 * self.n_h + 1
        self._ata = np.zeros((m, m))
        self._atx = np.zeros(m)
        self._xtx = 0.0
        self._sx = 0.0
        self.count = 0

    def add(self, x: np.ndarray, first_index: int) -> None:
        """A piece of the record: its samples and the sample index of its first."""
        x = np.asarray(x, dtype=np.float64)
        w = 2.0 * math.pi * self.frequency_hz
        for k in range(0, x.size, CHUNK):  # the design matrix of CHUNK samples at a time
            xk = x[k:k + CHUNK]
            a = _design((first_index + k + np.arange(xk.size)) / self.rate, w, self.n_h)
            self._ata += a.T @ a
            self._atx += a.T @ xk
            self._xtx += float(xk @ xk)
            self._sx += float(xk.sum())
            self.count += xk.size

    def fit(self) -> HarmonicFit:
        """The fit of everything added (at least 4 samples)."""
        if self.count < 4:
            raise ValueError(f"need a record of at least 4 samples, got {self.count}")
        coef = np.linalg.solve(self._ata, self._atx)
        a, b = coef[1::2], coef[2::2]
        n, c0 = self.count, float(coef[0])
        residual = max(self._xtx - float(coef @ self._atx), 0.0)
        centred = max(self._xtx - 2.0 * c0 * self._sx + n * c0 * c0, 0.0)
        return HarmonicFit(frequency_hz=self.frequency_hz, offset=c0, amplitudes=np.hypot(a, b),
                           phases=np.arctan2(-b, a), residual_rms=math.sqrt(residual / n),
                           rms=math.sqrt(centred / n))
