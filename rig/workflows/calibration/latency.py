"""``rig calibrate latency``: the AO-to-AI delay, in samples with its fraction.

Dwells at several frequencies at a low base acceleration (frequencies within 20% of the
specimen's natural frequency are left out: its reaction would bend the phase). At each, the
drive-to-acceleration phasor ``H`` on the run's clock. The model fitted to all of them, by
least squares on log-magnitude and phase::

    H(f) = K * S(f) / (1 + j f / f_amp) * exp(-j 2 pi f tau / rate)
    S(f) = -w^2 / (w_s^2 - w^2 + 2 j zeta_s w_s w)          (the armature on its suspension)

with ``K``, the suspension ``f_s`` and ``zeta_s`` and the delay ``tau`` free, and the amplifier's
bandwidth ``f_amp`` the rig file's. The delay is then the DAQ's own (its filter delay, the AO-to-AI
skew and the output's zero-order hold), separated from the shaker's phase: the suspension's
phase lead falls as 1/f, the delay's lag grows as f. What an accelerometer cannot separate is a
first-order amplifier's lag from a delay (both are linear in f below the amplifier's bandwidth):
that part rests on the rig file's ``amplifier_bandwidth`` (a 20% error in a 1 kHz bandwidth moves
the delay by 0.1 sample at 4266.67 S/s). A loop-back (the output wired to an input) would
measure the DAQ alone; this workflow does not use one.

The result: ``daq.ai_latency`` (the whole samples) and ``daq.ai_latency_fraction``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize

from rig.workflows.calibration.base import Calibration, Options, Workflow, natural_frequency_hz
from rig.workflows.calibration.phasors import segment_phasors

FREQUENCIES_HZ = (8.0, 12.0, 16.0, 24.0, 32.0, 64.0, 96.0, 128.0, 160.0)
LEVEL_G = 0.05
#: Frequencies this close (relative) to the specimen's natural frequency are left out.
EXCLUDE = 0.2
#: The fit's phase residual above which the result is refused, degrees rms.
MAX_RESIDUAL_DEG = 1.0


def shaker_shape(f, fs: float, zeta: float, f_amp: float) -> np.ndarray:
    w, ws = 2 * np.pi * np.asarray(f), 2 * np.pi * fs
    return (-w * w) / (ws * ws - w * w + 2j * zeta * ws * w) / (1 + 1j * np.asarray(f) / f_amp)


def fit_delay(f, h, rate: float, f_amp: float, fs0: float, zeta0: float):
    """(tau samples, K, f_s, zeta_s, rms phase residual deg) of the model above."""
    f, h = np.asarray(f, dtype=float), np.asarray(h)
    order = np.argsort(f)
    f, h = f[order], h[order]
    # a first delay from the unwrapped phase, the rig file's suspension taken out
    ph = np.unwrap(np.angle(h / shaker_shape(f, fs0, zeta0, f_amp)))
    slope = np.polyfit(2 * np.pi * f / rate, ph, 1)[0]
    tau0 = -slope

    def resid(p):
        tau, lnk, fs, zeta = p
        m = np.exp(lnk) * shaker_shape(f, fs, zeta, f_amp) * np.exp(-2j * np.pi * f * tau / rate)
        r = np.log(h / m)
        return np.concatenate([r.real, np.angle(np.exp(1j * r.imag))])

    k0 = float(np.median(np.abs(h / shaker_shape(f, fs0, zeta0, f_amp))))
    sol = optimize.least_squares(resid, [tau0, math.log(k0), fs0, zeta0],
                                 bounds=([0, -50, 0.05, 0.0], [2000, 50, 50, 2.0]))
    tau, lnk, fs, zeta = sol.x
    phase_rms = float(np.degrees(np.sqrt(np.mean(resid(sol.x)[f.size:] ** 2))))
    return float(tau), float(np.exp(lnk)), float(fs), float(zeta), phase_rms


class Latency(Workflow):
    name = "latency"
    title = "the AO-to-AI delay from the accelerometer's phase at several frequencies"

    def _frequencies(self, rig, opts: Options) -> list[float]:
        from rig.workflows.calibration.base import specimen_spring

        fn = natural_frequency_hz(rig.motor(spring_stiffness=specimen_spring(rig, opts),
                                            preload_ratio=opts.preload_ratio))
        return [f for f in FREQUENCIES_HZ if abs(f / fn - 1) > EXCLUDE]

    def steps(self, rig, opts):
        freqs = ", ".join(f"{f:g} Hz" for f in self._frequencies(rig, opts))
        level = (opts.level or LEVEL_G * 9.80665) / 9.80665
        return ("  - prompt: Latency. The accelerometer on the table, the amplifier on; nothing "
                "else changes during the run. Confirm.\n"
                f"  - stepped_sine: {{frequencies: [{freqs}], excitation: {level:g} g, "
                "settle: 1 s, record: 2 s}\n")

    def analyze(self, rec, rig, opts):
        ph = [p for p in segment_phasors(rec) if abs(p.drive) > 0]
        f = np.array([p.frequency_hz for p in ph])
        h = np.array([p.acceleration / p.drive for p in ph])
        rate = rec.sample_rate_hz
        s = rig.shaker
        tau, k, fs, zeta, rms = fit_delay(f, h, rate, s.amplifier_bandwidth,
                                          s.suspension_frequency, s.suspension_damping)
        whole = int(math.floor(tau))
        frac = round(tau - whole, 3)
        if frac >= 1.0:
            whole, frac = whole + 1, 0.0
        cal = Calibration(self.name, f"AO-to-AI delay {tau:.2f} samples ({tau / rate * 1e3:.3f} "
                          f"ms at {rate:.6g} S/s); was {rig.daq.ai_latency} + "
                          f"{rig.daq.ai_latency_fraction:g}")
        cal.values = {"latency_samples": tau, "suspension_frequency_hz": fs,
                      "suspension_damping": zeta, "gain_m_s2_per_v": k,
                      "phase_residual_deg": rms}
        model = k * shaker_shape(f, fs, zeta, s.amplifier_bandwidth)
        for p, hh, mm in zip(ph, h, model, strict=True):
            w = 2 * np.pi * p.frequency_hz / rate  # rad per sample
            left = float(np.angle(hh / mm * np.exp(1j * w * tau)))  # beyond the fitted delay
            cal.rows.append({"frequency_hz": p.frequency_hz,
                             "gain_g_per_v": abs(hh) / 9.80665,
                             "phase_deg": float(np.degrees(np.angle(hh))),
                             "shaker_phase_deg": float(np.degrees(np.angle(mm))),
                             "delay_samples": tau - left / w})
        cal.checks.append(("phase residual of the fit", rms < MAX_RESIDUAL_DEG,
                           f"{rms:.2f} deg rms (at most {MAX_RESIDUAL_DEG:g})"))
        cal.checks.append(("frequencies measured", len(ph) >= 4, f"{len(ph)} (at least 4)"))
        cal.changes = {("daq", "ai_latency"): whole, ("daq", "ai_latency_fraction"): frac}
        return cal
