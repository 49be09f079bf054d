""":func:`analysis.harmonics.fit_harmonics` of records given a piece at a time.

The least-squares fit of the offset and the harmonics depends on a record only through the
sums ``A^T A``, ``A^T x``, ``x^T x``, ``sum x`` and the count (``A`` the design matrix of the
offset, cosines and sines at each sample's time on the run's clock), and each sum is the sum
of its pieces'. :class:`HarmonicSums` adds a piece's sums and solves the normal equations at
the end: the same fit as the whole record's (``tests/analysis/test_harmonic_sums.py`` holds it
to 1e-9 of the whole record's), in memory of one piece.

- Several records of the same samples' times (a velocity, a displacement and its low-passed
  velocity; an accelerometer and the further channels) share one design matrix.
- A fit of fewer harmonics is the leading block of the same sums (its columns are the first of
  the design), so one set of sums serves the 15 harmonics of the base motion, the 3 of the
  excitation and the fundamental of a phase.
- The residual comes from the sums too (``x^T x - c^T A^T x``): in double precision that is
  exact to about 1e-12 of the signal's power, far below the shares the steady analysis tells
  apart.
"""

from __future__ import annotations

import math

import numpy as np

from analysis.harmonics import HarmonicFit, design_matrix, harmonics_kept

#: Samples whose design matrix is made at once (31 columns for 15 harmonics: 1 MB).
CHUNK = 4096


class HarmonicSums:
    """The sums of the fits of ``signals`` records sampled at the same times, added a piece at
    a time (pieces in any order, each once)."""

    def __init__(self, sample_rate_hz: float, frequency_hz: float, n_harmonics: int,
                 signals: int = 1) -> None:
        self.rate = float(sample_rate_hz)
        self.frequency_hz = float(frequency_hz)
        self.n_h = harmonics_kept(self.rate, self.frequency_hz, n_harmonics)
        m = 2 * self.n_h + 1
        self._ata = np.zeros((m, m))
        self._atx = np.zeros((m, signals))
        self._xtx = np.zeros(signals)
        self._sx = np.zeros(signals)
        self.count = 0

    def add(self, x: np.ndarray, first_index: int) -> None:
        """A piece of the records, (signals, n) or (n,) for one: their samples and the sample
        index of their first."""
        x = np.atleast_2d(np.asarray(x, dtype=np.float64))
        w = 2.0 * math.pi * self.frequency_hz
        for k in range(0, x.shape[1], CHUNK):
            xk = x[:, k:k + CHUNK]
            a = design_matrix((first_index + k + np.arange(xk.shape[1])) / self.rate, w,
                              self.n_h)
            self._ata += a.T @ a
            self._atx += a.T @ xk.T
            self._xtx += np.einsum("ij,ij->i", xk, xk)
            self._sx += xk.sum(axis=1)
            self.count += xk.shape[1]

    def signal(self, i: int) -> HarmonicSums:
        """The sums of record ``i`` alone."""
        out = HarmonicSums(self.rate, self.frequency_hz, self.n_h)
        out._ata, out._atx = self._ata.copy(), self._atx[:, i:i + 1].copy()
        out._xtx, out._sx = self._xtx[i:i + 1].copy(), self._sx[i:i + 1].copy()
        out.count = self.count
        return out

    def minus(self, other: HarmonicSums) -> HarmonicSums:
        """The sums of the samples added here and not to ``other`` (which took a part of the
        same pieces): the second half of a record from the whole and the first half."""
        out = HarmonicSums(self.rate, self.frequency_hz, self.n_h, self._atx.shape[1])
        out._ata, out._atx = self._ata - other._ata, self._atx - other._atx
        out._xtx, out._sx = self._xtx - other._xtx, self._sx - other._sx
        out.count = self.count - other.count
        return out

    def fit(self, signal: int = 0, n_harmonics: int | None = None) -> HarmonicFit:
        """The fit of everything added to one record (at least 4 samples), of ``n_harmonics``
        (default: all the sums hold)."""
        if self.count < 4:
            raise ValueError(f"need a record of at least 4 samples, got {self.count}")
        m = 2 * (self.n_h if n_harmonics is None else
                 min(harmonics_kept(self.rate, self.frequency_hz, n_harmonics), self.n_h)) + 1
        atx, xtx, sx = self._atx[:m, signal], float(self._xtx[signal]), float(self._sx[signal])
        coef = np.linalg.solve(self._ata[:m, :m], atx)
        a, b = coef[1::2], coef[2::2]
        n, c0 = self.count, float(coef[0])
        residual = max(xtx - float(coef @ atx), 0.0)
        centred = max(xtx - 2.0 * c0 * sx + n * c0 * c0, 0.0)
        return HarmonicFit(frequency_hz=self.frequency_hz, offset=c0, amplitudes=np.hypot(a, b),
                           phases=np.arctan2(-b, a), residual_rms=math.sqrt(residual / n),
                           rms=math.sqrt(centred / n))

