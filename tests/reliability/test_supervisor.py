"""What cannot be caught: the worker of a run dies (SIGKILL) and the supervisor puts 0 V on the
output at once and records it where ``rig info`` and ``rig recover`` find it."""

import json
import sys
from pathlib import Path

import pytest

from analysis.recording import read
from drivers.daq import zero_output
from rig.cli import main as rig_main
from rig.files.protocol import load_protocol
from rig.session.supervisor import SIDECAR_SUFFIX, supervise
from tests.drivers.fake_daqmx import FakeDevice
from tests.rig.helpers import protocol_text

ROOT = Path(__file__).parents[2]
CHILD = Path(__file__).with_name("supervised_child.py")
DWELL = "    - dwell: {frequency: 16 Hz, excitation: 20 mN, settle: 2 s, record: 20 s}\n"


@pytest.mark.slow
def test_the_supervisor_zeros_the_ni_output_after_a_sigkill(tmp_path, capsys):
    proto = tmp_path / "p.yaml"
    proto.write_text(protocol_text(DWELL))
    log, terminal = tmp_path / "run.mcap", tmp_path / "ao0.txt"
    req = load_protocol(proto).rig.backend_request(load_protocol(proto).motor())
    # the supervisor's own view of the device: a fresh fake sharing the AO terminal's file
    supervisor_device = FakeDevice(output_file=terminal)
    verdict = supervise(
        [sys.executable, str(CHILD), str(proto), str(log), str(terminal), "6.0"],
        lambda: zero_output(supervisor_device.namespace(), req.ao_physical, req.ao_range_v))
    values = [float(x) for x in terminal.read_text().split()]
    with capsys.disabled():
        print(f"\n  worker {verdict.signal}: the output was {values[-2]:+.3f} V when it died; "
              f"0 V written {verdict.zeroed_after_s * 1e3:.2f} ms after the supervisor saw it")
    assert verdict.died and verdict.signal == "SIGKILL" and verdict.exit_code == 3
    assert abs(values[-2]) > 0.01  # the worker left the output driven ...
    assert values[-1] == 0.0 and verdict.output_zeroed  # ... the supervisor zeroed it
    note = json.loads(Path(str(log) + SIDECAR_SUFFIX).read_text())
    assert note["signal"] == "SIGKILL" and note["output_zeroed"] is True
    assert "0 V" in note["what"]
    # rig info and rig recover find it
    assert rig_main(["info", str(log)]) == 4
    assert "supervisor" in capsys.readouterr().out
    out = tmp_path / "fixed.mcap"
    assert rig_main(["recover", str(log), "--out", str(out)]) == 0
    fixed = read(out)
    assert fixed.complete and "supervisor set the output to 0 V" in fixed.end["reason"]


@pytest.mark.slow
def test_the_simulated_rig_under_the_supervisor(tmp_path, capsys):
    """The simulator's equivalent: its output is part of the worker and dies with it; the
    supervisor says so, the exit status is an error, the log is recovered."""
    proto = tmp_path / "p.yaml"
    proto.write_text(protocol_text(DWELL))
    code = rig_main(["run", str(proto), "--yes", "--quiet", "--supervisor", "on", "--out",
                     str(tmp_path), "--backend", "sim:faults=process_kill@5s"])
    screen = capsys.readouterr()
    assert code == 3
    assert "worker died (SIGKILL)" in screen.err and "no output to zero" in screen.err
    (log,) = tmp_path.glob("*.mcap")
    rec = read(log)
    assert not rec.complete and rec.duration_s > 4.0
    note = json.loads(Path(str(log) + SIDECAR_SUFFIX).read_text())
    # the simulated rig has no emergency zero: nothing to zero outside the worker
    assert note["signal"] == "SIGKILL" and note["output_zeroed"] is None
    assert "no output outside the worker" in note["what"]
    assert rig_main(["recover", str(log), "--out", str(tmp_path / "fixed.mcap")]) == 0


@pytest.mark.slow
def test_a_clean_end_under_the_supervisor_keeps_its_outcome(tmp_path, capsys):
    proto = tmp_path / "p.yaml"
    proto.write_text(protocol_text("    - dwell: {frequency: 16 Hz, excitation: 5 mN, "
                                   "settle: 0.5 s, record: 1 s}\n"))
    for spec, want in (("sim", 0), ("sim:faults=accel_open@1.5s", 4)):
        assert rig_main(["run", str(proto), "--yes", "--quiet", "--supervisor", "on", "--out",
                         str(tmp_path / spec.replace(":", "_")), "--backend", spec]) == want
    assert not list(tmp_path.rglob("*" + SIDECAR_SUFFIX))
