"""`rig simulate` from the command line: output keys, units and plain errors."""

import json
import subprocess
import sys

import pytest

from rig.cli import main


def test_json_keys(capsys):
    code = main(["simulate", "--frequency", "16Hz", "--excitation", "5.82mN", "--kappa", "0.0053",
                 "--preload-ratio", "0.95", "--duration", "8s", "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("velocity_amplitude_mm_s", "velocity_half_pp_mm_s", "offset_mm", "symmetric",
                "periodic"):
        assert key in out
    assert out["periodic"] and out["symmetric"]
    assert out["sample_rate_hz"] == pytest.approx(4266.6667, rel=1e-6)


def test_spring_and_acceleration_forms_agree_with_kappa_and_force(capsys):
    main(["simulate", "--frequency", "16Hz", "--excitation", "0.12287g", "--spring", "42.1kN/m",
          "--preload-ratio", "0.95", "--duration", "8s", "--json", "--ideal-shaker"])
    by_spring = json.loads(capsys.readouterr().out)
    assert by_spring["kappa"] == pytest.approx(0.00533, rel=1e-3)
    # 0.12287 g of base acceleration is a modal force of 5.82 mN for this beam
    assert by_spring["excitation_mN"] == pytest.approx(5.82, rel=2e-3)


def test_text_report_says_which_amplitude(capsys):
    main(["simulate", "--frequency", "26Hz", "--excitation", "10mN", "--kappa", "0.3",
          "--duration", "5s"])
    out = capsys.readouterr().out
    assert "fundamental-harmonic amplitude" in out and "half peak-to-peak" in out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--frequency", "16", "--excitation", "5mN"], "no unit"),
        (["--frequency", "16Hz", "--excitation", "5Hz"], "expected force or acceleration"),
        (["--frequency", "16Hz", "--excitation", "5mN", "--kappa", "-1"], "--kappa must be > 0"),
        (["--frequency", "16Hz", "--excitation", "5mN", "--initial", "1mm"], "DISPLACEMENT"),
    ],
)
def test_errors_are_one_line(args, message, capsys):
    assert main(["simulate", *args]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and err.count("\n") == 1


@pytest.mark.slow
def test_entry_point_runs():
    out = subprocess.run([sys.executable, "-m", "rig.cli", "simulate", "--frequency", "26Hz",
                          "--excitation", "30.4mN", "--kappa", "0.0426", "--preload-ratio", "1.10",
                          "--duration", "6s", "--json"], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout)["periodic"] is True


@pytest.mark.slow
@pytest.mark.parametrize("force_mn", [1.7, 5.0])
def test_small_responses_are_periodic_and_agree_with_eq_4_10(capsys, force_mn):
    """0.5 and 1.5 mm/s: the periodicity verdict works on the low-passed velocity (the sensor
    noise is broadband), so small responses are measured like large ones; the reference is an
    independent DOP853 integration of eq 4.10 (tests/reference.py)."""
    from sim.motor import paper_motor
    from tests.reference import reference

    assert main(["simulate", "--frequency", "16Hz", "--excitation", f"{force_mn}mN",
                 "--spring", "42.1kN/m", "--ideal-shaker", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    ref = reference(paper_motor(spring_stiffness=42.1e3, preload_ratio=0.0), 16.0,
                    force_mn * 1e-3)
    assert out["periodic"] and out["harmonic_power_share"] > 0.95
    assert out["velocity_amplitude_mm_s"] == pytest.approx(ref.velocity * 1e3, rel=0.01)
