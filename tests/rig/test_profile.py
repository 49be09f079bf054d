"""Sine profiles (issue 28): pieces at a constant displacement, velocity or acceleration with
their crossovers, against the closed forms, and held on the simulated rig as the log shows
(the offline tracking filter's base acceleration against the profile by hand)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from rig.cli import main
from rig.control.sine_profile import SineProfile
from rig.files.protocol import load_protocol
from rig.files.yamlfile import FileError

G = 9.80665
PROFILE = Path(__file__).resolve().parents[2] / "protocols" / "profile-5-100hz-k2370kN-p0.yaml"


def test_crossovers_are_where_the_pieces_accelerations_meet():
    d, v, a = 0.2e-3, 5e-3, 0.05 * G
    # by hand: 0.2 mm and 0.05 g meet at sqrt(0.4903325 / 0.0002) / 2 pi = 7.8804 Hz
    p = SineProfile.of([("displacement", d, None), ("acceleration", a, None)], 5, 100)
    assert p.crossovers == pytest.approx((7.8804,), abs=1e-4)
    p = SineProfile.of([("displacement", d, None), ("velocity", v, None),
                        ("acceleration", a, None)], 1, 100)
    f1, f2 = p.crossovers
    assert f1 == pytest.approx(v / (2 * math.pi * d)) and f2 == pytest.approx(a / (2 * math.pi * v))
    for f in p.crossovers:  # continuous there
        lo, hi = p.piece(f - 1e-9), p.piece(f + 1e-9)
        assert lo.acceleration(f) == pytest.approx(hi.acceleration(f), rel=1e-9)
    assert p.acceleration(2.0) == pytest.approx(d * (2 * math.pi * 2.0) ** 2)
    assert p.acceleration(50.0) == pytest.approx(a)


@pytest.mark.parametrize("pieces, words", [
    ("[{acceleration: 0.05 g}, {acceleration: 0.1 g}]", "give this one's end"),
    ("[{displacement: 10 mm}, {acceleration: 0.05 g}]", "outside"),
    ("[{displacement: 0.2 mm, acceleration: 0.05 g}]", "one of displacement"),
])
def test_a_profile_that_cannot_be_says_where(tmp_path, pieces, words):
    text = PROFILE.read_text().replace(
        "      profile:\n        - displacement: 0.2 mm\n"
        "        - {acceleration: 0.05 g, alarm_band: 0.5 dB, abort_band: 2 dB}\n",
        f"      profile: {pieces}\n")
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("rig: rigs/", f"rig: {PROFILE.parent}/rigs/"))
    with pytest.raises(FileError) as err:
        load_protocol(bad)
    msg = str(err.value)
    assert "bad.yaml" in msg and "swept_sine" in msg and words in msg


@pytest.mark.slow
def test_the_profile_is_held_across_its_crossover(tmp_path, capsys):
    log = tmp_path / "profile.mcap"
    assert main(["run", str(PROFILE), "--yes", "--quiet", "--out", str(log)]) == 0
    capsys.readouterr()
    assert main(["analyze", str(log), "--json"]) == 0
    step = json.loads(capsys.readouterr().out)["steps"][1]
    rows = step["results"]
    fc = math.sqrt(0.05 * G / 0.2e-3) / (2 * math.pi)
    below = [r for r in rows if r["frequency_hz"] < fc]
    above = [r for r in rows if r["frequency_hz"] > fc]
    assert below and above and {r["direction"] for r in rows} == {"up", "down"}
    for r in rows:
        f = r["frequency_hz"]
        want = 0.2e-3 * (2 * math.pi * f) ** 2 if f < fc else 0.05 * G
        db = 20 * math.log10(r["base_acceleration_g"] * G / want)
        assert abs(db) < 0.5, (f, db)
    assert step["validity"]["valid"]
    # the acceleration piece's own bands were in force over it, the protocol's below it
    from analysis.recording import read

    sweeping = [c for c in read(log).control if c["segment"].startswith("sweep")]
    assert {c.get("alarm_band_db") for c in sweeping if c["frequency_hz"] > 1.05 * fc} == {0.5}
    assert {c.get("abort_band_db") for c in sweeping if c["frequency_hz"] > 1.05 * fc} == {2.0}
    assert {c.get("alarm_band_db") for c in sweeping if c["frequency_hz"] < 0.95 * fc} == {None}


def test_rig_check_draws_the_profile_before_any_io(tmp_path, capsys):
    assert main(["check", str(PROFILE), "--plot", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "crossover 7.88 Hz" in out
    [png] = list(tmp_path.glob("*-profile.png"))
    assert png.stat().st_size > 10_000


@pytest.mark.slow
def test_a_stepped_sine_takes_each_frequencys_level_from_the_profile(tmp_path, capsys):
    proto = tmp_path / "stepped.yaml"
    proto.write_text(f"""spec: 1
name: stepped-profile
rig: {PROFILE.parent / "rigs" / "harne-wang-2015.yaml"}
specimen: {{spring_stiffness: 2370 kN/m, preload_ratio: 0}}
limits: {{base_acceleration: 1 g, drive: 1 V, response_velocity: 1000 mm/s}}
steps:
  - stepped_sine: {{frequencies: [5 Hz, 7 Hz, 10 Hz, 40 Hz], settle: 1 s, record: 1 s,
                   profile: [{{displacement: 0.2 mm}}, {{acceleration: 0.05 g}}]}}
""")
    log = tmp_path / "stepped.mcap"
    assert main(["run", str(proto), "--yes", "--quiet", "--out", str(log)]) == 0
    capsys.readouterr()
    assert main(["analyze", str(log), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["steps"][0]["results"]
    from sim.motor import MotorParams

    m = MotorParams(spring_stiffness=2370e3)
    fc = math.sqrt(0.05 * G / 0.2e-3) / (2 * math.pi)
    assert [r["frequency_hz"] for r in rows] == [5.0, 7.0, 10.0, 40.0]
    for r in rows:
        f = r["frequency_hz"]
        a = 0.2e-3 * (2 * math.pi * f) ** 2 if f < fc else 0.05 * G
        assert r["excitation_mN"] == pytest.approx(m.modal_force(a) * 1e3, rel=0.01), f


def test_a_pieces_own_bands_replace_the_protocols_in_the_safety_monitor():
    from drivers.base import ChannelInfo, Role
    from rig.control.safety import ABORT, ALARM, OK, SafetyLimits, SafetyMonitor
    from rig.control.sine import ControlState

    chans = (ChannelInfo("a", "m/s^2", 100.0, role=Role.BASE_ACCELERATION),
             ChannelInfo("v", "m/s", 10.0, role=Role.BEAM_VELOCITY))

    def verdicts(bands, error_db, blocks=8):
        mon = SafetyMonitor(SafetyLimits(base_acceleration=50.0, drive=1.0,
                                         response_velocity=5.0), chans, 4096.0)
        state = ControlState(frequency_hz=20.0, target=1.0, measured=10 ** (error_db / 20),
                             drive=0.1, gain=10.0, ready=True, saturated=False)
        return [mon.check_control(state, 0.1, 10.0, bands).level for _ in range(blocks)]

    assert set(verdicts(None, 0.7)) == {OK}  # within the protocol's 1 dB
    assert verdicts((0.5, 2.0), 0.7)[0] == ALARM  # beyond the piece's 0.5 dB
    assert ABORT not in verdicts((0.5, 2.0), 1.5)  # within its 2 dB abort band
    assert ABORT in verdicts((0.5, 2.0), 2.5)  # beyond it for the hold time
    assert ABORT not in verdicts(None, 2.5)  # the protocol's 3 dB
