"""Benchmark (issue 14): the 24 level sweeps of Figs 5 and 7 as one campaign, on a Dask local
cluster of 1 and of 2 worker processes, and the same tasks in a plain loop in this process.
Prints the wall times, the speed-up of 2 workers over 1 (target: at least 1.8x on this 2-core
machine) and Dask's overhead per task: the 1-worker run's wall time less the time its tasks
computed in the worker (the scheduler's task stream), which the machine's drifting speed does
not blur as a difference from the loop, timed minutes earlier, does. A cluster's start (its
processes, and one warm-up task on each worker: imports and the compiled kernels' cache, which
the loop has paid before its timing too) is timed apart from its tasks. ``--sweeps N`` takes
the first N only.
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

from rig.campaign.executor import client_for, run_tasks  # noqa: E402
from rig.campaign.store import ResultStore  # noqa: E402
from rig.campaign.tasks import Task, execute  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def sweep_tasks(n: int) -> list[Task]:
    from rig.campaign.build import run_task

    paths = sorted((ROOT / "protocols").glob("sweep-*.yaml"))[:n]
    return [run_task(p, p.read_text(), "sim", p.stem) for p in paths]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sweeps", type=int, default=24)
    n = ap.parse_args().sweeps
    tasks = sweep_tasks(n)
    with tempfile.TemporaryDirectory() as tmp:
        # warm the compiled kernels' on-disk cache once, so no run pays for compiling
        execute(tasks[0], "warm", tmp)
        t0 = time.perf_counter()
        for t in tasks:
            execute(t, "loop", str(Path(tmp) / "loop"))
        loop = time.perf_counter() - t0
        walls, starts, computes, busy = {}, {}, {}, {}
        for workers in (1, 2):
            t0 = time.perf_counter()
            client, cluster = client_for(None, workers)
            client.run(execute, tasks[0], "warm", tmp)  # on every worker
            starts[workers] = time.perf_counter() - t0
            t0 = time.perf_counter()
            with get_task_stream(client) as stream:  # the scheduler's record of every task
                s = run_tasks(tasks, ResultStore(Path(tmp) / f"w{workers}"), "bench",
                              address=cluster.scheduler_address)
            walls[workers] = time.perf_counter() - t0
            spans = [(t["worker"], ss["stop"] - ss["start"]) for t in stream.data
                     for ss in t["startstops"] if ss["action"] == "compute"]
            computes[workers] = sum(d for _, d in spans)
            busy[workers] = sorted(sum(d for w, d in spans if w == k)
                                   for k in {w for w, _ in spans})
            client.close()
            cluster.close()
            assert s.done == len(tasks) and s.failed == 0
    rig_s = 333.3 * len(tasks)
    print(f"{len(tasks)} sweep runs ({rig_s:.0f} s of rig time), control, safety, logging and "
          "analysis included")
    print(f"  plain loop, this process: {loop:7.1f} s  ({rig_s / loop:.0f}x real time)")
    for w, t in walls.items():
        print(f"  dask, {w} worker(s):       {t:7.1f} s  ({rig_s / t:.0f}x real time), and "
              f"{starts[w]:.1f} s to start the cluster and warm its workers")
    print(f"  speed-up 2 workers / 1:   {walls[1] / walls[2]:.2f}x  (target >= 1.8x); "
          f"start included: {(walls[1] + starts[1]) / (walls[2] + starts[2]):.2f}x")
    print(f"  dask overhead per task:   {(walls[1] - computes[1]) / len(tasks) * 1e3:.0f} ms "
          "(1 worker: its wall time less the tasks' compute time in the worker, as the "
          "scheduler recorded it)")
    print(f"  the same tasks in the worker against the loop: {computes[1]:.1f} s / {loop:.1f} s "
          "(the machine's speed drifts by 20-30% between runs)")
    print(f"  the tasks' compute time on 2 workers against 1: {computes[2]:.1f} s / "
          f"{computes[1]:.1f} s = {computes[2] / computes[1]:.2f} (above 1: each task slower "
          f"when both cores work); each of the 2 workers busy "
          f"{', '.join(f'{b:.1f} s' for b in busy[2])} of the {walls[2]:.1f} s")


if __name__ == "__main__":
    main()
