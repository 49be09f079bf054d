"""Drive programs: a registry where an unknown kind is an error, peaks the planner asks the
program for, the drive limit owned by the safety monitor, and logs of the format before."""

from dataclasses import dataclass, replace
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest

from analysis.recording import read
from rig.control.sine import ControlSettings
from rig.files.protocol import load_protocol
from rig.files.schema import Frequency, Model
from rig.offline.analyze import analyze
from rig.planning.plan import Segment, plan
from rig.planning.steps import StepRegistry, StepType
from rig.run.programs import (
    DriveProgram,
    Envelope,
    Peaks,
    ProgramRegistry,
    SineControl,
    UnknownProgramError,
)
from tests.rig.helpers import make_run, protocol_text, run

G = 9.80665
DATA = Path(__file__).parents[1] / "golden"


@dataclass(frozen=True)
class Chirp(DriveProgram):
    """A program no registry knows (a plugin that forgot to register it)."""

    frequency: float = 10.0
    kind: ClassVar[str] = "chirp"

    def peaks(self, prior_gain):
        return Peaks(0.1, 0.1)

    def player(self, ctx, label, previous):
        raise AssertionError("never played: the planner refuses it")


class ChirpStep(Model):
    frequency: Frequency


class ChirpType(StepType):
    name = "chirp"
    model = ChirpStep

    def segments(self, step, ctx):
        return [Segment(Chirp(step.frequency), "chirp", 1.0)]


def chirp_registry():
    reg = StepRegistry.default()
    reg.register(ChirpType())
    return reg


CHIRP = """\
    - prompt: confirm
    - chirp: {frequency: 12 Hz}
    """


def test_an_unknown_program_kind_is_refused_at_planning_with_file_line_and_key(tmp_path):
    from rig.files.yamlfile import FileError

    path = tmp_path / "p.yaml"
    path.write_text(protocol_text(CHIRP))
    proto = load_protocol(path, steps=chirp_registry())
    with pytest.raises(FileError) as info:
        plan(proto)
    [(line, key, message)] = info.value.problems
    text = path.read_text().splitlines()
    assert "chirp:" in text[line - 1]  # the line of the step that made it
    assert key == "steps[1].chirp"
    assert "unknown drive program 'chirp'" in message and "random" in message
    assert str(path) in str(info.value)


def test_rig_check_refuses_an_unknown_program_kind(tmp_path, monkeypatch, capsys):
    from rig.cli import main

    path = tmp_path / "p.yaml"
    path.write_text(protocol_text(CHIRP))
    reg = chirp_registry()
    monkeypatch.setattr(StepRegistry, "default", classmethod(lambda cls: reg))
    code = main(["check", str(path)])
    err = capsys.readouterr().err
    assert code == 2
    line = next(i for i, t in enumerate(path.read_text().splitlines(), 1) if "chirp:" in t)
    assert f"{path}:{line}" in err and "steps[1].chirp" in err
    assert "unknown drive program 'chirp'" in err


def test_the_registry_refuses_unknown_kinds_and_duplicates():
    reg = ProgramRegistry.default()
    assert {"check", "control", "free", "open", "random", "prompt"} <= set(reg.kinds)
    with pytest.raises(UnknownProgramError, match="unknown drive program 'chirp'"):
        reg.check(Chirp())
    with pytest.raises(UnknownProgramError, match="unknown drive program 'chirp'"):
        reg.from_record("chirp", {})
    with pytest.raises(ValueError, match="registered already"):
        reg.register(SineControl)
    # a program that claims a known kind without being of its class is not that kind
    fake = type("Fake", (Chirp,), {"kind": "control"})()
    with pytest.raises(UnknownProgramError):
        reg.check(fake)


def test_a_program_round_trips_through_its_logged_fields():
    from analysis.chirp import SweepLaw

    reg = ProgramRegistry.default()
    p = SineControl(16.0, Envelope("ramp", 0.1, 2.0, 3.0), sweep=SweepLaw("log", 16.0, 32.0, 0.1))
    assert reg.from_record(p.kind, p.fields()) == p


def test_the_planner_asks_the_programs_for_their_peaks(tmp_path):
    """A sine control segment's peak drive is its peak target over the prior gain at its
    frequency (the rig file's shaker model, asked here directly)."""
    path = tmp_path / "p.yaml"
    path.write_text(protocol_text("""\
        - dwell: {frequency: 26 Hz, excitation: 0.5 g, settle: 1 s, record: 1 s}
        """))
    proto = load_protocol(path)
    [step] = plan(proto, predict=False).steps
    gain = proto.rig.shaker_model(proto.motor()).gain_magnitude(26.0)
    assert step.peak_acceleration == pytest.approx(0.5 * G)
    assert step.peak_drive == pytest.approx(0.5 * G / gain)


# ---- safety owns the drive limit -------------------------------------------------------------


def test_the_drive_limit_is_enforced_by_safety_with_the_controllers_clamp_disabled(tmp_path):
    """The controller's own clamp raised to 50 V (off), the safety monitor's limit 0.25 V: a
    dwell that needs more aborts on the drive limit, and nothing beyond 0.25 V is written."""
    text = protocol_text("""\
        - dwell: {frequency: 26 Hz, excitation: 0.6 g, settle: 2 s, record: 2 s}
        """)
    runner, backend, log = make_run(tmp_path, text)
    s = runner.settings
    runner.settings = replace(s, control=replace(s.control, drive_limit_v=50.0),
                              safety=replace(s.safety, drive=0.25))
    runner.safety.limits = runner.settings.safety
    runner._ctx.settings = runner.settings
    assert runner.controller.settings.drive_limit_v == 50.0  # the clamp is off
    result = runner.run()
    rec = read(log)
    assert result.outcome == "aborted" and "drive limit" in result.reason
    assert "control program" in result.reason and "0.25 V" in result.reason
    assert np.max(np.abs(rec.drive)) <= 0.25 * (1 + 1e-9)
    assert np.all(rec.drive[-256:] == 0.0) and backend.output_voltage == 0.0
    assert any(e["kind"] == "ramp_down" for e in rec.events)


def test_without_the_safety_limit_the_same_dwell_completes(tmp_path):
    """The test above fails for the right reason: with the limit at the protocol's 2 V the
    dwell needs less than that and completes."""
    text = protocol_text("""\
        - dwell: {frequency: 26 Hz, excitation: 0.6 g, settle: 2 s, record: 2 s}
        """)
    result, backend, rec, _ = run(tmp_path, text)
    assert result.outcome == "completed", result.reason
    assert 0.25 < np.max(np.abs(rec.drive)) < 2.0


def test_a_non_finite_drive_sample_is_beyond_the_limit():
    from drivers.base import ChannelInfo, Role
    from rig.control.safety import ABORT, OK, SafetyLimits, SafetyMonitor

    chans = (ChannelInfo("a", "m/s^2", 100.0, role=Role.BASE_ACCELERATION),
             ChannelInfo("v", "m/s", 10.0, role=Role.BEAM_VELOCITY))
    mon = SafetyMonitor(SafetyLimits(base_acceleration=50.0, drive=1.0,
                                     response_velocity=5.0), chans, 4096.0)
    assert mon.check_drive(np.full(8, 0.5)).level == OK
    assert mon.check_drive(np.array([0.1, np.nan])).level == ABORT
    assert mon.check_drive(np.array([0.1, 1.5])).level == ABORT
    clipped = mon.clip_drive(np.array([np.nan, 3.0, -np.inf, 0.2]))
    assert clipped.tolist() == [0.0, 1.0, -1.0, 0.2]


def test_the_controller_settings_clamp_still_holds_as_a_second_line():
    from rig.control.sine import SineController

    ctl = SineController(4096.0, ControlSettings(drive_limit_v=0.3), 0, lambda f: 1.0)
    ctl.set_frequency(20.0, 0)
    for k in range(200):
        block = ctl.drive_block(k * 256, 256, 10.0, 10.0)
    assert np.max(np.abs(block)) <= 0.3 + 1e-12


# ---- logs of the format before -----------------------------------------------------------------


@pytest.mark.slow
def test_a_log_of_the_format_before_reads_and_analyses():
    """A golden log written by the software before drive programs (rig-log-3: a 26 Hz dwell at
    10 mN after a prompt; segments as sine fields)."""
    rec = read(DATA / "rig-log-3-dwell.mcap")
    assert rec.run.format == "rig-log-3" and rec.outcome == "completed"
    kinds = [s.segment.kind for s in rec.segments]
    assert kinds == ["check", "control", "control", "control", "control"]
    record = next(s.segment for s in rec.segments if s.segment.label == "record")
    assert record.program.kind == "control" and record.frequency_hz == 26.0
    assert record.envelope.shape == "hold" and record.sweep is None
    # 10 mN of modal force is the base acceleration the participation factor gives
    assert record.envelope.a * rec.run.participation_kg == pytest.approx(10e-3, rel=1e-6)
    [_, dwell] = analyze(rec)
    [item] = dwell.results
    assert item["excitation_mN"] == pytest.approx(10.0, rel=0.02)


def test_this_format_is_written_now(tmp_path):
    result, backend, rec, _ = run(tmp_path, protocol_text("""\
        - dwell: {frequency: 26 Hz, excitation: 10 mN, settle: 0.5 s, record: 1 s}
        """))
    assert rec.run.format == "rig-log-4"
    seg = next(s.segment for s in rec.segments if s.segment.label == "record")
    assert seg.program.kind == "control"
    assert set(seg.program.fields) == {"frequency", "envelope", "sweep", "search", "profile"}
