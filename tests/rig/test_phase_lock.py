"""Phase control (issue 27): the frequency path, and the backbone measured on the simulated rig
against an independent reference: scipy's DOP853 shooting on eq 4.10, the frequency found by
root-finding on the displacement's phase (not the product's own exact orbits)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from rig.cli import main
from rig.control.frequency_path import FrequencyPath
from sim.motor import MotorParams
from tests.rig.shooting import shoot

BACKBONE = str(Path(__file__).resolve().parents[2] / "protocols" / "backbone-k2370kN-p0.yaml")


def test_the_frequency_path_is_phase_continuous_and_sums_its_cycles():
    path = FrequencyPath(40.0, 30.0)
    path.set(0.5, 42.0)
    path.set(0.75, 41.0)
    # by hand: 40 Hz for 0.5 s, 42 Hz for 0.25 s, then 41 Hz
    assert float(path.cycles(1.0)) == pytest.approx(20.0 + 10.5 + 10.25, abs=1e-12)
    eps = 1e-9
    assert float(path.cycles(0.5 - eps)) == pytest.approx(float(path.cycles(0.5 + eps)), abs=1e-6)
    assert path.frequency(0.6) == 42.0 and path.f_end == 41.0
    assert float(path.cycles(-0.1)) == pytest.approx(-4.0)


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:The iteration is not making good progress")
def test_backbone_points_lie_on_the_independent_phase_resonance_curve(tmp_path, capsys):
    log = tmp_path / "bb.mcap"
    assert main(["run", BACKBONE, "--yes", "--quiet", "--out", str(log)]) == 0
    capsys.readouterr()
    assert main(["analyze", str(log), "--json"]) == 0
    step = json.loads(capsys.readouterr().out)["steps"][1]
    rows = step["results"]
    assert len(rows) == 4
    motor = MotorParams(spring_stiffness=2370e3)
    for r in rows:
        force = r["excitation_mN"] * 1e-3
        x = r["displacement_mm"] * 1e-3 / motor.length
        guess = np.array([0.0, x * 2 * math.pi * r["frequency_hz"] / motor.omega0])
        state = {"y": guess}

        def lag(f, force=force, state=state):
            orbit = shoot(motor, force, f, state["y"], floquet=False)
            state["y"] = orbit.y0
            return orbit.phase + math.pi / 2

        f_ref = brentq(lag, r["frequency_hz"] * 0.98, r["frequency_hz"] * 1.02, xtol=1e-6)
        v_ref = shoot(motor, force, f_ref, state["y"], floquet=False).velocity
        assert r["frequency_hz"] == pytest.approx(f_ref, rel=0.005)  # the 0.5%
        assert r["velocity_mm_s"] == pytest.approx(v_ref * 1e3, rel=0.01)
        print(f"{force * 1e3:.3g} mN: measured {r['frequency_hz']:.4f} Hz, independent "
              f"{f_ref:.4f} Hz ({100 * (r['frequency_hz'] / f_ref - 1):+.3f}%)")


@pytest.mark.slow
def test_an_abrupt_detuning_loses_the_lock_and_ramps_down(tmp_path, capsys):
    log = tmp_path / "detuned.mcap"
    code = main(["run", BACKBONE, "--yes", "--quiet", "--backend", "sim:faults=detune@12s=1.5",
                 "--out", str(log)])
    assert code != 0
    from analysis.recording import read

    rec = read(log)
    assert rec.outcome == "aborted"
    assert "loss of phase lock" in rec.end["reason"] or "phase lock" in rec.end["reason"]
    assert any(e["kind"] == "ramp_down" for e in rec.events)
    assert abs(rec.drive[-64:]).max() == 0.0  # ended at 0 V


def _dwell_with_search(tmp_path, search: str):
    proto = tmp_path / "dwell.yaml"
    proto.write_text(f"""spec: 1
name: dwell-search
rig: {Path(BACKBONE).parent / "rigs" / "harne-wang-2015.yaml"}
specimen: {{spring_stiffness: 2370 kN/m, preload_ratio: 0}}
limits: {{base_acceleration: 1 g, drive: 1 V, response_velocity: 1000 mm/s}}
steps:
  - resonance_dwell: {{excitation: 2 mN, search: {search}, dwell: 2 s}}
""")
    log = tmp_path / "dwell.mcap"
    assert main(["run", str(proto), "--yes", "--quiet", "--out", str(log)]) == 0
    from analysis.recording import read

    rec = read(log)
    [found] = [e for e in rec.events if e["kind"] == "resonance_search"]
    return rec, found


@pytest.mark.slow
def test_a_resonance_search_finds_the_resonance_the_lock_starts_from(tmp_path):
    rec, found = _dwell_with_search(tmp_path, "{from: 40 Hz, to: 60 Hz}")
    m = MotorParams(spring_stiffness=2370e3)
    fn = m.omega0 * math.sqrt(m.linear_coefficient) / (2 * math.pi)  # eq 4.10, linear
    # found a little above: the hardening mode at the search's 0.02 g, and the sweep's lag
    assert fn < found["frequency_hz"] < 1.015 * fn
    lock = [c for c in rec.control if c["segment"] == "lock"]
    assert abs(lock[0]["frequency_hz"] - found["frequency_hz"]) < 0.05  # started there
    assert rec.outcome == "completed"


@pytest.mark.slow
def test_a_search_without_a_resonance_in_its_range_says_so(tmp_path):
    rec, found = _dwell_with_search(tmp_path, "{from: 60 Hz, to: 80 Hz}")
    assert "no resonance between" in found["message"] and "frequency_hz" in found
    assert rec.outcome == "completed"  # the lock started from the model's resonance instead
