"""The phase sweep (issue 27) through the fold of the uncompressed motor at 5 mN, the shipped
protocol on the simulated rig: every measured point, the ones on the branch that a fixed
frequency cannot hold included, against periodic orbits that scipy's shooting finds at the
point's measured frequency (tests/rig/shooting.py), with their Floquet multipliers as the
independent judge of which points lie on that branch."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from rig.cli import main
from sim.motor import MotorParams
from tests.rig.shooting import guess_of, shoot

PROTOCOLS = Path(__file__).resolve().parents[2] / "protocols"
SWEEP = PROTOCOLS / "phase-sweep-k2370kN-p0.yaml"


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:The iteration is not making good progress")  # at the folds
def test_a_phase_sweep_measures_the_branch_a_fixed_frequency_cannot_hold(tmp_path, capsys):
    log = tmp_path / "sweep.mcap"
    assert main(["run", str(SWEEP), "--yes", "--quiet", "--out", str(log)]) == 0
    capsys.readouterr()
    assert main(["analyze", str(log), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["steps"][1]["results"]
    assert len(rows) == 17 and all(r["locked"] and r["valid"] for r in rows)
    motor = MotorParams(spring_stiffness=2370e3)
    unstable = 0
    for r in rows:
        f, ph = r["frequency_hz"], math.radians(r["phase_deg"])
        orbit = shoot(motor, r["excitation_mN"] * 1e-3, f,
                      guess_of(motor, r["displacement_mm"] * 1e-3, ph, f))
        # on the exact branch at the measured frequency: within 1% in amplitude (the issue's
        # 1% / 0.1% box, with no error in frequency)
        assert r["velocity_mm_s"] == pytest.approx(orbit.velocity * 1e3, rel=0.01), r["point"]
        # the orbit found is the one measured, not another branch at that frequency
        assert abs(math.degrees(orbit.phase) - r["phase_deg"]) < 1.0, r["point"]
        if abs(orbit.multiplier - 1.0) > 0.01:  # the folds themselves are neither
            assert r["stable_at_fixed_frequency"] == (orbit.multiplier < 1.0), r["point"]
        unstable += orbit.multiplier > 1.01
        print(f"{r['point']:>9} {r['phase_target_deg']:7.1f} deg {f:8.4f} Hz  measured "
              f"{r['velocity_mm_s']:7.3f} mm/s, shooting {orbit.velocity * 1e3:7.3f} mm/s "
              f"({100 * (r['velocity_mm_s'] / (orbit.velocity * 1e3) - 1):+.3f}%), phase "
              f"{r['phase_deg'] - math.degrees(orbit.phase):+.2f} deg, multiplier "
              f"{orbit.multiplier:.4f}")
    assert unstable >= 3  # points on the middle branch were measured


def test_the_default_rig_is_refused_a_phase_sweep_its_loop_cannot_hold(tmp_path, capsys):
    text = SWEEP.read_text().replace("rigs/harne-wang-2015-fast-loop.yaml",
                                     str(PROTOCOLS / "rigs" / "harne-wang-2015.yaml"))
    slow = tmp_path / "slow.yaml"
    slow.write_text(text)
    assert main(["check", str(slow)]) == 1
    out = capsys.readouterr().out
    assert "the phase loop cannot hold" in out and "-130" in out
    assert main(["check", str(SWEEP)]) == 0
