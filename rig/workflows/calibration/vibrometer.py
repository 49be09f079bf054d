"""``rig calibrate vibrometer``: the vibrometer's velocity against the integrated
accelerometer, the head aimed at the table.

Dwells at a few frequencies; at each, the velocity phasor the vibrometer reads against the
table's velocity from the accelerometer, ``A / (j w)``. Their ratio should be 1 at every
frequency (magnitude) and their phase difference 0 (both channels go through the same
DAQ). The ratio against frequency is the result, written into the history of the next revision
of the rig file (a cross-check: it changes no value). Needs the lab frame (the head standing
off the table) and a calibrated accelerometer.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from rig.workflows.calibration.base import Calibration, Workflow
from rig.workflows.calibration.phasors import segment_phasors

FREQUENCIES_HZ = (10.0, 20.0, 30.0, 40.0, 60.0, 80.0)
LEVEL_G = 0.1


class Vibrometer(Workflow):
    name = "vibrometer"
    title = "the vibrometer's velocity against the integrated accelerometer (head on the table)"

    def steps(self, rig, opts):
        freqs = ", ".join(f"{f:g} Hz" for f in FREQUENCIES_HZ)
        level = (opts.level or LEVEL_G * 9.80665) / 9.80665
        return ("  - prompt: Vibrometer. Aim the head at the shaker table beside the specimen "
                "(reflective tape), the head standing off the table. Confirm.\n"
                f"  - stepped_sine: {{frequencies: [{freqs}], excitation: {level:g} g, "
                "settle: 1 s, record: 2 s}\n"
                "  - prompt: Aim the head back at the beam's centre. Confirm.\n")

    def setup(self, sim, opts):
        return replace(sim, vibrometer=replace(sim.vibrometer, target="table"))

    def analyze(self, rec, rig, opts):
        if rig.vibrometer.frame != "lab":
            raise ValueError("the vibrometer cross-check needs the lab frame (the head off the "
                             "table); the rig file says 'table'")
        ph = [p for p in segment_phasors(rec) if abs(p.drive) > 0]
        ratios = np.array([p.velocity / (p.acceleration / (2j * np.pi * p.frequency_hz))
                           for p in ph])
        mean = float(np.mean(np.abs(ratios)))
        spread = float(np.max(np.abs(np.abs(ratios) - 1.0)))
        cal = Calibration(self.name, f"vibrometer / integrated accelerometer: {mean:.4f} mean, "
                          f"{', '.join(f'{abs(r):.4f}' for r in ratios)} at "
                          f"{', '.join(f'{p.frequency_hz:g}' for p in ph)} Hz")
        for p, r in zip(ph, ratios, strict=True):
            cal.rows.append({"frequency_hz": p.frequency_hz, "ratio": float(abs(r)),
                             "phase_deg": float(np.degrees(np.angle(r))),
                             "table_velocity_mm_s": float(abs(p.velocity) * 1e3)})
        cal.values = {"ratio_mean": mean, "ratio_worst": spread}
        cal.checks.append(("ratio within tolerance", spread <= opts.tolerance,
                           f"worst {spread * 100:.2f}% from 1 (tolerance "
                           f"{opts.tolerance * 100:g}%)"))
        return cal
