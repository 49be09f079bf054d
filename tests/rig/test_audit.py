"""The audit trail (issue 25, item 3): who ran what on which sample, where, when, each
confirmation by whom, the software, the rig file's revision and its sensors' calibration
dates, in the log and in ``rig info``."""

from __future__ import annotations

import socket
from datetime import datetime

from analysis.recording import read
from tests.rig.helpers import RIG, cli

PROTOCOL = """spec: 1
name: audited
rig: lab-rig.yaml
specimen: {spring_stiffness: 42.1 kN/m, preload_ratio: 0.95}
limits: {base_acceleration: 2 g, drive: 2 V, response_velocity: 2500 mm/s}
steps:
  - prompt: Mount the beam.
  - dwell: {frequency: 26 Hz, excitation: 5 mN, settle: 1 s, record: 1 s}
"""



def _lab(tmp_path, lab: str = ""):
    text = RIG.read_text().replace("    sensitivity: 100 mV/g",
                                   "    calibrated: 2026-06-01\n    due: 2027-06-01\n"
                                   "    sensitivity: 100 mV/g", 1)
    (tmp_path / "lab-rig.yaml").write_text(text + lab)
    (tmp_path / "p.yaml").write_text(PROTOCOL)


def test_a_run_logs_its_audit_trail_and_rig_info_shows_it(tmp_path):
    _lab(tmp_path)
    log = tmp_path / "run.mcap"
    code, _ = cli("run", str(tmp_path / "p.yaml"), "--yes", "--quiet", "--operator",
                   "A. Tester", "--sample", "beam 7", "--out", str(log))
    assert code == 0
    rec = read(log)
    a = rec.metadata["audit"]
    assert (a["operator"], a["sample"], a["host"]) == ("A. Tester", "beam 7",
                                                       socket.gethostname())
    assert a["rig_file"] == "lab-rig.yaml" and a["rig_revision"] == 1
    assert "acceleration: calibrated 2026-06-01, due 2027-06-01" in a["sensors"]
    assert a["software"] == rec.run.software
    [ok] = [e for e in rec.events if e["kind"] == "prompt_confirmed"]
    assert ok["by"] == "--yes"
    when = datetime.fromisoformat(ok["wall_utc"].replace("Z", "+00:00")).timestamp() * 1e9
    assert rec.run.start_unix_ns <= when <= rec.end_meta.finished_unix_ns
    code, out = cli("info", str(log))
    assert "operator  A. Tester; sample beam 7" in out
    assert f"confirmed {ok['wall_utc']} by --yes: Mount the beam." in out
    assert "UTC to " in out and "revision 1" in out


def test_the_rig_files_lab_defaults_fill_what_the_options_do_not_give(tmp_path):
    _lab(tmp_path, "lab: {operator: Night shift, sample: beam 12}\n")
    log = tmp_path / "run.mcap"
    assert cli("run", str(tmp_path / "p.yaml"), "--yes", "--quiet", "--sample", "beam 13",
                "--out", str(log))[0] == 0
    a = read(log).metadata["audit"]
    assert (a["operator"], a["sample"]) == ("Night shift", "beam 13")
