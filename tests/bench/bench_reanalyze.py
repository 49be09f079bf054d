"""Benchmark (issue 26): ``rig reanalyze`` of an archive of 10 logs on a local Dask cluster of 1
and of 2 worker processes, as whole processes (cluster start included), min / median / max
over ``--rounds`` rounds (3; in the order 1 2, 2 1, 1 2, ...).

Two archives: 10 sweeps of 10 different specimens (the shipped ``sweep-*.yaml`` at 16 Hz and
26 Hz), whose exact diagrams are 10 separate computations, and 10 copies of one log, whose
diagram is computed once per worker process and then reused. Target: 2 workers at least 1.6x
as fast as 1 on 10 logs. ``--paper`` adds the 24 level sweeps of the paper (every shipped
``sweep-*.yaml``: 24 specimens and drives), an archive large enough that the cluster's fixed
start and end weigh less. Run: ``python tests/bench/bench_reanalyze.py [--rounds 3]
[--paper]``. Not a timed test.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def timed(argv: list[str], cwd: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "rig.cli", *argv], cwd=cwd, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def stats(xs) -> str:
    return " / ".join(f"{v:.1f}" for v in (min(xs), statistics.median(xs), max(xs)))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--paper", action="store_true", help="also the paper's 24 sweeps")
    args = ap.parse_args()
    sweeps = sorted((ROOT / "protocols").glob("sweep-*.yaml"))
    protocols = sweeps[::2][:10]
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        many, one, paper = work / "specimens", work / "copies", work / "paper"
        many.mkdir()
        one.mkdir()
        for p in protocols:
            timed(["run", str(p), "--yes", "--quiet", "--out", str(many / f"{p.stem}.mcap")],
                  work)
        first = sorted(many.glob("*.mcap"))[0]
        for k in range(10):
            shutil.copy(first, one / f"copy{k}.mcap")
        archives = [("10 specimens", many), ("10 copies of one log", one)]
        if args.paper:
            paper.mkdir()
            for p in sweeps:
                timed(["run", str(p), "--yes", "--quiet", "--out",
                       str(paper / f"{p.stem}.mcap")], work)
            archives.append((f"the paper's {len(sweeps)} sweeps", paper))
        print(f"rig reanalyze, whole process, s (min / median / max over {args.rounds} rounds)")
        for name, folder in archives:
            times = {1: [], 2: []}
            for r in range(args.rounds):
                for w in ((1, 2) if r % 2 == 0 else (2, 1)):
                    out = work / f"out-{folder.name}-{r}-{w}"
                    times[w].append(timed(["reanalyze", str(folder), "--workers", str(w),
                                           "--quiet", "--out", str(out)], work))
            ratio = sum(times[1]) / sum(times[2])
            print(f"  {name}: 1 worker {stats(times[1])}, 2 workers {stats(times[2])}; "
                  f"2 against 1: {ratio:.2f}x (target at least 1.6x)")


if __name__ == "__main__":
    main()
