"""``rig calibrate`` on a simulated rig whose true values differ from its rig file's (the
``simulator.actual`` section): each workflow must find the true ones.

References: the latency against the simulator's delay line plus its fractional skew plus the
DAC's half-sample hold; the sensitivity and the vibrometer's scale against the values given to
the simulator; the shaker's transfer function against the closed form of the linearised
shaker-beam system (a frequency-domain solution, not the time integration the simulator does).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from drivers.base import STANDARD_GRAVITY
from rig.errors import UsageError
from rig.files.config import load_rig
from rig.run.prompts import AutoConfirm
from rig.workflows.calibration import WORKFLOWS, Options, calibrate
from tests.rig.helpers import RIG

HIDDEN = ("  actual: {ai_latency: 43.3, sensitivity: 97.2 mV/g, force_per_volt: 62 N/V, "
          "suspension_frequency: 3 Hz, suspension_damping: 0.25, velocity_scale_ratio: 0.98}\n")


def rig_file(tmp_path, *, hidden=HIDDEN, replace=()) -> object:
    text = RIG.read_text().replace("simulator:\n", "simulator:\n" + hidden)
    for old, new in replace:
        assert old in text
        text = text.replace(old, new)
    p = tmp_path / "lab-rig.yaml"
    p.write_text(text)
    return p


def run(workflow, path, tmp_path, **kw):
    return calibrate(WORKFLOWS[workflow], path, opts=kw.pop("opts", Options()),
                     out=str(tmp_path / "logs"), prompter=AutoConfirm(), **kw)


def test_latency_recovers_the_hidden_delay(tmp_path):
    path = rig_file(tmp_path)
    before = path.read_bytes()
    cal, log, new = run("latency", path, tmp_path)
    truth = 43 + 0.3 + 0.5  # delay line + fractional skew + the DAC's zero-order hold
    assert cal.values["latency_samples"] == pytest.approx(truth, abs=0.5)
    assert cal.ok
    # the shaker's own phase was separated: its suspension found near the hidden 3 Hz
    assert cal.values["suspension_frequency_hz"] == pytest.approx(3.0, rel=0.25)
    assert path.read_bytes() == before  # never written over
    assert new.name == "lab-rig.r2.yaml"
    rig, _ = load_rig(new)
    assert rig.revision == 2
    assert rig.daq.ai_latency + rig.daq.ai_latency_fraction == pytest.approx(
        cal.values["latency_samples"], abs=1e-3)
    [h] = rig.history
    assert h.workflow == "latency" and h.revision == 2
    assert h.changed["daq.ai_latency"].startswith("40 -> ")
    assert str(log) == h.log
    # the next calibration starts from the new revision and writes the one after
    cal2, _, new2 = run("accelerometer", new, tmp_path)
    assert new2.name == "lab-rig.r3.yaml"
    rig3, _ = load_rig(new2)
    assert [e.workflow for e in rig3.history] == ["latency", "accelerometer"]
    assert rig3.daq.ai_latency == rig.daq.ai_latency  # kept
    # an existing revision is never replaced, and that is known before anything runs
    logs = sorted((tmp_path / "logs").iterdir())
    with pytest.raises(UsageError, match="lab-rig.r3.yaml exists.*nothing was run"):
        run("accelerometer", new, tmp_path)
    assert sorted((tmp_path / "logs").iterdir()) == logs


def test_accelerometer_recovers_a_mis_set_sensitivity(tmp_path):
    cal, _, new = run("accelerometer", rig_file(tmp_path), tmp_path)
    s = cal.values["sensitivity_v_per_m_s2"] * STANDARD_GRAVITY
    assert s == pytest.approx(0.0972, rel=0.01)
    rig, _ = load_rig(new)
    assert rig.channel("base_acceleration").sensitivity * STANDARD_GRAVITY == \
        pytest.approx(s, rel=1e-4)
    assert cal.values["sheet_deviation"] == pytest.approx(0.1 / 0.0972 - 1, abs=0.01)


def test_vibrometer_cross_check_reports_the_scale_ratio(tmp_path):
    path = rig_file(tmp_path, replace=[("sensitivity: 100 mV/g", "sensitivity: 97.2 mV/g")])
    cal, _, new = run("vibrometer", path, tmp_path, opts=Options(tolerance=0.05))
    # the decoder's true scale is 0.98 of the file's: it reads 1 / 0.98 of the velocity
    assert cal.values["ratio_mean"] == pytest.approx(1 / 0.98, rel=0.005)
    for row in cal.rows:
        assert row["ratio"] == pytest.approx(1 / 0.98, rel=0.005)
    rig, _ = load_rig(new)
    assert rig.history[-1].workflow == "vibrometer" and not rig.history[-1].changed


def test_vibrometer_check_fails_beyond_its_tolerance(tmp_path):
    path = rig_file(tmp_path, replace=[("sensitivity: 100 mV/g", "sensitivity: 97.2 mV/g")])
    cal, _, new = run("vibrometer", path, tmp_path, opts=Options(tolerance=0.01))
    assert not cal.ok and new is None


def closed_form_gain(rig, motor, f):
    """Drive-to-base-acceleration of the linearised shaker + beam mode (m/s^2 per V)."""
    sh = rig.shaker_params()  # the simulator's true shaker
    m = motor
    w = 2 * np.pi * np.asarray(f)
    mt = sh.moving_mass(m.rigid_mass)
    ks, cs = sh.suspension(m.rigid_mass)
    p, mm = m.participation, m.modal_mass
    c, k1 = m.eta * mm * m.omega0, m.modal_stiffness * m.linear_coefficient
    beam = k1 + 1j * w * c - mm * w**2
    x = sh.force_per_volt / (1 + 1j * w * sh.amplifier_time_constant) / (
        ks + 1j * w * cs - mt * w**2 - p**2 * w**4 / beam)
    return -(w**2) * x


@pytest.mark.slow
def test_shaker_transfer_function_and_the_first_drive(tmp_path):
    from rig.workflows.calibration.base import specimen_spring
    from tests.rig.helpers import protocol_text
    from tests.rig.helpers import run as run_protocol

    # the latency (43.3 + the hold's 0.5) and the sensitivity as calibrated: the transfer
    # function's phase is the shaker's own, its magnitude in true g
    path = rig_file(tmp_path, replace=[("ai_latency: 40 ", "ai_latency: 43\n  "
                                        "ai_latency_fraction: 0.8 "),
                                       ("sensitivity: 100 mV/g", "sensitivity: 97.2 mV/g")])
    cal, _, new = run("shaker", path, tmp_path)
    assert cal.ok
    rig, _ = load_rig(new)
    r = rig.shaker.response
    f = np.array(r.frequency_hz)
    assert f[0] < 5.3 and f[-1] > 77
    motor = rig.motor(spring_stiffness=specimen_spring(rig, Options()), preload_ratio=0.0)
    ref = closed_form_gain(rig, motor, f)
    mag_err = np.array(r.gain_g_per_v) * STANDARD_GRAVITY / np.abs(ref) - 1
    ph_err = (np.array(r.phase_deg) - np.degrees(np.angle(ref)) + 180) % 360 - 180
    print(f"transfer function: |G| within {np.max(np.abs(mag_err)) * 100:.2f}%, phase within "
          f"{np.max(np.abs(ph_err)):.2f} deg of the closed form over {f[0]:.3g}-{f[-1]:.3g} Hz")
    assert np.max(np.abs(mag_err)) < 0.02, mag_err
    assert np.max(np.abs(ph_err)) < 2.0, ph_err
    # the controller's first drive at a new frequency, open loop on the prior (the loop
    # check): within 1 dB of its target after the calibration; the model's guess before
    text = protocol_text("- dwell: {frequency: 33 Hz, excitation: 0.05 g, settle: 1 s, "
                         "record: 1 s}\n", spring="2370 kN/m", preload="0")
    errors = {}
    for name, rig_path in (("before", path), ("after", new)):
        d = tmp_path / name
        d.mkdir()
        (d / "protocol.yaml").write_text(text)
        res, _, rec, _ = run_protocol(d, text.replace(str(RIG), str(rig_path)))
        assert res.outcome == "completed", res.reason
        [check] = [e for e in rec.events if e["kind"] == "loop_check"]
        errors[name] = 20 * math.log10(check["ratio"])
    assert abs(errors["after"]) < 1.0
    assert abs(errors["before"]) > abs(errors["after"])
    print(f"first drive off its target: {errors['before']:+.2f} dB before, "
          f"{errors['after']:+.2f} dB after rig calibrate shaker")


def test_the_built_in_rig_is_calibrated_into_this_folder_not_the_package(tmp_path, monkeypatch,
                                                                        capsys):
    import argparse

    from rig.commands.calibrate import main
    from rig.files.config import builtin_rig_path

    monkeypatch.chdir(tmp_path)
    before = builtin_rig_path().read_bytes()
    args = argparse.Namespace(workflow="accelerometer", rig=None, backend="sim", out="logs",
                              rig_out=None, dry_run=False, yes=True, spring=None,
                              preload_ratio=0.0, level=None, reference="1 g@159.2 Hz",
                              tolerance="2%", range="5 Hz:80 Hz", plot=None, accept=False,
                              operator="")
    assert main(args) == 0
    assert (tmp_path / "harne-wang-2015.r2.yaml").exists()
    assert builtin_rig_path().read_bytes() == before
    assert not list(builtin_rig_path().parent.glob("*.r2.yaml"))
    assert "revision written" in capsys.readouterr().out


def _calibrate(tmp_path, *extra):
    return ["calibrate", "accelerometer", "--rig", str(rig_file(tmp_path)), "--yes", "--out",
            str(tmp_path / "logs"), *extra]


@pytest.mark.parametrize("reference", ["0 g@159.2 Hz", "-1 g@159.2 Hz", "1 g@0 Hz",
                                       "1 g@-5 Hz"])
def test_a_reference_that_is_not_positive_is_refused(tmp_path, capsys, reference):
    from rig.cli import main as rig_main

    assert rig_main(_calibrate(tmp_path, "--reference", reference)) == 2
    err = capsys.readouterr().err
    assert "--reference" in err and "above 0" in err and "Traceback" not in err, err
    assert not (tmp_path / "logs").exists()


def test_a_calibration_that_does_not_complete_exits_as_its_run_did(tmp_path, capsys):
    """Aborted by a fault: 4 (not 2, "bad input, nothing was run"), with the log named."""
    from rig.cli import main as rig_main

    code = rig_main(_calibrate(tmp_path, "--backend", "sim:faults=accel_open@1s"))
    err = capsys.readouterr().err
    assert code == 4, err
    assert "did not complete (aborted" in err and "log:" in err and "Traceback" not in err
    assert not (tmp_path / "lab-rig.r2.yaml").exists()


@pytest.mark.slow
def test_an_interrupted_calibration_exits_130(tmp_path):
    import signal
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-m", "rig.cli", *_calibrate(
        tmp_path, "--backend", "sim:pace=1")], stderr=subprocess.PIPE, text=True)
    try:
        for line in proc.stderr:  # the run has started: its first line
            if line.startswith("running "):
                break
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    assert not (tmp_path / "lab-rig.r2.yaml").exists()
