"""``rig calibrate accelerometer``: the accelerometer's sensitivity against a reference.

The operator mounts the accelerometer on a handheld calibrator (a reference sine, for example
1 g at 159.2 Hz, where w = 1000 rad/s) and switches it on; the inputs are recorded with the
drive at 0 V. The channel reads ``a_read = a_ref * s_true / s_file`` (the DAQ scales the volts
by the rig file's sensitivity), so ``s_true = s_file * a_read / a_ref``. The check: the sheet
value (the file's) within ``--tolerance`` of the measured one; the result replaces it either way
(a calibration against a reference is the better value) unless the reading is implausible
(beyond 30%: the wrong channel, the calibrator off).
"""

from __future__ import annotations

from dataclasses import replace
from datetime import UTC, datetime, timedelta

from drivers.base import STANDARD_GRAVITY, Role
from rig.files.channels import ChannelOf
from rig.workflows.calibration.base import Calibration, Workflow
from rig.workflows.calibration.phasors import segment_phasors

RECORD_S = 5.0
#: A sensor calibrated here is due again after this (a year, as calibration labs issue).
CALIBRATION_INTERVAL = timedelta(days=365)
PLAUSIBLE = 0.3


class Accelerometer(Workflow):
    name = "accelerometer"
    title = "the accelerometer's sensitivity against a handheld calibrator"

    def steps(self, rig, opts):
        ref = f"{opts.reference_level / STANDARD_GRAVITY:g} g at {opts.reference_frequency:g} Hz"
        return (f"  - prompt: Accelerometer. Take it off the table and mount it on the handheld "
                f"calibrator ({ref}); switch the calibrator on. Confirm.\n"
                f"  - record: {{duration: {RECORD_S:g} s, frequency: "
                f"{opts.reference_frequency:g} Hz}}\n"
                "  - prompt: Switch the calibrator off and mount the accelerometer back on the "
                "table. Confirm.\n")

    def limits(self, rig, opts):
        """The calibrator's level is what the accelerometer reads: the acceleration limit
        sits 50% above it (within the rig's hard limit; nothing is driven)."""
        out = super().limits(rig, opts)
        top = min(rig.limits.base_acceleration, max(STANDARD_GRAVITY,
                                                    1.5 * opts.reference_level))
        out["base_acceleration"] = f"{top / STANDARD_GRAVITY:g} g"
        return out

    def setup(self, sim, opts):
        return replace(sim, accelerometer=replace(
            sim.accelerometer, calibrator=(opts.reference_level, opts.reference_frequency)))

    def analyze(self, rec, rig, opts):
        [p] = segment_phasors(rec)
        s_file = rig.channel(Role.BASE_ACCELERATION).sensitivity  # V per m/s^2
        read = abs(p.acceleration)
        s = s_file * read / opts.reference_level
        mv_g = s * STANDARD_GRAVITY * 1e3
        dev = s_file / s - 1
        cal = Calibration(self.name, f"sensitivity {mv_g:.4g} mV/g against {read:.4g} m/s^2 "
                          f"read of {opts.reference_level:.4g} m/s^2 at "
                          f"{opts.reference_frequency:g} Hz; the sheet's "
                          f"{s_file * STANDARD_GRAVITY * 1e3:.4g} mV/g is {dev * 100:+.2f}% ("
                          f"{'within' if abs(dev) <= opts.tolerance else 'outside'} the "
                          f"{opts.tolerance * 100:g}% tolerance)")
        cal.values = {"sensitivity_v_per_m_s2": s, "sheet_deviation": dev,
                      "noise_m_s2_rms": p.residual_rms}
        cal.rows.append({"reference_m_s2": opts.reference_level, "frequency_hz": p.frequency_hz,
                         "read_m_s2": read, "sensitivity_mV_per_g": mv_g,
                         "sheet_mV_per_g": s_file * STANDARD_GRAVITY * 1e3,
                         "deviation_percent": dev * 100})
        cal.checks.append(("reading plausible", abs(dev) < PLAUSIBLE,
                           f"{dev * 100:+.1f}% from the sheet (refused beyond "
                           f"{PLAUSIBLE * 100:g}%: calibrator off, wrong channel?)"))
        cal.values["within_sheet_tolerance"] = float(abs(dev) <= opts.tolerance)
        today = datetime.now(UTC).date()
        acc = ChannelOf(Role.BASE_ACCELERATION)
        cal.changes = {("channels", acc, "sensitivity"): f"{mv_g:.5g} mV/g",
                       ("channels", acc, "calibrated"): today.isoformat(),
                       ("channels", acc, "due"): (today + CALIBRATION_INTERVAL).isoformat()}
        return cal
