"""Amplitude and phase of a signal at a known frequency and its harmonics, by least squares.

The fit of ``x(t) = c0 + sum_k [a_k cos(k W t) + b_k sin(k W t)]`` over a record is exact for a
periodic signal whatever the record length (no leakage, no window), which is what a steady
state sampled at a coerced rate such as 4266.67 S/s needs: a whole number of drive cycles is
rarely a whole number of samples.

Convention: ``x ~ offset + sum_k amplitude_k cos(k W t + phase_k)``, t = index / rate from the
run's start.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class HarmonicFit:
    """Result of :func:`fit_harmonics`.

    Attributes
    ----------
    frequency_hz : float
        The fundamental.
    offset : float
        Mean (the c0 term), in the signal's unit.
    amplitudes, phases : ndarray, shape (n_harmonics,)
        Amplitude (signal unit) and phase (rad) of harmonics 1..n_harmonics.
    residual_rms : float
        RMS of what the harmonics do not explain.
    rms : float
        RMS of the signal about its offset.
    """

    frequency_hz: float
    offset: float
    amplitudes: np.ndarray
    phases: np.ndarray
    residual_rms: float
    rms: float

    @property
    def amplitude(self) -> float:
        """Fundamental-harmonic amplitude."""
        return float(self.amplitudes[0])

    @property
    def phase(self) -> float:
        return float(self.phases[0])

    @property
    def phasors(self) -> np.ndarray:
        return self.amplitudes * np.exp(1j * self.phases)

    def harmonic_ratio(self, k: int) -> float:
        """Amplitude of harmonic k relative to the fundamental."""
        a1 = self.amplitudes[0]
        return float(self.amplitudes[k - 1] / a1) if a1 > 0 else math.inf


def harmonics_kept(sample_rate_hz: float, frequency_hz: float, n_harmonics: int) -> int:
    """How many of ``n_harmonics`` lie below Nyquist (at least the fundamental, which must)."""
    if not 0 < frequency_hz < sample_rate_hz / 2:
        raise ValueError(
            f"frequency {frequency_hz:g} Hz outside (0, Nyquist={sample_rate_hz / 2:g} Hz)"
        )
    return max(1, min(n_harmonics, math.ceil(sample_rate_hz / 2 / frequency_hz) - 1))


def design_matrix(t: np.ndarray, w: float, n_harmonics: int) -> np.ndarray:
    """The columns 1, cos(k W t), sin(k W t) for k = 1..n at the times ``t``. The harmonics
    are the powers of ``exp(j W t)``: two trigonometric calls a sample, not two a harmonic
    (the rounding grows as the harmonic's number, about 1e-15)."""
    z1 = np.exp(1j * w * t)
    out = np.empty((t.size, 2 * n_harmonics + 1))
    out[:, 0] = 1.0
    z = z1
    for k in range(1, n_harmonics + 1):
        out[:, 2 * k - 1] = z.real
        out[:, 2 * k] = z.imag
        z = z * z1
    return out


def fit_harmonics(
    x: np.ndarray,
    sample_rate_hz: float,
    frequency_hz: float,
    *,
    n_harmonics: int = 5,
    first_index: int = 0,
) -> HarmonicFit:
    """Least-squares fit of the offset and ``n_harmonics`` harmonics of ``frequency_hz``.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Samples.
    sample_rate_hz : float
        The actual (coerced) sample rate.
    frequency_hz : float
        The fundamental, below the Nyquist frequency.
    n_harmonics : int
        Harmonics fitted; those at or above Nyquist are dropped.
    first_index : int
        Sample index of ``x[0]`` from the run's start, so phases refer to the run's clock.
    """
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 1 or x.size < 4:
        raise ValueError(f"need a 1-D record of at least 4 samples, got shape {x.shape}")
    n_h = harmonics_kept(sample_rate_hz, frequency_hz, n_harmonics)
    t = (first_index + np.arange(x.size)) / sample_rate_hz
    w = 2.0 * math.pi * frequency_hz
    design = design_matrix(t, w, n_h)
    coef, *_ = np.linalg.lstsq(design, x, rcond=None)
    a = coef[1::2]
    b = coef[2::2]
    amps = np.hypot(a, b)
    phases = np.arctan2(-b, a)
    resid = x - design @ coef
    centred = x - coef[0]
    return HarmonicFit(
        frequency_hz=frequency_hz,
        offset=float(coef[0]),
        amplitudes=amps,
        phases=phases,
        residual_rms=float(np.sqrt(np.mean(resid**2))),
        rms=float(np.sqrt(np.mean(centred**2))),
    )
