"""Benchmark (issues 4 and 14): the full 333 s sweep protocol on the simulated rig, control and
logging included. Targets: >= 1000x real time on one core (issue 14; issue 4's was 100x, 3 s);
log <= 1.2x the samples as raw float32; loading it <= 0.5 s; the controller's and the
recorder's work per block <= 5% of the block's duration. Prints the best of three runs, and the
same run without the log (what the recorder costs). This machine's speed varies by 20-30% from
run to run. Run: ``python tests/bench/bench_run.py``. Not a timed test.
"""

from __future__ import annotations

import os
import tempfile
import time

from analysis.recording import read
from drivers.registry import BackendRegistry
from rig.files.protocol import load_protocol
from rig.planning.plan import plan
from rig.session.assemble import engine_for
from rig.subscribers.recorder import CHUNK_SECONDS, Recorder
from rig.workflows.campaign.tasks import TASK_CHUNK_SECONDS


class Timed:
    """Wraps an object's method to add up the time spent in it."""

    def __init__(self, obj, name):
        self.total = 0.0
        self.calls = 0
        fn = getattr(obj, name)

        def wrapper(*a, **k):
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                self.total += time.perf_counter() - t0
                self.calls += 1

        setattr(obj, name, wrapper)


def one_run(folder, *, timed=False, logged=True, chunk_seconds=CHUNK_SECONDS):
    proto = load_protocol()
    pl = plan(proto, predict=False)
    backend = BackendRegistry.from_entry_points().open("sim",
                                                       proto.rig.backend_request(proto.motor()))
    log = os.path.join(folder, f"bench-{time.perf_counter_ns()}.mcap")
    rec = Recorder(log, chunk_seconds=chunk_seconds) if logged else None
    runner = engine_for(pl, backend, subscribers=[rec] if logged else [], handle_signals=False)
    timers = {}
    if timed:
        timers["backend read"] = Timed(backend, "read")
        timers["backend write"] = Timed(backend, "write")
        enc = rec._encoder
        for name in ("_raw", "_drive", "_control", "_response", "_event"):
            timers[f"log encoder.{name[1:]}"] = Timed(enc, name)
        enc._handlers = {k: getattr(enc, v.__name__) if hasattr(enc, v.__name__) else v
                         for k, v in enc._handlers.items()}  # dispatch to the timed methods
        timers["controller.measure"] = Timed(runner.controller, "measure")
        timers["controller.drive_block"] = Timed(runner.controller, "drive_block")
        timers["safety.check_block"] = Timed(runner.safety, "check_block")
        timers["safety.check_control"] = Timed(runner.safety, "check_control")
    t0 = time.perf_counter()
    result = runner.run()
    wall = time.perf_counter() - t0
    return result, wall, log, rec, timers, runner


def main():
    with tempfile.TemporaryDirectory() as folder:
        one_run(folder)  # warm the caches (numba, imports)
        runs = [one_run(folder) for _ in range(3)]
        result, wall, log, rec, _, runner = min(runs, key=lambda r: r[1])
        rig_s = result.duration_s
        print(f"full protocol ({result.outcome}): {rig_s:.1f} s of rig time in {wall:.2f} s: "
              f"{rig_s / wall:.0f}x real time (target >= 1000x, i.e. <= {rig_s / 1000:.2f} s: "
              f"{rig_s / wall / 1000:.2f} of it)")
        bare = min(one_run(folder, logged=False)[1] for _ in range(3))
        print(f"  without the log: {bare:.2f} s, {rig_s / bare:.0f}x real time; the log costs "
              f"{wall - bare:.2f} s ({100 * (wall - bare) / wall:.0f}% of the run)")
        size = os.path.getsize(log)
        raw = rec.bytes_raw_samples
        print(f"log {size / 1e6:.2f} MB; the samples as raw float32 {raw / 1e6:.2f} MB: "
              f"ratio {size / raw:.2f} (target <= 1.2)")
        tasks = [one_run(folder, chunk_seconds=TASK_CHUNK_SECONDS) for _ in range(3)]
        _, task_wall, task_log, _, _, _ = min(tasks, key=lambda r: r[1])
        print(f"  as a campaign's run task logs it (chunks of {TASK_CHUNK_SECONDS:g} s, not "
              f"{CHUNK_SECONDS:g}): {task_wall:.2f} s, {rig_s / task_wall:.0f}x real time; log "
              f"{os.path.getsize(task_log) / 1e6:.2f} MB, ratio "
              f"{os.path.getsize(task_log) / raw:.2f}")
        best = min(_load(log) for _ in range(3))
        print(f"loading it for analysis: {best:.3f} s (target <= 0.5 s)")
        result, wall, log, rec, timers, runner = one_run(folder, timed=True)
        blocks = timers["backend read"].calls
        block_s = runner.n / runner.rate
        own = sum(t.total for k, t in timers.items() if not k.startswith("backend"))
        print(f"per block ({blocks} blocks of {runner.n} samples = {block_s * 1e3:.1f} ms):")
        for k, t in timers.items():
            print(f"  {k:<26} {t.total / blocks * 1e6:8.1f} us")
        loop = (wall - timers["backend read"].total - timers["backend write"].total) / blocks
        print(f"  controller + safety + recorder: {own / blocks * 1e6:.0f} us = "
              f"{100 * own / blocks / block_s:.2f}% of the block (target <= 5%)")
        print(f"  the runner's whole loop outside the backend: {loop * 1e6:.0f} us = "
              f"{100 * loop / block_s:.2f}% of the block")
        sim = (timers["backend read"].total + timers["backend write"].total) / blocks
        writer = min(_rewrite(log, folder, rec.chunk_seconds) for _ in range(3)) / blocks
        floor = sim + writer
        print(f"the floor of this log format with nothing else (no engine, controller, safety "
              f"or encoders): the simulated rig {sim * 1e6:.0f} us + the MCAP writer alone "
              f"(the run's messages written again, zstd chunks every {rec.chunk_seconds:g} s) "
              f"{writer * 1e6:.0f} us = {floor * 1e6:.0f} us a block: at most "
              f"{block_s / floor:.0f}x real time")


def _rewrite(log, folder, chunk_seconds):
    """Wall time of writing a log's messages again with the recorder's writer and options
    (one foxglove ``Channel`` per topic, a chunk closed every ``chunk_seconds`` of log
    time): what the log costs when encoding and everything else is free."""
    from foxglove import Channel, Context, Schema, open_mcap
    from mcap.reader import make_reader

    from rig.subscribers.recorder import writer_options

    with open(log, "rb") as fh:
        messages = [(channel.topic, m.log_time, m.data)
                    for _, channel, m in make_reader(fh).iter_messages(log_time_order=False)]
    path = os.path.join(folder, f"rewrite-{time.perf_counter_ns()}.mcap")
    with open(path, "xb") as out:
        ctx = Context()
        w = open_mcap(out, context=ctx, writer_options=writer_options())
        logs = {t: Channel(t, message_encoding="protobuf", context=ctx,
                           schema=Schema(name="x", encoding="protobuf", data=b"")).base.log
                for t in {t for t, _, _ in messages}}
        step = int(chunk_seconds * 1e9)
        next_flush = messages[0][1] + step
        t0 = time.perf_counter()
        for topic, t, data in messages:
            if t >= next_flush:
                w.flush()
                next_flush = t + step
            logs[topic](data, t, None)
        w.close()
        wall = time.perf_counter() - t0
    os.remove(path)
    return wall


def _load(log):
    t0 = time.perf_counter()
    read(log)
    return time.perf_counter() - t0


if __name__ == "__main__":
    main()
