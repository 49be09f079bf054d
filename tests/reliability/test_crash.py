"""Crash durability: a run killed with SIGKILL leaves a log that `rig info` calls crashed and
`rig recover` turns into a complete, indexed MCAP; at most the last chunk (about a second of
rig time) is lost. The seconds lost at each kill point are printed."""

import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader

from analysis.recording import read
from rig.cli import main as rig_main
from tests.rig.helpers import protocol_text

CHILD = Path(__file__).with_name("kill_child.py")
PROTOCOL = """\
    - dwell: {frequency: 16 Hz, excitation: 20 mN, settle: 2 s, record: 60 s}
    """


@pytest.mark.parametrize("kill_at", [0.6, 3.3, 17.9, 41.2])
def test_sigkill_loses_at_most_the_last_chunk(tmp_path, kill_at, capsys):
    proto = tmp_path / "p.yaml"
    proto.write_text(protocol_text(PROTOCOL))
    log = tmp_path / "run.mcap"
    res = subprocess.run([sys.executable, str(CHILD), str(proto), str(log), str(kill_at)],
                         capture_output=True, text=True, cwd=Path(__file__).parents[2])
    assert res.returncode == -9, res.stderr  # killed by SIGKILL
    killed_at = float(Path(str(log) + ".killed_at").read_text())
    rec = read(log)
    assert not rec.complete and rec.outcome == "crashed"
    kept = rec.duration_s
    lost = killed_at - kept
    with capsys.disabled():
        print(f"\n  killed at {killed_at:.2f} s of rig time: log readable to {kept:.2f} s, "
              f"lost {lost:.2f} s")
    assert lost <= 1.0 + 2 * 256 / rec.sample_rate_hz  # one chunk (1 s) plus a block
    assert rig_main(["info", str(log)]) == 4
    out = tmp_path / "recovered.mcap"
    assert rig_main(["recover", str(log), "--out", str(out)]) == 0
    fixed = read(out)
    assert fixed.complete and fixed.outcome == "crashed"
    assert fixed.index.size == rec.index.size
    with open(out, "rb") as fh:  # the mcap library's own (indexed, seeking) reader
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert summary is not None
        if rec.block_index.size:
            assert summary.chunk_indexes  # indexed
        n_raw = sum(1 for _ in reader.iter_messages(topics=["/raw"]))
        assert n_raw == rec.block_index.size
    assert rig_main(["info", str(out)]) == 0
