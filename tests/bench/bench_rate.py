"""Benchmark (issue 26): a run at 51.2 kS/s against the same run at 4096 S/s. The samples'
ratio is 12.5; the target is a cost no larger than that ratio. The run is a 20 s dwell on the
simulated rig, in-process, log included: at 51.2 kS/s with the same block duration (3200
samples), and with the same 256-sample blocks (12.5x as many). Each is timed over ``--runs``
runs (3), and the best is kept. BLAS is held to one thread by the run itself
(``rig.session.assemble``). Run: ``python tests/bench/bench_rate.py``. Not a timed test.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from rig.files.protocol import load_protocol
from rig.planning.plan import plan
from rig.session.assemble import run_protocol

ROOT = Path(__file__).resolve().parents[2]
RIG = ROOT / "protocols" / "rigs" / "harne-wang-2015.yaml"
PROTOCOL = """spec: 1
name: rate
rig: {rig}
specimen: {{spring_stiffness: 42.1 kN/m, preload_ratio: 0.95}}
limits: {{base_acceleration: 2 g, drive: 2 V, response_velocity: 2500 mm/s}}
steps:
  - dwell: {{frequency: 26 Hz, excitation: 10 mN, settle: 2 s, record: 18 s}}
"""


def once(folder: Path, rate: int, block: int) -> float:
    rig = folder / f"rig-{rate}.yaml"
    rig.write_text(RIG.read_text().replace("sample_rate: 4096", f"sample_rate: {rate}")
                   .replace("block_size: 256", f"block_size: {block}"))
    path = folder / f"p-{rate}.yaml"
    path.write_text(PROTOCOL.format(rig=rig))
    pl = plan(load_protocol(path), predict=False)
    t0 = time.perf_counter()
    result, _ = run_protocol(pl, out=str(folder / f"r-{rate}-{time.monotonic_ns()}.mcap"))
    assert result.outcome == "completed", result.reason
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        low = min(once(Path(tmp), 4096, 256) for _ in range(args.runs))
        high = min(once(Path(tmp), 51200, 3200) for _ in range(args.runs))
        small = min(once(Path(tmp), 51200, 256) for _ in range(args.runs))
    print(f"20 s dwell: 4096 S/s {low:.2f} s; 51200 S/s {high:.2f} s with blocks of the same "
          f"duration: {high / low:.1f}x, {small:.2f} s with 256-sample blocks: "
          f"{small / low:.1f}x (the samples' ratio 12.5; target at most that)")


if __name__ == "__main__":
    main()
