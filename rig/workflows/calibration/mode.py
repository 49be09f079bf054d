"""``rig calibrate mode``: the specimen's first mode (natural frequency, damping ratio) from a
ring-down, for the phase-locked steps' gains.

The specimen is driven at a low level (0.5 mN unless ``--level``: small enough that the
backbone bends less than 0.1% at the uncompressed motor) at its model's natural frequency, the
drive is switched off within 20 ms and the free decay recorded (the ``ring_down`` step type).
The fit of the decaying sinusoid gives the decay rate ``sigma`` and the damped frequency
``f_d``; the mode is ``zeta = sigma / omega_n`` with ``omega_n = sqrt(omega_d^2 + sigma^2)``.
The result goes into the rig file's ``modes:`` (one entry per specimen setting; an earlier one
of the same setting is replaced), where the planner finds it.

Checks: the decay spans enough peaks to fit (at least 8), and the natural frequency lies within
20% of the model's (beyond that the wrong spring or compression is mounted, or the fit caught
something else).
"""

from __future__ import annotations

import math
from datetime import UTC, datetime

from drivers.base import STANDARD_GRAVITY
from rig.workflows.calibration.base import (
    Calibration,
    Workflow,
    natural_frequency_hz,
    specimen_spring,
)

LEVEL_N = 0.5e-3  # modal force amplitude of the dwell before the drive goes off
MIN_PEAKS = 8
PLAUSIBLE = 0.2


class Mode(Workflow):
    name = "mode"
    title = "the specimen's natural frequency and damping ratio by a ring-down"

    def _motor(self, rig, opts):
        return rig.motor(spring_stiffness=specimen_spring(rig, opts),
                         preload_ratio=opts.preload_ratio)

    def steps(self, rig, opts):
        f = natural_frequency_hz(self._motor(rig, opts))
        level = f"{opts.level / STANDARD_GRAVITY:g} g" if opts.level else f"{LEVEL_N * 1e3:g} mN"
        return ("  - prompt: Mode. The specimen mounted as it will be tested (spring and "
                "compression); the vibrometer on the beam. Confirm.\n"
                f"  - ring_down: {{frequency: {f:.5g} Hz, excitation: {level}, settle: 3 s, "
                "ramp_off: 0.02 s, record: 3 s}\n")

    def analyze(self, rec, rig, opts):
        from rig.offline.analyze import step_data
        from rig.planning.steps import StepRegistry

        decay = None
        for data, _ in step_data(rec, {}):
            if data.kind == "ring_down":
                result = StepRegistry.default().get("ring_down").analyze(data)
                decay = next((r for r in result.results if "sigma_per_s" in r), None)
        motor = self._motor(rig, opts)
        expected = natural_frequency_hz(motor)
        spring, ratio = specimen_spring(rig, opts), opts.preload_ratio
        if decay is None:
            cal = Calibration(self.name, "no decay identified")
            cal.checks.append(("the free decay was fitted", False, "no ring-down result"))
            return cal
        sigma, fd = decay["sigma_per_s"], decay["frequency_hz"]
        wn = math.hypot(2 * math.pi * fd, sigma)
        fn, zeta = wn / (2 * math.pi), sigma / wn
        model_zeta = motor.eta * motor.omega0 / 2 / (2 * math.pi * expected)
        cal = Calibration(self.name, f"mode of k_d {spring / 1e3:g} kN/m, preload ratio "
                          f"{ratio:g}: {fn:.5g} Hz, damping ratio {zeta:.4g} (decay time "
                          f"{1e3 / sigma:.4g} ms)")
        cal.rows.append({"natural_frequency_hz": fn, "damping_ratio": zeta,
                         "decay_rate_per_s": sigma, "peaks": decay["peaks"],
                         "model_frequency_hz": expected, "model_damping_ratio": model_zeta})
        cal.values = {"natural_frequency_hz": fn, "damping_ratio": zeta, "sigma_per_s": sigma}
        cal.checks.append(("the decay spans enough peaks", decay["peaks"] >= MIN_PEAKS,
                           f"{decay['peaks']} (at least {MIN_PEAKS})"))
        off = fn / expected - 1
        cal.checks.append(("the natural frequency is the model's, roughly",
                           abs(off) <= PLAUSIBLE, f"{off * 100:+.1f}% from the model's "
                           f"{expected:.4g} Hz (within {PLAUSIBLE * 100:g}%)"))
        entry = {"spring_stiffness": f"{spring / 1e3:.6g} kN/m", "preload_ratio": ratio,
                 "natural_frequency": f"{fn:.6g} Hz", "damping_ratio": float(f"{zeta:.5g}"),
                 "measured": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")}
        kept = [m.model_dump(mode="json") | {
            "spring_stiffness": f"{m.spring_stiffness / 1e3:.6g} kN/m",
            "natural_frequency": f"{m.natural_frequency:.6g} Hz"}
            for m in rig.modes if not m.matches(rig, motor)]
        cal.changes = {("modes",): [*kept, entry]}
        return cal
