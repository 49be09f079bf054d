"""Identification of the motor's losses: viscous eta from a ring-down, eta_a from a sweep.

Ring-down (paper 4.1): a free decay ``x = X e^{-sigma t} cos(omega_d t + phi)``. The
logarithmic decrement over successive peaks gives ``delta = sigma T_d``, the damping ratio
``zeta = delta / sqrt(4 pi^2 + delta^2)``; a least-squares fit of the whole decaying sinusoid
gives sigma, omega_d directly. In eq 4.10 the viscous term is ``eta g'`` with ``' = d/dtau``,
``tau = omega_0 t``, so the decay rate is ``sigma = eta omega_0 / 2``: ``eta = 2 sigma / omega_0``
(equal to 2 zeta when the decay is at omega_0, as for the uncompressed motor).

Aerodynamic factor: the eta_a for which the harmonic-balance curve (stable branches) comes
closest, in the least-squares sense of relative velocity error, to a measured sweep curve.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy import optimize, signal

from analysis.theory import Model, solve


@dataclass(frozen=True)
class RingDown:
    """Result of :func:`ring_down`.

    sigma : decay rate, 1/s (log-decrement estimate); sigma_fit : from the waveform fit
    frequency_hz : damped frequency
    log_decrement : ln(x_i / x_{i+1}) of successive positive peaks (from the fitted slope)
    zeta : damping ratio from the log decrement; zeta_fit : from the fit
    peaks : number of peaks used
    """

    sigma: float
    sigma_fit: float
    frequency_hz: float
    log_decrement: float
    zeta: float
    zeta_fit: float
    peaks: int

    def eta(self, omega0: float, *, fit: bool = True) -> float:
        """eta of eq 4.10, ``2 sigma / omega_0``."""
        return 2.0 * (self.sigma_fit if fit else self.sigma) / omega0


def ring_down(x: np.ndarray, sample_rate_hz: float, *, min_fraction: float = 0.2) -> RingDown:
    """Identify the decay of a free oscillation.

    The decay is taken from its highest peak until the peaks fall below ``min_fraction`` of
    it: near the noise a crest reads high (the largest of several noisy samples), which
    would bias the decay low.
    """
    x = np.asarray(x, dtype=np.float64)
    x = x - x.mean()
    # the dominant frequency sets the least distance between peaks, so noise wiggles near a
    # crest are not taken for peaks
    freqs = np.fft.rfftfreq(x.size, 1.0 / sample_rate_hz)
    spec = np.abs(np.fft.rfft(x * np.hanning(x.size)))
    f_dom = freqs[1 + int(np.argmax(spec[1:]))]
    distance = max(1, int(0.7 * sample_rate_hz / f_dom))
    peaks, _ = signal.find_peaks(x, distance=distance)
    if peaks.size < 4:
        raise ValueError("a ring-down needs at least 4 peaks")
    heights = x[peaks]
    # the decay starts at the highest peak; what comes before it (the record's lead-in) and
    # what has sunk into the noise is left out
    top = int(np.argmax(heights))
    peaks, heights = peaks[top:], heights[top:]
    low = np.nonzero(heights < min_fraction * heights[0])[0]
    if low.size:
        peaks, heights = peaks[: low[0]], heights[: low[0]]
    # refine each peak by a parabola through its three samples
    t_peak = []
    h_peak = []
    for p in peaks:
        if 0 < p < x.size - 1:
            y0, y1, y2 = x[p - 1], x[p], x[p + 1]
            den = y0 - 2 * y1 + y2
            d = 0.5 * (y0 - y2) / den if den != 0 else 0.0
            t_peak.append((p + d) / sample_rate_hz)
            h_peak.append(y1 - 0.25 * (y0 - y2) * d)
    t_peak = np.asarray(t_peak)
    h_peak = np.asarray(h_peak)
    if t_peak.size < 4:
        raise ValueError("a ring-down needs at least 4 clear peaks")
    period = float(np.mean(np.diff(t_peak)))
    # log decrement as the slope of ln(peak) against time, weighted by the peak height: the
    # noise in ln(peak) grows as 1/peak, and an unweighted mean of successive ratios would be
    # ruled by the smallest, noisiest peaks
    slope, _ = np.polyfit(t_peak, np.log(h_peak), 1, w=h_peak)
    sigma = float(-slope)
    delta = sigma * period
    zeta = delta / math.sqrt(4 * math.pi**2 + delta**2)
    # waveform fit over the same span
    i0 = int(round(t_peak[0] * sample_rate_hz))
    i1 = min(x.size, int(t_peak[-1] * sample_rate_hz) + 1)
    t = np.arange(i0, i1) / sample_rate_hz
    wd = 2 * math.pi / period

    def model(tt, amp, s, w, ph, c):
        return amp * np.exp(-s * (tt - t[0])) * np.cos(w * (tt - t[0]) + ph) + c

    ph0 = -wd * (t_peak[0] - t[0])
    amp0 = h_peak[0] * math.exp(sigma * (t_peak[0] - t[0]))
    try:
        popt, _ = optimize.curve_fit(model, t, x[i0:i1], p0=[amp0, sigma, wd, ph0, 0.0],
                                     maxfev=5000)
        sigma_fit, wd_fit = float(popt[1]), float(abs(popt[2]))
    except (RuntimeError, ValueError):
        sigma_fit, wd_fit = sigma, wd
    zeta_fit = sigma_fit / math.hypot(wd_fit, sigma_fit)
    return RingDown(
        sigma=sigma, sigma_fit=sigma_fit, frequency_hz=wd_fit / (2 * math.pi),
        log_decrement=delta, zeta=zeta, zeta_fit=zeta_fit, peaks=int(t_peak.size),
    )


@dataclass(frozen=True)
class AeroFit:
    eta_a: float
    rms_relative_error: float
    points: int


def fit_eta_a(
    model: Model,
    omega: float,
    z: np.ndarray,
    g1_measured: np.ndarray,
    *,
    bounds: tuple[float, float] = (0.0, 10.0),
) -> AeroFit:
    """eta_a whose stable one-term amplitudes best match measured (z, g1) points.

    Each measured point is compared with the stable solution closest to it at its level, so
    coexisting branches (up and down sweeps) are both used.
    """
    z = np.asarray(z, float)
    g1m = np.asarray(g1_measured, float)
    ok = (z > 0) & (g1m > 0)
    z, g1m = z[ok], g1m[ok]
    if z.size < 3:
        raise ValueError("need at least 3 measured points to fit eta_a")

    def cost(eta_a: float) -> float:
        return float(np.mean(_relative_errors(replace(model, eta_a=eta_a), omega, z, g1m) ** 2))

    res = optimize.minimize_scalar(cost, bounds=bounds, method="bounded",
                                   options={"xatol": 1e-4})
    return AeroFit(float(res.x), math.sqrt(cost(res.x)), int(z.size))


def _relative_errors(model: Model, omega: float, z: np.ndarray, g1m: np.ndarray) -> np.ndarray:
    sol = solve(model, z, omega)
    err = np.full(z.size, 1.0)
    st = sol.stable
    for lev, g1 in zip(sol.level[st], sol.g1[st], strict=True):
        e = abs(g1 - g1m[lev]) / g1m[lev]
        if e < err[lev]:
            err[lev] = e
    return err
