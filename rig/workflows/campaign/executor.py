"""Running a campaign's tasks on Dask (``distributed``): a local cluster sized to the machine
by default (processes, one thread each), or an existing cluster (``--scheduler
tcp://HOST:PORT``, or the ``DASK_SCHEDULER_ADDRESS`` convention Dask itself reads).

The tasks are pure functions of their inputs (:mod:`rig.workflows.campaign.tasks`), so the results
do
not depend on the number of workers. Each finished task's rows are stored at once by the
client (:class:`~rig.workflows.campaign.store.ResultStore`, which the campaign holds for
itself while it runs); a task that is done is not submitted, one that failed before is, up to
the store's attempt limit. A worker that dies takes its task with it: that task is a row with
the error, the others go on. Progress says how many tasks are done, running and failed.

On a cluster of other machines, the campaign's folder (where run logs go) must be one they all
see at the same path: a shared file system.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass

from rig.workflows.campaign.store import MAX_ATTEMPTS, ResultStore
from rig.workflows.campaign.tasks import Task, execute, row

#: A local cluster's workers. These tasks are long and pure Python: whatever wakes a worker's
#: event loop takes the GIL from the task. The statistical profiler (a stack sample every
#: 10 ms) cost 7% of a 3-sweep campaign. The event loop's health tick (every 20 ms), the
#: memory monitor (100 ms) and the system monitor (500 ms) made a level sweep's task take
#: 3.9-4.6 s in a worker against 3.6-3.8 s in a plain process; with the tick at 1 s and the
#: monitors at 2 s and 5 s it took 3.4-3.7 s. With the values below (memory still checked
#: twice a second), 24 sweeps on one worker took 93.8 s against 93.7 s in a plain loop.
LOCAL_WORKER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.worker.memory.monitor-interval": "500ms",
    "distributed.admin.system-monitor.interval": "2s",
}


@dataclass
class Summary:
    tasks: int
    skipped: int  # done before this start
    done: int  # run now
    failed: int  # of all the tasks, those whose result is not completed (now or before)
    seconds: float
    dashboard: str = ""
    retry: int = 0  # failed tasks that run again when the campaign is started again
    gave_up: int = 0  # failed tasks that failed MAX_ATTEMPTS times: not run again

    def text(self, rows: int) -> str:
        out = (f"{self.tasks} tasks: {self.skipped} done before, {self.done} run now "
               f"({self.failed} failed) in {self.seconds:.1f} s; {rows} rows")
        if self.retry or self.gave_up:
            out += (f"; of the failed, {self.retry} run again when the campaign is started "
                    f"again, {self.gave_up} failed {MAX_ATTEMPTS} times and will not")
        return out


def scheduler_address(given: str | None) -> str | None:
    if given:
        return given
    import dask

    return dask.config.get("scheduler-address", None)  # DASK_SCHEDULER_ADDRESS lands here


def client_for(address: str | None, workers: int | None):
    """A Dask client: of the cluster at ``address``, else of a new local cluster."""
    import dask
    from distributed import Client, LocalCluster

    if address:
        try:
            return Client(address, timeout="10s"), None
        except (OSError, ValueError, TypeError) as exc:  # unreachable, refused, malformed
            from rig.errors import UsageError

            raise UsageError(f"--scheduler {address}: cannot reach a Dask scheduler there "
                             f"({type(exc).__name__}: {exc}); nothing was run") from None
    n = workers or os.cpu_count() or 1
    with dask.config.set(LOCAL_WORKER_CONFIG):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address="127.0.0.1:0", host="127.0.0.1")
    return Client(cluster), cluster


def run_tasks(tasks: list[Task], store: ResultStore, campaign: str, *,
              address: str | None = None, workers: int | None = None,
              progress: Callable[[str], None] = lambda s: None) -> Summary:

    t0 = time.monotonic()
    unique = list({t.key: t for t in tasks}.values())
    with store.locked():  # a second campaign on this folder is refused (FolderInUseError)
        skipped = sum(store.done(t.key) for t in unique)
        todo = [t for t in unique if store.to_run(t.key)]
        summary = Summary(len(unique), skipped, 0, 0, 0.0)
        if todo:
            _submit(todo, store, campaign, summary, address, workers, progress)
        _count(unique, store, summary)
    summary.seconds = time.monotonic() - t0
    return summary


def _count(tasks: list[Task], store: ResultStore, summary: Summary) -> None:
    from rig.workflows.campaign.store import task_failed

    for t in tasks:
        rows = store.rows([t.key])
        if any(r["outcome"] != "completed" for r in rows) or not rows:
            summary.failed += 1
            if task_failed(rows) or not rows:
                if store.to_run(t.key):
                    summary.retry += 1
                else:
                    summary.gave_up += 1


def _submit(todo, store, campaign, summary, address, workers, progress) -> None:
    from distributed import as_completed

    retried = sum(store.attempts(t.key) > 0 for t in todo)
    client, cluster = client_for(address, workers)
    failed_now, futures = 0, {}
    try:
        summary.dashboard = client.dashboard_link or ""
        n_workers = len(client.scheduler_info()["workers"])
        progress(f"dask: {n_workers} workers; dashboard "
                 f"{summary.dashboard or '(none)'}; {len(todo)} tasks to run"
                 + (f" ({retried} failed before: again)" if retried else "")
                 + f", {summary.skipped} done before")
        folder = str(store.folder.resolve())
        futures = {client.submit(execute, t, campaign, folder, key=f"{t.kind}-{t.key}",
                                 pure=False): t for t in todo}
        for fut in as_completed(futures):
            # let go of the future with its result: else every result stays in its worker's
            # memory to the campaign's end (about 33,000 objects a level sweep, which the
            # worker's garbage collector scans again and again)
            task = futures.pop(fut)
            try:
                rows = fut.result()
            except Exception as exc:  # noqa: BLE001 - a worker died or the task was lost
                rows = [row(task, campaign, outcome="failed",
                            error=f"{type(exc).__name__}: {exc}")]
            store.put(task.key, rows)  # a full disk: StoreError, the campaign stops here
            summary.done += 1
            if any(r["outcome"] != "completed" for r in rows):
                failed_now += 1
            left = len(todo) - summary.done
            running = min(n_workers, left)
            progress(f"{summary.done + summary.skipped}/{summary.tasks} done, {running} "
                     f"running, {left - running} queued, {failed_now} failed; last: "
                     f"{task.label}")
    finally:
        for fut in list(futures):
            fut.cancel()
        client.close()
        if cluster is not None:
            cluster.close()
