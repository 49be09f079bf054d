"""Benchmark (issue 26): the block size's trade-off, measured. The rig file's ``daq.block_size``
sets it (256 samples by default). A larger block costs the loop less per second of rig time
(fewer records, fewer controller updates, fewer log messages), and makes the controller slower
to answer (an update per block) and the drive's reaction later (the queue is ``queue_blocks``
blocks, at most 0.5 s: 4 blocks up to 512 samples, 2 of 1024). The full 336 s sweep on the
simulated rig, in-process, log included, for each size: the best of ``--runs`` (3), the log's
size, the update interval and the drive's queue latency. Run: ``python
tests/bench/bench_block_size.py``. Not a timed test.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from drivers.registry import BackendRegistry
from rig.files.protocol import load_protocol
from rig.planning.plan import plan
from rig.session.assemble import engine_for
from rig.subscribers.recorder import Recorder

ROOT = Path(__file__).resolve().parents[2]
RIG = ROOT / "protocols" / "rigs" / "harne-wang-2015.yaml"
SWEEP = ROOT / "protocols" / "sweep-16hz-k42.1kN-p0.95.yaml"


def run_once(folder: Path, block: int) -> tuple[float, int, str, float, int]:
    rig = folder / f"rig-{block}.yaml"
    queue = max(2, min(4, 2048 // block))  # the rig file allows at most 0.5 s queued
    rig.write_text(RIG.read_text().replace("block_size: 256", f"block_size: {block}")
                   .replace("queue_blocks: 4", f"queue_blocks: {queue}"))
    text = SWEEP.read_text()
    proto_path = folder / f"sweep-{block}.yaml"
    proto_path.write_text("\n".join(f"rig: {rig}" if line.startswith("rig:") else line
                                    for line in text.splitlines()) + "\n")
    proto = load_protocol(proto_path)
    pl = plan(proto, predict=False)
    backend = BackendRegistry.from_entry_points().open("sim", proto.rig.backend_request(
        proto.motor()))
    log = folder / f"run-{block}-{time.monotonic_ns()}.mcap"
    engine = engine_for(pl, backend, subscribers=[Recorder(log)], handle_signals=False,
                        backend_spec="sim", idle=lambda: None)
    t0 = time.perf_counter()
    result = engine.run()
    return time.perf_counter() - t0, os.path.getsize(log), result.outcome, \
        backend.info.sample_rate_hz, queue


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    print(f"{'block':>6}{'best run':>10}{'x real time':>13}{'per block':>11}{'log MB':>8}"
          f"{'update':>9}{'queue':>9}  outcome")
    with tempfile.TemporaryDirectory() as tmp:
        for block in (128, 256, 512, 1024):
            results = [run_once(Path(tmp), block) for _ in range(args.runs)]
            best = min(r[0] for r in results)
            size, outcome, rate, queue = results[0][1:]
            blocks = 336.3 * rate / block
            print(f"{block:>6}{best:>9.2f}s{336.3 / best:>12.0f}x{best / blocks * 1e6:>9.0f}us"
                  f"{size / 1e6:>8.2f}{block / rate * 1e3:>7.1f}ms"
                  f"{queue * block / rate * 1e3:>7.0f}ms  {outcome}")


if __name__ == "__main__":
    main()
