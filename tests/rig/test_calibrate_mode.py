"""``rig calibrate mode`` (issue 27): the specimen's mode by a ring-down on the simulated rig,
against eq 4.10's closed forms (the linear natural frequency ``omega_0 sqrt(A) / 2 pi`` and the
viscous decay rate ``eta omega_0 / 2``), and the phase-locked steps planning from it."""

from __future__ import annotations

import math

import pytest

from rig.files.config import load_rig
from rig.files.protocol import load_protocol
from rig.planning.plan import plan
from rig.run.prompts import AutoConfirm
from rig.workflows.calibration import WORKFLOWS, Options, calibrate
from sim.motor import MotorParams
from tests.rig.helpers import RIG


@pytest.mark.slow
def test_the_mode_is_eq_4_10s_and_is_written_per_specimen(tmp_path):
    out = tmp_path / "rig.r2.yaml"
    cal, _, new = calibrate(WORKFLOWS["mode"], RIG, opts=Options(spring_stiffness=2370e3),
                            out=str(tmp_path), prompter=AutoConfirm(), rig_out=str(out))
    assert cal.ok and new == out
    m = MotorParams(spring_stiffness=2370e3)
    fn = m.omega0 * math.sqrt(m.linear_coefficient) / (2 * math.pi)
    zeta = m.eta * m.omega0 / 2 / (2 * math.pi * fn)
    v = cal.values
    # 0.5 mN bends the backbone by 0.05 Hz and the air damping adds to the viscous decay
    assert v["natural_frequency_hz"] == pytest.approx(fn, rel=0.003)
    assert v["damping_ratio"] == pytest.approx(zeta, rel=0.03)
    rig, _ = load_rig(out)
    [mode] = rig.modes
    assert mode.spring_stiffness == 2370e3 and mode.preload_ratio == 0.0
    assert mode.matches(rig, rig.motor(spring_stiffness=2370e3, preload_ratio=0.0))
    assert not mode.matches(rig, rig.motor(spring_stiffness=2370e3, preload_ratio=0.75))


def _lock_programs(tmp_path, modes: str, preload: float):
    rig = tmp_path / "rig.yaml"
    rig.write_text(RIG.read_text() + modes)
    proto = tmp_path / "p.yaml"
    proto.write_text(f"""spec: 1
name: dwell
rig: {rig}
specimen: {{spring_stiffness: 2370 kN/m, preload_ratio: {preload}}}
limits: {{base_acceleration: 1 g, drive: 1 V, response_velocity: 1000 mm/s}}
steps:
  - resonance_dwell: {{excitation: 1 mN, dwell: 2 s}}
""")
    pl = plan(load_protocol(proto))
    return [s.program for s in pl.steps[0].segments if s.program.kind == "phase_lock"]


def test_the_phase_locked_steps_take_the_identified_mode_of_their_specimen(tmp_path):
    modes = ("modes:\n  - {spring_stiffness: 2370 kN/m, preload_ratio: 0, natural_frequency: "
             "47.5 Hz, damping_ratio: 0.04}\n")
    progs = _lock_programs(tmp_path, modes, 0)
    assert progs and all(p.frequency == 47.5 for p in progs)  # starts at the mode's
    tau = 1 / (0.04 * 2 * math.pi * 47.5)
    assert all(p.mode_time_s == pytest.approx(tau, rel=1e-12) for p in progs)
    # another specimen: the model's decay time and resonance
    other = _lock_programs(tmp_path, modes, 0.75)
    m = MotorParams(spring_stiffness=2370e3).with_preload_ratio(0.75)
    assert all(p.mode_time_s == pytest.approx(2 / (m.eta * m.omega0)) for p in other)
    assert all(p.frequency == pytest.approx(m.omega0 * math.sqrt(m.linear_coefficient)
                                            / (2 * math.pi)) for p in other)
