"""A swept sine's response against frequency, by tracking filter, and a linear fit to it.

:func:`swept_response` demodulates the drive and the three inputs of one sweep against the
sweep's own phase (:mod:`analysis.chirp`): at each instant the complex amplitude of the drive
(V), the base acceleration (m/s^2, the accelerometer's AC coupling taken out) and the beam's
velocity and displacement relative to its supports (in the lab frame the base's motion, from
the acceleration phasor, is subtracted: ``V_rel = V - A / (j w)``, ``D_rel = D + A / w^2``).
The inputs are referred to the drive sample that produced them through the AO-to-AI latency
(samples, fractional allowed), so the drive-to-acceleration phase is the shaker's own.

:func:`fit_sdof` fits a single linear mode to the base-acceleration-to-relative-velocity
transfer function, ``H = K j w / (w0^2 - w^2 + j eta w0 w)`` (eq 4.10 linearised: ``eta`` is the
paper's loss factor, twice the damping ratio), by least squares on the complex points within
the resonance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from analysis.chirp import SweepLaw, tracking_filter
from analysis.steady import ac_coupling_response


@dataclass(frozen=True)
class SweptResponse:
    """Phasors against frequency along one sweep (one point per ``step_s``)."""

    direction: str
    frequency_hz: np.ndarray
    t: np.ndarray  # s from the run's start, input clock
    drive: np.ndarray  # V
    acceleration: np.ndarray  # m/s^2
    velocity: np.ndarray  # m/s, relative to the supports
    displacement: np.ndarray  # m, relative to the supports

    @property
    def drive_gain(self) -> np.ndarray:
        """Drive-to-acceleration transfer function, m/s^2 per V."""
        return self.acceleration / self.drive

    @property
    def mobility(self) -> np.ndarray:
        """Base-acceleration-to-relative-velocity transfer function, s."""
        return self.velocity / self.acceleration

    @property
    def transmissibility(self) -> np.ndarray:
        """The beam's absolute displacement over the base's, ``1 + j omega V / A``: the base
        moves ``X_b = -A / omega^2``, the beam relative to it ``X_r = V / (j omega)``, so
        ``(X_b + X_r) / X_b = 1 + j omega V / A``."""
        return 1.0 + 2j * np.pi * self.frequency_hz * self.mobility


def swept_response(law: SweepLaw, drive_index: int, first_index: int, acceleration, velocity,
                   displacement, drive, sample_rate_hz: float, *, latency: float,
                   bandwidth_hz: float, frame: str, ac_coupling_hz: float = 0.0,
                   step_s: float | None = None) -> SweptResponse:
    """The phasors of one sweep. ``drive`` holds the drive samples aligned with the inputs
    (drive index = input index - integer latency); ``latency`` may carry a fraction."""
    rate = sample_rate_hz
    n = np.asarray(acceleration).size
    idx = first_index + np.arange(n)
    lat_int = math.floor(latency)
    # the inputs answer the drive ``latency`` samples earlier
    t_in = (idx - latency - drive_index) / rate
    t_dr = (idx - lat_int - drive_index) / rate
    ph_in = 2 * np.pi * law.cycles(t_in)
    ph_dr = 2 * np.pi * law.cycles(t_dr)
    est = tracking_filter(np.vstack([acceleration, velocity, displacement]), ph_in, rate,
                          bandwidth_hz)
    u = tracking_filter(np.asarray(drive, dtype=np.float64), ph_dr, rate, bandwidth_hz)
    # keep the points where the filter has settled and the sweep is on
    guard = 2.0 / bandwidth_hz
    inside = (t_in >= guard) & (t_in <= law.duration_s - guard) & \
        (idx >= idx[0] + guard * rate) & (idx <= idx[-1] - guard * rate)
    stride = max(1, int(round((step_s or 0.25 / bandwidth_hz) * rate)))
    keep = np.flatnonzero(inside)[::stride]
    f = law.frequency(t_in[keep])
    a = est[0, keep] / ac_coupling_response(f, ac_coupling_hz)
    v, d = est[1, keep], est[2, keep]
    if frame == "lab":
        jw = 2j * np.pi * f
        v, d = v - a / jw, d - a / jw**2
    elif frame != "table":
        raise ValueError(f"frame must be 'lab' or 'table', got {frame!r}")
    return SweptResponse(law.direction, f, idx[keep] / rate, u[keep], a, v, d)


@dataclass(frozen=True)
class ModeFit:
    """A single linear mode fitted to a mobility."""

    natural_frequency_hz: float
    eta: float
    gain: complex  # K, m/s^2 -> m/s numerator constant (1/s)
    points: int
    rms_error: float  # relative, over the points fitted

    def model(self, frequency_hz) -> np.ndarray:
        w = 2 * np.pi * np.asarray(frequency_hz)
        w0 = 2 * np.pi * self.natural_frequency_hz
        return self.gain * 1j * w / (w0**2 - w**2 + 1j * self.eta * w0 * w)


def fit_sdof(frequency_hz: np.ndarray, mobility: np.ndarray, *, within: float = 0.25
             ) -> ModeFit | None:
    """Fit :class:`ModeFit` to the points whose magnitude is above ``within`` of the peak;
    None when the peak is at an end of the range (no resonance inside)."""
    f = np.asarray(frequency_hz, dtype=float)
    h = np.asarray(mobility)
    ok = np.isfinite(h) & (f > 0)
    f, h = f[ok], h[ok]
    if f.size < 8:
        return None
    mag = np.abs(h)
    k = int(np.argmax(mag))
    if k < 2 or k > f.size - 3:
        return None
    sel = mag >= within * mag[k]
    fs, hs = f[sel], h[sel]
    # start: the peak's frequency, the half-power width, the peak's value
    half = f[mag >= mag[k] / np.sqrt(2)]
    eta0 = max((half.max() - half.min()) / f[k], 1e-3)
    w0 = 2 * np.pi * f[k]
    k0 = h[k] * eta0 * w0  # H(w0) = K / (eta w0)

    def resid(p):
        model = ModeFit(p[0], p[1], complex(p[2], p[3]), 0, 0.0).model(fs)
        r = (hs - model) / np.abs(hs)
        return np.concatenate([r.real, r.imag])

    sol = optimize.least_squares(resid, [f[k], eta0, k0.real, k0.imag],
                                 bounds=([f.min(), 1e-5, -np.inf, -np.inf],
                                         [f.max(), 2.0, np.inf, np.inf]), x_scale="jac")
    r = resid(sol.x)
    return ModeFit(float(sol.x[0]), float(sol.x[1]), complex(sol.x[2], sol.x[3]), int(fs.size),
                   float(np.sqrt(np.mean(r**2) * 2)))
