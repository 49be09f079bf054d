"""What a backend or a subscriber adds through the contract: subscribers passed to a run or
installed (``rig run --with``), records that carry their step, the supervisor's worker started
with the command's own arguments, and the optional emergency zero and monitor attachment."""

import json
import sys
from dataclasses import dataclass

import pytest

from drivers.base import EmergencyZero, MonitorAttachable
from drivers.registry import BackendRegistry
from rig.cli import main as rig_main
from rig.files.protocol import load_protocol
from rig.planning.plan import plan
from rig.run.records import DriveBlock, Event, InputBlock, SegmentStart
from rig.session.assemble import run_protocol
from tests.rig.helpers import protocol_text

TWO_STEPS = """\
    - dwell: {frequency: 16 Hz, excitation: 10 mN, settle: 0.5 s, record: 1 s}
    - dwell: {frequency: 26 Hz, excitation: 10 mN, settle: 0.5 s, record: 1 s}
    """


def write(tmp_path, steps=TWO_STEPS):
    path = tmp_path / "p.yaml"
    path.write_text(protocol_text(steps))
    return path


class Keep:
    """A subscriber that keeps every record."""

    name = "keep"
    essential = False

    def __init__(self):
        self.records = []

    def __call__(self, record):
        self.records.append(record)


def test_run_protocol_takes_subscribers_and_every_record_knows_its_step(tmp_path):
    keep = Keep()
    result, log = run_protocol(plan(load_protocol(write(tmp_path))), out=str(tmp_path),
                               subscribers=[keep])
    assert result.outcome == "completed"
    # the step of each record, from the segment starts alone (their drive index ranges)
    starts = [r for r in keep.records if isinstance(r, SegmentStart)]
    assert {s.step for s in starts} == {0, 1}
    first_of_step1 = min(s.drive_index for s in starts if s.step == 1)
    drives = [r for r in keep.records if isinstance(r, DriveBlock)]
    for d in drives:
        inside = [s for s in starts if s.drive_index <= d.index < s.drive_index + s.samples]
        if inside:
            assert d.step == inside[0].step
    assert {d.step for d in drives if d.index >= first_of_step1} >= {1}
    inputs = [r for r in keep.records if isinstance(r, InputBlock)]
    last_end = max(r.index for r in keep.records if isinstance(r, Event) and r.kind == "step_end")
    assert {i.step for i in inputs} == {-1, 0, 1}
    assert all(i.index >= last_end for i in inputs if i.step == -1)  # only the run's end
    ends = [e for e in keep.records if isinstance(e, Event) and e.kind == "step_end"]
    assert [e.step for e in ends] == [0, 1] == [e.fields["step"] for e in ends]
    run_end = [e for e in keep.records if isinstance(e, Event) and e.kind == "run_end"]
    assert run_end[0].step == -1  # after the last step


def test_rig_run_with_events_writes_the_events_beside_the_log(tmp_path, capsys):
    code = rig_main(["run", str(write(tmp_path)), "--yes", "--quiet", "--out",
                     str(tmp_path / "runs"), "--with", "events"])
    assert code == 0
    [log] = (tmp_path / "runs").glob("*.mcap")
    lines = [json.loads(x) for x in (tmp_path / "runs" / (log.name + ".events.jsonl"))
             .read_text().splitlines()]
    kinds = [x["kind"] for x in lines]
    assert kinds[0] == "run_start" and kinds[-1] == "run_end"
    assert [x["step"] for x in lines if x["kind"] == "step_start"] == [0, 1]
    assert all(x["step"] == 1 for x in lines if x["kind"] == "loop_check" and x["t"] > 5)


def test_an_unknown_with_name_is_refused_before_anything_is_opened(tmp_path, capsys):
    code = rig_main(["run", str(write(tmp_path)), "--yes", "--quiet", "--out",
                     str(tmp_path / "runs"), "--with", "nosuch"])
    err = capsys.readouterr().err
    assert code == 2 and "--with nosuch" in err and "installed: events" in err
    assert not (tmp_path / "runs").exists()


def test_the_supervised_worker_gets_the_commands_own_arguments(tmp_path, monkeypatch):
    """Every option reaches the worker, whatever options rig run grows: the worker's argv is
    the command's own, plus --worker."""
    from rig.session import supervisor

    seen = {}

    def fake(argv, zero, **kw):
        seen["argv"], seen["zero"] = argv, zero()
        return supervisor.Verdict(0, 0, False, "", "", None, 0.0)

    monkeypatch.setattr(supervisor, "supervise", fake)
    args = ["run", str(write(tmp_path)), "--yes", "--quiet", "--supervisor", "on", "--out",
            str(tmp_path), "--with", "events", "--no-vibrometer", "--backend", "sim"]
    assert rig_main(args) == 0
    assert seen["argv"] == [sys.executable, "-m", "rig.cli", *args, "--worker"]
    assert seen["zero"] is None  # the simulated rig has no output outside its worker


# ---- the contract's optional parts -------------------------------------------------------------


@dataclass
class Zeroes:
    calls: list

    def emergency_zero(self, spec, request):
        self.calls.append((spec.prefix, spec.target, request))
        return True


def test_emergency_zero_is_asked_of_whichever_backend_the_spec_names():
    calls = []
    reg = BackendRegistry()
    reg.register("fake", Zeroes(calls))
    reg.register("plain", object())
    assert reg.emergency_zero("fake:Dev7", "the request") is True
    assert calls == [("fake", "Dev7", "the request")]
    assert reg.emergency_zero("plain", None) is None  # it has none
    assert reg.emergency_zero("nosuch", None) is None
    assert reg.emergency_zero("sim", None) is None

    class Raises:
        @classmethod
        def emergency_zero(cls, spec, request):
            raise RuntimeError("driver gone")

    reg.register("broken", Raises)
    assert reg.emergency_zero("broken", None) is False  # never raises


def test_the_ni_backend_has_both_optional_parts_and_the_simulated_rig_needs_neither():
    from drivers.daq import DaqBackend
    from sim.backend import SimBackend

    assert isinstance(DaqBackend, EmergencyZero) and hasattr(DaqBackend, "attach_monitor")
    assert not hasattr(SimBackend, "emergency_zero")
    assert MonitorAttachable is not None


def test_the_ni_emergency_zero_writes_0_v_through_a_fresh_task(tmp_path, monkeypatch):
    from drivers import daq
    from tests.drivers.fake_daqmx import FakeDevice

    terminal = tmp_path / "ao0.txt"
    device = FakeDevice(output_file=terminal)
    monkeypatch.setattr(daq, "load_daqmx", device.namespace)
    proto = load_protocol(write(tmp_path))
    request = proto.rig.backend_request(proto.motor())
    assert BackendRegistry.from_entry_points().emergency_zero("nidaq:cDAQ1", request) is True
    assert [float(x) for x in terminal.read_text().split()][-1] == 0.0


def test_a_hardware_backend_without_a_monitor_attachment_is_refused_before_any_drive(tmp_path):
    from rig.errors import UsageError
    from rig.session.assemble import watch_vibrometer

    class NoMonitor:
        info = type("I", (), {"description": "a rig without it"})()
        stopped = False

        def stop(self):
            self.stopped = True

    b = NoMonitor()
    with pytest.raises(UsageError, match="cannot watch the vibrometer"):
        watch_vibrometer(plan(load_protocol(write(tmp_path))), b)
    assert b.stopped
