"""Benchmark (issue 26): what a person waits for, as whole processes.

- start-up to the first output: ``rig --help``, ``rig check``, ``rig info``, ``rig predict`` of
  one level (complete), and ``rig run`` to its first block: to the first status line (``[0:00.1
  / ...``), which the console prints once the run's first 0.1 s of rig time (two 60 ms blocks)
  has been driven and measured. The ``running ...`` line comes earlier, before the compiled
  kernels are loaded, and is timed too, as what a person sees first;
- the whole 336 s sweep protocol as a process, and ``rig analyze`` of its log;
- the first ``rig run --yes`` on a fresh clone with no compiled cache, then the second.

Each figure is min / median / max over ``--runs`` runs (5), on this machine as it is (say
whether it is idle). Run: ``python tests/bench/bench_startup.py [--runs 5] [--fresh]``. Not a
timed test.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SWEEP = ROOT / "protocols" / "sweep-16hz-k42.1kN-p0.95.yaml"
TARGETS = {"rig --help": 0.1, "rig check": 0.5, "rig info": 0.5, "rig predict (one level)": 1.0,
           "rig run: first block": 0.7, "rig run: the whole sweep": 1.5, "rig analyze": 3.0}


def timed(argv: list[str], *, cwd: Path, until: str | None = None, env=None) -> float:
    """Seconds from the start of the process to its end (or to a line of stderr with
    ``until``)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "rig.cli", *argv], cwd=cwd, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if until is not None:
        for line in proc.stderr:
            if until in line:
                t = time.perf_counter() - t0
                proc.kill()
                proc.wait()
                return t
        proc.wait()
        raise RuntimeError(f"{argv}: never printed {until!r}")
    proc.communicate()
    if proc.returncode not in (0, None):
        raise RuntimeError(f"{argv}: exit {proc.returncode}")
    return time.perf_counter() - t0


def stats(xs: list[float]) -> str:
    return f"{min(xs):.3f} / {statistics.median(xs):.3f} / {max(xs):.3f} s"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--fresh", action="store_true", help="also a fresh clone's first run")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        log = work / "sweep.mcap"
        timed(["run", str(SWEEP), "--yes", "--quiet", "--out", str(log)], cwd=work)  # warm
        cases = {
            "rig --help": ["--help"],
            "rig check": ["check", str(SWEEP)],
            "rig info": ["info", str(log)],
            "rig predict (one level)": ["predict", "--frequency", "16Hz", "--spring",
                                        "42.1kN/m", "--preload-ratio", "0.95",
                                        "--excitation", "5mN"],
            "rig analyze": ["analyze", str(log)],
        }
        rows = []
        for name, argv in cases.items():
            rows.append((name, [timed(argv, cwd=work) for _ in range(args.runs)]))
        rows.append(("rig run: 'running' line", [
            timed(["run", str(SWEEP), "--yes", "--out", str(work / f"r{k}.mcap")], cwd=work,
                  until="running ") for k in range(args.runs)]))
        rows.append(("rig run: first block", [
            timed(["run", str(SWEEP), "--yes", "--out", str(work / f"f{k}.mcap")], cwd=work,
                  until="[0:0") for k in range(args.runs)]))
        rows.append(("rig run: the whole sweep", [
            timed(["run", str(SWEEP), "--yes", "--quiet", "--out", str(work / f"w{k}.mcap")],
                  cwd=work) for k in range(args.runs)]))
        print(f"{'what':<28}{'min / median / max':>28}{'target':>10}{'median/target':>15}")
        for name, xs in rows:
            target = TARGETS.get(name)
            ratio = f"{statistics.median(xs) / target:.2f}" if target else "-"
            print(f"{name:<28}{stats(xs):>28}{target or '-':>10}{ratio:>15}")
        if args.fresh:
            fresh(work, args.runs)


def fresh(work: Path, runs: int) -> None:
    """Fresh clones, no compiled cache: each one's first ``rig run --yes`` and its second."""
    import os

    firsts, seconds = [], []
    for k in range(runs):
        clone = work / f"clone{k}"
        subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
        env = {**os.environ, "PYTHONPATH": str(clone)}
        firsts.append(timed(["run", "--yes", "--quiet", "--out", str(work / f"c{k}a.mcap")],
                            cwd=clone, env=env))
        seconds.append(timed(["run", "--yes", "--quiet", "--out", str(work / f"c{k}b.mcap")],
                             cwd=clone, env=env))
    print(f"fresh clone, no compiled cache: first rig run --yes {stats(firsts)} (target 10 s), "
          f"second {stats(seconds)} (target 2 s)")


if __name__ == "__main__":
    main()
