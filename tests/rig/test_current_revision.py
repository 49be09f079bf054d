"""Revisions that runs use (issue 25, item 1): a calibration's revision waits until a person
accepts it; from then on the runs of a protocol that names the rig file use it.

The simulated rig's accelerometer is truly 97.2 mV/g while the rig file says 100 mV/g (its
``simulator.actual`` section). Uncalibrated, the controller holds the *measured* acceleration
on target, so the true one is 100/97.2 of it; calibrated, the true one is on target. The drive
the controller needs (the shaker is linear) and the low-level response of the stiff beam in
the lab frame (the vibrometer's own signal) scale with the true acceleration: both change by
the calibrated factor. (The response relative to the supports does not: the supports' motion
is the accelerometer's, and is itself corrected.)
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from analysis.recording import read
from drivers.base import STANDARD_GRAVITY, Role
from rig.files.config import load_rig
from tests.rig.helpers import RIG, cli

HIDDEN = "  actual: {sensitivity: 97.2 mV/g}\n"
PROTOCOL = """spec: 1
name: low-dwell
rig: lab-rig.yaml
specimen: {spring_stiffness: 2370 kN/m, preload_ratio: 0.0}
limits: {base_acceleration: 2 g, drive: 2 V, response_velocity: 2500 mm/s}
steps:
  - dwell: {frequency: 26 Hz, excitation: 2 mN, settle: 2 s, record: 2 s}
"""



def _steady(log) -> tuple[float, float, dict]:
    """(mean drive amplitude V over the record, the vibrometer's lab-frame velocity amplitude
    at 26 Hz over it, m/s: independent of the accelerometer, the log's rig metadata)."""
    rec = read(log)
    rec_t = [c for c in rec.control if c["segment"] == "record"]
    drive = float(np.mean([c["drive_v"] for c in rec_t]))
    seg = next(s for s in rec.segments if s.segment.label == "record")
    lo = seg.drive_index + rec.run.ai_latency_samples
    span = rec.span(lo, lo + seg.samples)
    t = rec.index[span] / rec.sample_rate_hz
    x = rec.channel(Role.BEAM_VELOCITY)[span]
    basis = np.column_stack([np.ones(t.size), np.cos(2 * np.pi * 26 * t),
                             np.sin(2 * np.pi * 26 * t)])
    c = np.linalg.lstsq(basis, x, rcond=None)[0]
    v = float(np.hypot(c[1], c[2]))
    rig = rec.metadata["rig"]
    acc = next(c for c in rig["config"]["channels"] if c["role"] == Role.BASE_ACCELERATION)
    return drive, v, {"sensitivity": acc["sensitivity"], "rig": rig}


@pytest.fixture
def lab(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    text = RIG.read_text().replace("simulator:\n", "simulator:\n" + HIDDEN)
    (tmp_path / "lab-rig.yaml").write_text(text)
    (tmp_path / "dwell.yaml").write_text(PROTOCOL)
    return tmp_path


def test_a_revision_waits_until_accepted_and_is_then_what_runs_use(lab):
    code, out = cli("calibrate", "accelerometer", "--rig", "lab-rig.yaml", "--yes",
                     "--out", "logs")
    assert code == 0 and "not current yet" in out
    new = lab / "lab-rig.r2.yaml"
    s_new = load_rig(new)[0].channel("base_acceleration").sensitivity
    s_old = load_rig(lab / "lab-rig.yaml")[0].channel("base_acceleration").sensitivity
    assert s_new * STANDARD_GRAVITY == pytest.approx(0.0972, rel=0.01)

    # not accepted: nothing changes, and rig check says a revision waits
    code, out = cli("check", "dwell.yaml")
    assert code == 0 and re.search(r"revision 2 waits to be accepted", out)
    assert cli("run", "dwell.yaml", "--yes", "--quiet", "--out", "before.mcap")[0] == 0
    drive1, v1, meta1 = _steady(lab / "before.mcap")
    assert meta1["sensitivity"] == pytest.approx(s_old) and meta1["rig"]["revision"] == 1

    code, out = cli("accept", str(new), "--yes", "--operator", "A. Tester")
    assert code == 0 and "accepted" in out
    code, out = cli("check", "dwell.yaml")
    assert "waits" not in out and "revision 2" in out
    code, out = cli("run", "dwell.yaml", "--yes", "--quiet", "--out", "after.mcap")
    assert code == 0 and "(revision 2, current)" in out
    drive2, v2, meta2 = _steady(lab / "after.mcap")
    assert meta2["sensitivity"] == pytest.approx(s_new) and meta2["rig"]["revision"] == 2
    factor = s_new / s_old  # the true acceleration's change
    assert drive2 / drive1 == pytest.approx(factor, rel=0.003)
    assert v2 / v1 == pytest.approx(factor, rel=0.01)
    code, out = cli("info", "after.mcap")
    assert "revision 2" in out


def test_a_protocol_pinned_to_an_older_revision_is_warned_of(lab):
    assert cli("calibrate", "accelerometer", "--rig", "lab-rig.yaml", "--yes", "--accept",
                "--out", "logs")[0] == 0
    pinned = PROTOCOL.replace("rig: lab-rig.yaml", "rig: lab-rig.r1.yaml")
    (lab / "lab-rig.r1.yaml").write_text((lab / "lab-rig.yaml").read_text())
    (lab / "pinned.yaml").write_text(pinned)
    code, out = cli("check", "pinned.yaml")
    assert code == 0
    assert "WARNING: revision 1 is pinned; the current revision is 2" in out
    code, out = cli("run", "pinned.yaml", "--yes", "--quiet", "--out", "pinned.mcap")
    assert code == 0 and "WARNING: revision 1 is pinned" in out
    assert "NOT the current revision 2" in cli("info", "pinned.mcap")[1]


def test_a_calibration_dates_its_sensor_and_an_overdue_one_is_warned_of(lab):
    import datetime as dt

    assert cli("calibrate", "accelerometer", "--rig", "lab-rig.yaml", "--yes", "--accept",
                "--out", "logs")[0] == 0
    acc = load_rig(lab / "lab-rig.r2.yaml")[0].channel("base_acceleration")
    today = dt.datetime.now(dt.UTC).date()
    assert acc.calibrated == today.isoformat()
    assert dt.date.fromisoformat(acc.due) - today == dt.timedelta(days=365)
    # the same sensor, due long ago
    text = (lab / "lab-rig.yaml").read_text().replace(
        "    sensitivity: 100 mV/g", "    due: 2020-01-01\n    sensitivity: 100 mV/g", 1)
    (lab / "old-rig.yaml").write_text(text)
    (lab / "old.yaml").write_text(PROTOCOL.replace("rig: lab-rig.yaml", "rig: old-rig.yaml"))
    code, out = cli("check", "old.yaml")
    assert code == 0 and "channel acceleration's calibration was due on 2020-01-01" in out
    code, out = cli("run", "old.yaml", "--yes", "--quiet", "--strict", "--out", "strict.mcap")
    assert code == 2 and "refused with --strict" in out and not (lab / "strict.mcap").exists()
    code, out = cli("run", "old.yaml", "--yes", "--quiet", "--out", "warned.mcap")
    assert code == 0 and "was due on 2020-01-01" in out


def test_a_pointer_to_a_missing_revision_is_a_clear_error(lab):
    (lab / "lab-rig.current").write_text("revision: 2\nfile: lab-rig.r2.yaml\n")
    code, out = cli("check", "dwell.yaml")
    assert code == 2
    assert "lab-rig.current:2: file: " in out and "the current revision is missing" in out
