"""Benchmark (issue 26): memory that does not grow with the work.

- ``rig analyze`` as a whole process on the 336 s sweep's log and on one ten times as long
  (the same protocol with its triangle at 0.0003 Hz: 3336 s): peak resident memory (the
  kernel's high-water mark of the process, ``ru_maxrss``) and wall time, min / median / max
  over ``--runs`` runs (5); the target is the long log's peak within 1.2x of the short one's.
- ``rig analyze`` of a dwell whose record is 300 s and 3000 s (a soak: the Fig. 3 dwell's
  protocol with a longer record), read by pieces: the same figures;
- a campaign of ``--small`` (20) and of ``--large`` (200) level sweeps on a Dask local cluster
  of 2 workers, each size in a process of its own: the peak of that process (the client: it
  streams the rows to the Parquet table) and of each worker. Short sweeps (a 0.03 Hz
  triangle, 33 s of rig time each, distinct levels so that every task is its own) keep the
  bench to a few minutes; the memory a task needs does not depend on how many there are.
  Each worker also says what it holds at the end (resident, after a garbage collection): a
  peak is the largest of the tasks' transients, which grows a little with their number even
  where nothing is kept.

Run: ``python tests/bench/bench_memory.py [--runs 5] [--small 20] [--large 200]``. Not a timed
test.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SWEEP = ROOT / "protocols" / "sweep-16hz-k42.1kN-p0.95.yaml"
DWELL = ROOT / "protocols" / "dwell-fig3-26hz-k42.1kN-p0.95.yaml"


def process(argv: list[str], cwd: Path) -> tuple[float, float]:
    """(wall s, peak resident MB) of one child process."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    if os.waitstatus_to_exitcode(status) != 0:
        raise RuntimeError(f"{argv}: {proc.stderr.read().decode()[-2000:]}")
    return wall, usage.ru_maxrss / 1024.0


def stats(xs, form="{:.2f}") -> str:
    return " / ".join(form.format(v) for v in (min(xs), statistics.median(xs), max(xs)))


def analyze_logs(work: Path, runs: int) -> None:
    rig = [sys.executable, "-m", "rig.cli"]
    long_text = SWEEP.read_text().replace("modulation_frequency: 0.003 Hz",
                                          "modulation_frequency: 0.0003 Hz")
    assert long_text != SWEEP.read_text()
    (work / "long.yaml").write_text(long_text.replace("rig: rigs/", f"rig: {SWEEP.parent}/rigs/"))
    logs = {}
    for name, proto in (("336 s", SWEEP), ("3336 s", work / "long.yaml")):
        log = work / f"{name.split()[0]}.mcap"
        process([*rig, "run", str(proto), "--yes", "--quiet", "--out", str(log)], work)
        logs[name] = log
    peaks = {}
    print("rig analyze, whole process: wall s and peak resident MB, min / median / max over "
          f"{runs} runs")
    for name, log in logs.items():
        got = [process([*rig, "analyze", str(log)], work) for _ in range(runs)]
        peaks[name] = statistics.median(m for _, m in got)
        print(f"  {name} sweep ({log.stat().st_size / 1e6:.0f} MB log): "
              f"{stats([w for w, _ in got])} s, {stats([m for _, m in got], '{:.0f}')} MB")
    print(f"  peak, long against short: {peaks['3336 s'] / peaks['336 s']:.2f}x "
          "(target at most 1.2x)")


def analyze_soaks(work: Path, runs: int) -> None:
    """A dwell's record of 300 s and of 3000 s (the Fig. 3 protocol's), analysed by pieces."""
    rig = [sys.executable, "-m", "rig.cli"]
    text = DWELL.read_text().replace("rig: rigs/", f"rig: {DWELL.parent}/rigs/")
    peaks = {}
    print("rig analyze of a long dwell, whole process: wall s and peak resident MB, min / "
          f"median / max over {runs} runs")
    for record in (300, 3000):
        proto, log = work / f"soak{record}.yaml", work / f"soak{record}.mcap"
        soak = text.replace("record: 10 s", f"record: {record} s")
        assert soak != text
        proto.write_text(soak)
        process([*rig, "run", str(proto), "--yes", "--quiet", "--out", str(log)], work)
        got = [process([*rig, "analyze", str(log)], work) for _ in range(runs)]
        peaks[record] = statistics.median(m for _, m in got)
        print(f"  {record} s record ({log.stat().st_size / 1e6:.0f} MB log): "
              f"{stats([w for w, _ in got])} s, {stats([m for _, m in got], '{:.0f}')} MB")
    print(f"  peak, long against short: {peaks[3000] / peaks[300]:.2f}x")


def campaign_child(n: int, folder: str) -> None:
    """In a process of its own: ``n`` short sweeps on 2 workers; prints the peaks as JSON."""
    import resource

    from rig.workflows.campaign.build import run_task
    from rig.workflows.campaign.executor import client_for, run_tasks
    from rig.workflows.campaign.store import ResultStore

    text = SWEEP.read_text().replace("modulation_frequency: 0.003 Hz",
                                     "modulation_frequency: 0.03 Hz")
    tasks = [run_task(SWEEP, text.replace("to: 40 mN", f"to: {30 + 0.01 * k:.2f} mN"), "sim",
                      f"s{k}") for k in range(n)]
    assert len({t.key for t in tasks}) == n
    client, cluster = client_for(None, 2)
    t0 = time.perf_counter()
    s = run_tasks(tasks, ResultStore(Path(folder)), "bench", address=cluster.scheduler_address)
    wall = time.perf_counter() - t0
    workers = client.run(_worker_memory)
    client.close()
    cluster.close()
    assert s.done == n and s.failed == 0, s
    print(json.dumps({"wall": wall, "client": resource.getrusage(
        resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "workers": sorted(p for p, _ in workers.values()),
        "resident": sorted(r for _, r in workers.values())}))


def _worker_memory() -> tuple[float, float]:
    """A worker's peak resident MB, and what it holds now, after a garbage collection."""
    import gc
    import resource

    gc.collect()
    with open("/proc/self/statm") as fh:
        now = int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, now


def campaigns(work: Path, small: int, large: int) -> None:
    print("campaign of short level sweeps on 2 workers: peak resident MB")
    got = {}
    for n in (small, large):
        out = subprocess.run([sys.executable, __file__, "--child", str(n), str(work / f"c{n}")],
                             capture_output=True, text=True, check=True)
        got[n] = json.loads(out.stdout.strip().splitlines()[-1])
        g = got[n]
        print(f"  {n:4d} sweeps: {g['wall']:.0f} s; client peak {g['client']:.0f} MB; workers "
              f"peak {', '.join(f'{w:.0f}' for w in g['workers'])} MB, holding "
              f"{', '.join(f'{w:.0f}' for w in g['resident'])} MB at the end")
    a, b = got[small], got[large]
    print(f"  {large} against {small}: client peak {b['client'] / a['client']:.2f}x; workers "
          f"peak {max(b['workers']) / max(a['workers']):.2f}x, held at the end "
          f"{max(b['resident']) / max(a['resident']):.2f}x (flat: about 1)")


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        campaign_child(int(sys.argv[2]), sys.argv[3])
        return
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--small", type=int, default=20)
    ap.add_argument("--large", type=int, default=200)
    ap.add_argument("--skip-analyze", action="store_true")
    ap.add_argument("--skip-campaign", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        if not args.skip_analyze:
            analyze_logs(Path(tmp), args.runs)
            analyze_soaks(Path(tmp), args.runs)
        if not args.skip_campaign:
            campaigns(Path(tmp), args.small, args.large)


if __name__ == "__main__":
    main()
