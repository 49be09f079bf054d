"""``rig calibrate shaker``: the drive-to-acceleration transfer function with the specimen
mounted, by a low-level swept sine, stored in the rig file as the controller's prior.

A closed-loop sweep up and down (5-80 Hz at 1 oct/min unless said, 0.02 g) is analysed by the
tracking filter (:mod:`analysis.swept`): the acceleration phasor over the drive's, the inputs
referred to the drive through the rig file's latency (``ai_latency`` + ``ai_latency_fraction``),
so the phase is the shaker's own, and read with its accelerometer sensitivity: calibrate the
latency and the accelerometer first. Up and down are averaged (their
opposite lags cancel) on a grid of 12 points per octave and written as ``shaker.response``; from
then on the controller's first drive at any frequency comes from it
(:mod:`rig.control.shaker_model`)
instead of the shaker model's guess.
"""

from __future__ import annotations

import math

import numpy as np

from drivers.base import STANDARD_GRAVITY
from rig.workflows.calibration.base import Calibration, Workflow, specimen_spring

PER_OCTAVE = 12
LEVEL_G = 0.02
RATE_OCT_MIN = 1.0
#: Up and down may differ by this much (relative) before the result is refused.
MAX_UP_DOWN = 0.05


def _on_grid(grid, r):
    x = np.log(r.frequency_hz)
    order = np.argsort(x)
    g = r.drive_gain[order]
    return np.interp(np.log(grid), x[order], g.real) + 1j * np.interp(np.log(grid), x[order],
                                                                       g.imag)


class Shaker(Workflow):
    name = "shaker"
    title = "the drive-to-acceleration transfer function by a low-level swept sine"

    def steps(self, rig, opts):
        level = (opts.level or LEVEL_G * STANDARD_GRAVITY) / STANDARD_GRAVITY
        return ("  - prompt: Shaker. The specimen mounted as it will be tested; the "
                "accelerometer on the table. Confirm.\n"
                f"  - swept_sine: {{from: {opts.f_low:g} Hz, to: {opts.f_high:g} Hz, rate: "
                f"{RATE_OCT_MIN:g} oct/min, direction: both, excitation: {level:g} g}}\n")

    def analyze(self, rec, rig, opts):
        from rig.offline.analyze import step_data
        from rig.planning.steps.swept_analysis import sweep_responses

        latency = rig.daq.ai_latency + rig.daq.ai_latency_fraction
        responses = []
        for data, _ in step_data(rec, {"bandwidth_hz": 1.0}):
            if data.kind == "swept_sine":
                responses += sweep_responses(data, latency=latency)
        lo = max(r.frequency_hz.min() for r in responses)
        hi = min(r.frequency_hz.max() for r in responses)
        n = int(math.floor(math.log2(hi / lo) * PER_OCTAVE)) + 1
        grid = lo * 2.0 ** (np.arange(n) / PER_OCTAVE)
        each = [_on_grid(grid, r) for r in responses]
        g = np.mean(each, axis=0)
        gap = float(np.max(np.abs(each[0] / each[-1] - 1))) if len(each) > 1 else 0.0
        mag = np.abs(g) / STANDARD_GRAVITY
        phase = np.degrees(np.unwrap(np.angle(g)))
        prior = rig.shaker_model(rig.motor(spring_stiffness=specimen_spring(rig, opts),
                                           preload_ratio=opts.preload_ratio))
        was = np.array([prior.gain_magnitude(f) for f in grid]) / STANDARD_GRAVITY
        worst = float(np.max(np.abs(20 * np.log10(mag / was))))
        cal = Calibration(self.name, f"transfer function {grid[0]:.3g}-{grid[-1]:.3g} Hz, "
                          f"{n} points, {mag.min():.3g}-{mag.max():.3g} g/V; the previous prior"
                          f" was off by up to {worst:.2f} dB")
        for f, m, p, w in zip(grid, mag, phase, was, strict=True):
            cal.rows.append({"frequency_hz": float(f), "gain_g_per_v": float(m),
                             "phase_deg": float(p), "previous_g_per_v": float(w)})
        cal.values = {"previous_worst_db": worst, "up_down_difference": gap}
        cal.checks.append(("up and down sweeps agree", gap <= MAX_UP_DOWN,
                           f"{gap * 100:.2f}% at worst (at most {MAX_UP_DOWN * 100:g}%)"))
        spec = f"k_d {specimen_spring(rig, opts) / 1e3:g} kN/m, preload ratio " \
            f"{opts.preload_ratio:g}"
        cal.changes = {("shaker", "response"): {
            "specimen": spec,
            "frequency_hz": [float(f"{f:.5g}") for f in grid],
            "gain_g_per_v": [float(f"{m:.5g}") for m in mag],
            "phase_deg": [float(f"{p:.4g}") for p in phase]}}
        return cal
