"""Crash durability: a run killed with SIGKILL leaves a log that `rig info` calls crashed and
`rig recover` turns into a complete, indexed MCAP; at most the last chunk (0.25 s of rig time)
and the block being read are lost, and the first data are on disk 0.25 s after the drive
starts. Twenty kill times drawn at random (seeded), two of them in the first second; the
seconds lost at each and the maximum are printed."""

import random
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


KILLS = sorted({0.3, 0.8, *(round(x, 2) for x in random.Random(2026).sample(
    [t / 100 for t in range(100, 6000)], 18))})
LOSSES: list[float] = []


@pytest.mark.slow
@pytest.mark.parametrize("kill_at", KILLS)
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
    LOSSES.append(lost)
    with capsys.disabled():
        print(f"\n  killed at {killed_at:.2f} s of rig time: log readable to {kept:.2f} s, "
              f"lost {lost:.2f} s (the largest of {len(LOSSES)} kills so far: "
              f"{max(LOSSES):.2f} s)")
    block = 256 / rec.sample_rate_hz
    assert lost <= 0.25 + 2 * block  # one chunk (0.25 s) plus the block being read
    assert kept >= min(killed_at, 0.25) - block  # the first data are on disk within 0.25 s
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
