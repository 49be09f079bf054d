"""Benchmark (issue 14): the 24 level sweeps of Figs 5 and 7 as one campaign, on a Dask local
cluster of 1 and of 2 worker processes, and the same tasks in a plain loop in this process.
Prints the wall times, the speed-up of 2 workers over 1 (target: at least 1.8x on this 2-core
machine) and Dask's overhead per task: the 1-worker run's wall time less the time its tasks
computed in the worker (the scheduler's task stream), which the machine's drifting speed does
not blur as a difference from the loop, timed minutes earlier, does. A cluster's start (its
processes, and one warm-up task on each worker: imports and the compiled kernels' cache, which
the loop has paid before its timing too) is timed apart from its tasks. ``--sweeps N`` takes
the first N only; ``--rounds R`` runs each cluster size R times (default 2, in the order 1 2 2
1: the speed-up is the sum of the 1-worker times over the sum of the 2-worker times).
Run: ``python tests/bench/bench_campaign.py``. Not a timed test.
"""

from __future__ import annotations

import os

# one BLAS thread, as in Dask's workers (distributed sets the same): else the plain loop uses
# both cores in its matrix products and is not the one-core reference it should be
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from distributed import get_task_stream  # noqa: E402

from rig.workflows.campaign.executor import client_for, run_tasks  # noqa: E402
from rig.workflows.campaign.store import ResultStore  # noqa: E402
from rig.workflows.campaign.tasks import Task, execute  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def sweep_tasks(n: int) -> list[Task]:
    from rig.workflows.campaign.build import run_task

    paths = sorted((ROOT / "protocols").glob("sweep-*.yaml"))[:n]
    return [run_task(p, p.read_text(), "sim", p.stem) for p in paths]


def _join(values, form: str = "{:.1f}", sep: str = " / ") -> str:
    return sep.join(form.format(v) for v in values)


def on_cluster(tasks: list[Task], workers: int, tmp: str, tag: str) -> dict:
    """One timed campaign on a fresh local cluster: its start, wall time, and the tasks'
    compute time per worker from the scheduler's task stream."""
    t0 = time.perf_counter()
    client, cluster = client_for(None, workers)
    client.run(execute, tasks[0], "warm", tmp)  # on every worker
    start = time.perf_counter() - t0
    t0 = time.perf_counter()
    with get_task_stream(client) as stream:  # the scheduler's record of every task
        s = run_tasks(tasks, ResultStore(Path(tmp) / tag), "bench",
                      address=cluster.scheduler_address)
    wall = time.perf_counter() - t0
    spans = [(t["worker"], ss["stop"] - ss["start"]) for t in stream.data
             for ss in t["startstops"] if ss["action"] == "compute"]
    client.close()
    cluster.close()
    assert s.done == len(tasks) and s.failed == 0
    return {"start": start, "wall": wall, "compute": sum(d for _, d in spans),
            "busy": sorted(sum(d for w, d in spans if w == k) for k in {w for w, _ in spans})}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sweeps", type=int, default=24)
    ap.add_argument("--rounds", type=int, default=2,
                    help="1-worker and 2-worker campaigns each this many times, in the order "
                         "1 2 2 1 1 2 ...: a drift of the machine's speed over the bench "
                         "weighs on both alike")
    args = ap.parse_args()
    tasks = sweep_tasks(args.sweeps)
    order = [w for r in range(args.rounds) for w in ((1, 2) if r % 2 == 0 else (2, 1))]
    with tempfile.TemporaryDirectory() as tmp:
        # warm the compiled kernels' on-disk cache once, so no run pays for compiling
        execute(tasks[0], "warm", tmp)
        t0 = time.perf_counter()
        for t in tasks:
            execute(t, "loop", str(Path(tmp) / "loop"))
        loop = time.perf_counter() - t0
        runs = {1: [], 2: []}
        for i, workers in enumerate(order):
            runs[workers].append(on_cluster(tasks, workers, tmp, f"r{i}w{workers}"))
    rig_s = 333.3 * len(tasks)
    total = {w: sum(r["wall"] for r in rs) for w, rs in runs.items()}
    print(f"{len(tasks)} sweep runs ({rig_s:.0f} s of rig time), control, safety, logging and "
          f"analysis included; clusters in the order {' '.join(map(str, order))}")
    print(f"  plain loop, this process: {loop:7.1f} s  ({rig_s / loop:.0f}x real time)")
    for w, rs in runs.items():
        print(f"  dask, {w} worker(s):       "
              f"{_join(r['wall'] for r in rs)} s  "
              f"({rig_s * len(rs) / total[w]:.0f}x real time), and "
              f"{_join(r['start'] for r in rs)} s to start the cluster and "
              "warm its workers")
    starts = {w: sum(r["start"] for r in rs) for w, rs in runs.items()}
    pairs = (a["wall"] / b["wall"] for a, b in zip(runs[1], runs[2], strict=True))
    print(f"  speed-up 2 workers / 1:   {total[1] / total[2]:.2f}x over the {args.rounds} "
          f"round(s) (target >= 1.8x); round by round {_join(pairs, '{:.2f}x', ', ')}; "
          f"start included: {(total[1] + starts[1]) / (total[2] + starts[2]):.2f}x")
    compute = {w: sum(r["compute"] for r in rs) for w, rs in runs.items()}
    print(f"  dask overhead per task:   "
          f"{(total[1] - compute[1]) / len(tasks) / len(runs[1]) * 1e3:.0f} ms "
          "(1 worker: its wall time less the tasks' compute time in the worker, as the "
          "scheduler recorded it)")
    print(f"  the same tasks in the worker against the loop: "
          f"{compute[1] / len(runs[1]):.1f} s / {loop:.1f} s "
          "(the machine's speed drifts by 20-30% between runs)")
    print(f"  the tasks' compute time on 2 workers against 1: {compute[2]:.1f} s / "
          f"{compute[1]:.1f} s = {compute[2] / compute[1]:.2f} (above 1: each task slower "
          f"when both cores work); each of the 2 workers busy "
          + "; ".join(f"{_join(r['busy'], '{:.1f} s', ', ')} of {r['wall']:.1f} s"
                      for r in runs[2]))


if __name__ == "__main__":
    main()
