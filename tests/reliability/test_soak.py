"""Soak: two hours of rig time on the simulated rig at full speed. Memory stays flat (resident
memory at 5 min and at 2 h printed), sample indices and timestamps do not drift, and the log is
complete. Under two minutes of wall time (100 s on this machine)."""

import os

import psutil
import pytest
from mcap.reader import make_reader

from analysis.log_messages import LogMessages
from analysis.logformat import decode_block
from tests.rig.helpers import make_run, protocol_text

HOURS = float(os.environ.get("RIG_SOAK_HOURS", "2"))


@pytest.mark.slow
def test_two_hours_of_rig_time(tmp_path, capsys):
    seconds = HOURS * 3600
    text = protocol_text(f"""\
        - dwell: {{frequency: 16 Hz, excitation: 20 mN, settle: 2 s, record: {seconds:.0f} s}}
        """)
    proc = psutil.Process()
    rss = {}
    early = min(300.0, seconds / 2)  # 5 min into the run

    def progress(p):
        for mark in (early, seconds):
            if mark not in rss and p.elapsed_s >= mark:
                rss[mark] = proc.memory_info().rss

    runner, backend, log = make_run(tmp_path, text, progress=progress, progress_every_s=5.0)
    result = runner.run()
    assert result.outcome == "completed", result.reason
    assert result.duration_s >= seconds
    rate = backend.info.sample_rate_hz
    with open(log, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        ends = [m for m in reader.iter_metadata() if m.name == "end"]
        assert ends and ends[0].metadata["outcome"] == "completed"
        start = int(next(m for m in reader.iter_metadata() if m.name == "run")
                    .metadata["start_unix_ns"])
        raw_id = next(k for k, c in summary.channels.items() if c.topic == "/raw")
        n_raw = summary.statistics.channel_message_counts[raw_id]
        # the last raw block: its index is exactly (blocks - 1) * block size and its log time
        # is the start plus index / rate, with no drift after two hours
        last = None
        for _, _, msg in reader.iter_messages(topics=["/raw"], log_time_order=True,
                                              reverse=True):
            last = msg
            break
        index, n, _, _ = decode_block(LogMessages(), last.data)
        assert index == (n_raw - 1) * n
        assert last.log_time == start + round(index * 1e9 / rate)
    size_mb = log.stat().st_size / 1e6
    with capsys.disabled():
        print(f"\n  soak: {result.duration_s / 3600:.2f} h of rig time; RSS at 5 min "
              f"{rss[early] / 1e6:.1f} MB, at {seconds / 3600:.1f} h "
              f"{rss[seconds] / 1e6:.1f} MB; log {size_mb:.0f} MB, {n_raw} raw blocks")
    assert rss[seconds] < rss[early] * 1.10 + 20e6  # flat: within 10% (+20 MB slack)
