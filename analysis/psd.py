"""Power spectral densities for random vibration: reference profiles and their estimates.

A reference profile (:class:`Profile`) is a list of breakpoints in frequency, each with a
one-sided PSD level (SI: (m/s^2)^2/Hz); between two breakpoints the level follows a straight
line on log-log axes (a constant slope in dB/octave), as random-vibration specifications
(IEC 60068-2-64, MIL-STD-810) write them. A breakpoint given as a slope takes its level from
the one before: ``level = previous * (f / f_previous) ** (slope / (10 log10 2))``. Outside the
first and last breakpoints the profile is zero. Its rms is the closed-form integral of those
power laws (:meth:`Profile.rms`).

Estimates (:func:`welch`) are Welch's averaged periodograms (scipy's), with the frequency
resolution and the equivalent degrees of freedom they carry (:func:`welch_dof`): a PSD
estimate with ``nu`` degrees of freedom is a chi-square variable with ``nu`` of them, so its
90% interval is ``nu / chi2(0.95, nu)`` to ``nu / chi2(0.05, nu)`` times the true value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: dB per octave to the exponent of a power law: 10 log10(2) dB is a factor 2 per octave.
DB_PER_OCTAVE_UNIT = 10.0 * math.log10(2.0)
#: Correlation of two Hann windows overlapping by half (Welch 1967; Harris 1978): what the
#: overlap adds to the variance of the average.
HANN_HALF_OVERLAP_CORRELATION = 0.1667


@dataclass(frozen=True)
class Profile:
    """A reference PSD: ``frequencies_hz`` (increasing) and ``levels`` ((m/s^2)^2/Hz, > 0)."""

    frequencies_hz: tuple[float, ...]
    levels: tuple[float, ...]

    def __post_init__(self) -> None:
        f, p = self.frequencies_hz, self.levels
        if len(f) < 2 or len(f) != len(p):
            raise ValueError("a profile needs at least two breakpoints, each with a level")
        if any(not b > a for a, b in zip(f, f[1:], strict=False)) or f[0] <= 0:
            raise ValueError("a profile's frequencies must be positive and increasing")
        if any(not (x > 0 and math.isfinite(x)) for x in p):
            raise ValueError("a profile's levels must be positive and finite")

    @classmethod
    def from_breakpoints(cls, points) -> Profile:
        """From ``(frequency_hz, level, slope_db_per_octave)`` triples, exactly one of level
        and slope given (None for the other); the first must have a level."""
        freqs, levels = [], []
        for i, (f, level, slope) in enumerate(points):
            if (level is None) == (slope is None):
                raise ValueError(f"breakpoint {i + 1}: give a level or a slope (exactly one)")
            if level is None:
                if i == 0:
                    raise ValueError("the first breakpoint needs a level (a slope needs one "
                                     "before it)")
                level = levels[-1] * (f / freqs[-1]) ** (slope / DB_PER_OCTAVE_UNIT)
            freqs.append(float(f))
            levels.append(float(level))
        return cls(tuple(freqs), tuple(levels))

    @property
    def band(self) -> tuple[float, float]:
        return self.frequencies_hz[0], self.frequencies_hz[-1]

    def __call__(self, f) -> np.ndarray:
        """The level at frequencies ``f`` (Hz): log-log interpolation, 0 outside the band."""
        f = np.asarray(f, dtype=float)
        fb = np.log(np.asarray(self.frequencies_hz))
        lb = np.log(np.asarray(self.levels))
        inside = (f >= self.frequencies_hz[0]) & (f <= self.frequencies_hz[-1])
        out = np.zeros_like(f)
        out[inside] = np.exp(np.interp(np.log(f[inside]), fb, lb))
        return out

    def slopes_db_per_octave(self) -> tuple[float, ...]:
        f, p = self.frequencies_hz, self.levels
        return tuple(10 * math.log10(p[i + 1] / p[i]) / math.log2(f[i + 1] / f[i])
                     for i in range(len(f) - 1))

    def rms(self) -> float:
        """The profile's rms (m/s^2): the square root of its integral, in closed form."""
        total = 0.0
        f, p = self.frequencies_hz, self.levels
        for i in range(len(f) - 1):
            f0, f1, p0 = f[i], f[i + 1], p[i]
            m = math.log(p[i + 1] / p0) / math.log(f1 / f0)
            if abs(m + 1.0) < 1e-12:
                total += p0 * f0 * math.log(f1 / f0)
            else:
                total += p0 * f0 / (m + 1.0) * ((f1 / f0) ** (m + 1.0) - 1.0)
        return math.sqrt(total)

    def scaled(self, db: float) -> Profile:
        """The profile ``db`` decibels up (a level in PSD: 10 log10)."""
        k = 10 ** (db / 10)
        return Profile(self.frequencies_hz, tuple(x * k for x in self.levels))


@dataclass(frozen=True)
class PsdEstimate:
    """A Welch estimate: ``frequencies_hz``, one-sided ``psd`` per channel (rows), the
    resolution and the equivalent degrees of freedom of each line."""

    frequencies_hz: np.ndarray
    psd: np.ndarray
    resolution_hz: float
    segments: int
    dof: float

    def interval_db(self, confidence: float = 0.9) -> tuple[float, float]:
        """The chi-square interval of a line's estimate around the true value, dB."""
        from scipy.stats import chi2

        lo_q, hi_q = (1 - confidence) / 2, (1 + confidence) / 2
        nu = self.dof
        return (10 * math.log10(nu / chi2.ppf(hi_q, nu)), 10 * math.log10(nu / chi2.ppf(lo_q, nu)))


def welch_dof(segments: int, correlation: float = HANN_HALF_OVERLAP_CORRELATION) -> float:
    """Equivalent degrees of freedom of a Welch average of ``segments`` half-overlapping
    Hann-windowed periodograms: ``2 K / (1 + 2 c^2 (K - 1) / K)`` (Welch 1967), ``c`` the
    correlation of neighbouring segments."""
    k = segments
    if k < 1:
        return 0.0
    return 2.0 * k / (1.0 + 2.0 * correlation ** 2 * (k - 1) / k)


def welch(x: np.ndarray, rate: float, nfft: int) -> PsdEstimate:
    """Welch's estimate of each row of ``x`` (or of one signal): Hann windows of ``nfft``
    samples overlapping by half, one-sided, density scaling (units^2/Hz)."""
    from scipy.signal import welch as scipy_welch

    x = np.atleast_2d(np.asarray(x, dtype=float))
    if x.shape[1] < nfft:
        raise ValueError(f"{x.shape[1]} samples: fewer than one window of {nfft}")
    f, p = scipy_welch(x, fs=rate, window="hann", nperseg=nfft, noverlap=nfft // 2,
                       detrend="constant", scaling="density", axis=-1)
    k = 1 + (x.shape[1] - nfft) // (nfft // 2)
    return PsdEstimate(f, p, rate / nfft, k, welch_dof(k))


def frame_length(rate: float, resolution_hz: float) -> int:
    """The power-of-two frame whose line spacing ``rate / N`` is nearest ``resolution_hz``."""
    return int(2 ** round(math.log2(rate / resolution_hz)))
