"""Campaigns on a real ``distributed.LocalCluster``: the same table with 2 workers as with 1, a
campaign killed halfway that completes without redoing its finished tasks, archive
reanalysis with damaged logs, basins checked by an independent integration, predictions
against the linear closed form."""

from __future__ import annotations

import math
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
from collections import Counter
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from scipy.integrate import solve_ivp

from rig.files.yamlfile import FileError
from rig.workflows.campaign.build import tasks_of
from rig.workflows.campaign.executor import run_tasks
from rig.workflows.campaign.spec import load_campaign
from rig.workflows.campaign.store import ResultStore
from tests.rig.helpers import RIG, cli

DWELL = f"""spec: 1
name: short-dwell
rig: {RIG}
specimen: {{spring_stiffness: 42.1 kN/m, preload_ratio: 0.95}}
limits: {{base_acceleration: 2 g, drive: 2 V, response_velocity: 2500 mm/s}}
steps:
  - dwell: {{frequency: 26 Hz, excitation: 10 mN, settle: 1 s, record: 1 s}}
"""
GRID = """spec: 1
name: grid
kind: runs
grid:
  template: dwell.yaml
  springs: [42.1 kN/m, 99.8 kN/m]
  preloads: [0.75, 0.95]
  frequencies: [16 Hz, 26 Hz]
"""
BASINS = """spec: 1
name: basins
kind: basins
basins: {spring: 42.1 kN/m, preload: 1.1, frequency: 16 Hz, excitation: 2 mN,
         displacement: "-2.5 mm:2.5 mm:10", velocity: "-150 mm/s:150 mm/s:10", periods: 60}
"""


def campaign(tmp_path, text, name="c.yaml"):
    (tmp_path / "dwell.yaml").write_text(DWELL)
    (tmp_path / name).write_text(text)
    return load_campaign(tmp_path / name)


def table(folder):
    t = pq.read_table(folder / "results.parquet").to_pandas()
    return t.sort_values(["task", "window"]).reset_index(drop=True)


def run(tmp_path, text, out, workers):
    c, doc = campaign(tmp_path, text)
    tasks = tasks_of(c, doc)
    store = ResultStore(out)
    s = run_tasks(tasks, store, c.name, workers=workers)
    store.write_table(store.rows([t.key for t in tasks]))
    return s, table(out)


@pytest.mark.slow
def test_two_workers_give_the_table_one_worker_gives(tmp_path):
    import duckdb
    import polars

    s2, runs2 = run(tmp_path, GRID, tmp_path / "two", 2)
    s1, runs1 = run(tmp_path, GRID, tmp_path / "one", 1)
    assert s2.tasks == 8 and s2.done == 8 and s2.failed == 0
    assert len(runs2) == 8 and set(runs2.outcome) == {"completed"}
    # equal but for the logs' names: each attempt of a task writes a log of its own
    assert runs1.drop(columns="log").equals(runs2.drop(columns="log"))
    assert all(Path(p).name.startswith(f"{t}-") for t, p in zip(runs2.task, runs2.log,
                                                                  strict=True))
    assert sorted(runs2.spring_kN_m.unique()) == [42.1, 99.8]
    assert all((tmp_path / "two" / p).exists() for p in runs2.log)
    # the table as pandas (above), polars and DuckDB read it
    path = tmp_path / "two" / "results.parquet"
    assert polars.read_parquet(path).height == len(runs2)
    [(n, v)] = duckdb.sql(f"select count(*), avg(velocity_mm_s) from '{path}'").fetchall()
    assert n == len(runs2) and v == pytest.approx(runs2.velocity_mm_s.mean())
    b2 = run(tmp_path, BASINS, tmp_path / "b2", 2)[1]
    b1 = run(tmp_path, BASINS, tmp_path / "b1", 1)[1]
    assert len(b2) == 100 and b1.equals(b2)
    basin_map_shows_both_wells(b2)


@pytest.mark.slow
def test_a_killed_campaign_completes_without_redoing_its_tasks(tmp_path):
    campaign(tmp_path, GRID)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "rig.cli", "campaign", str(tmp_path / "c.yaml"), "--out",
           str(out), "--workers", "1"]
    proc = subprocess.Popen(cmd, cwd=tmp_path, start_new_session=True, text=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    # bounded: a campaign that hangs is killed by the timer, and its stderr then ends
    timer = threading.Timer(180, lambda: os.killpg(proc.pid, signal.SIGKILL))
    timer.start()
    try:
        for line in proc.stderr:  # the campaign's progress lines, as they come
            m = re.match(r"(\d+)/8 done", line)
            if m and int(m.group(1)) >= 3:
                break
    finally:
        timer.cancel()
    os.killpg(proc.pid, signal.SIGKILL)  # the client, its cluster and its workers at once
    proc.wait(30)
    tasks = out / "tasks"
    before = {p.name: p.stat().st_mtime_ns for p in tasks.glob("*.json")}
    assert 3 <= len(before) < 8, "the campaign was not caught halfway"
    again = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr[-2000:]
    assert f"{len(before)} done before, {8 - len(before)} run now" in again.stderr
    after = {p.name: p.stat().st_mtime_ns for p in tasks.glob("*.json")}
    assert len(after) == 8
    assert all(after[k] == v for k, v in before.items())  # finished tasks were not redone
    t = table(out)
    assert len(t) == 8 and set(t.outcome) == {"completed"}


@pytest.mark.slow
def test_reanalyze_an_archive_with_damaged_logs(tmp_path):
    from rig.commands.reanalyze import logs_of
    from rig.workflows.campaign.tasks import Task
    from tests.rig.helpers import run as run_protocol

    (tmp_path / "one").mkdir()
    result, _, rec, _ = run_protocol(tmp_path / "one", DWELL)
    assert result.outcome == "completed"
    archive = tmp_path / "archive"
    archive.mkdir()
    good = Path(rec.path)
    for k in range(27):
        shutil.copy(good, archive / f"run{k:02d}.mcap")
    data = good.read_bytes()
    (archive / "cut.mcap").write_bytes(data[:300])  # cut inside its header and metadata
    (archive / "garbage.mcap").write_bytes(os.urandom(5000))
    (archive / "empty.mcap").write_bytes(b"")
    logs = logs_of(str(archive))
    assert len(logs) == 30
    tasks = [Task("reanalyze", p.name, {"log": str(p)}) for p in logs]
    store = ResultStore(tmp_path / "re")
    s = run_tasks(tasks, store, "re", workers=2)
    rows = store.rows([t.key for t in tasks])
    assert s.tasks == 30 and len(rows) == 30
    bad = [r for r in rows if r["error"]]
    assert sorted(Path(r["log"]).name for r in bad) == ["cut.mcap", "empty.mcap",
                                                        "garbage.mcap"]
    assert all(r["outcome"] == "damaged" for r in bad)
    ok = [r for r in rows if not r["error"]]
    assert len({round(r["velocity_mm_s"], 9) for r in ok}) == 1  # the same log, the same row
    # the specimen of the protocol (42.1 kN/m, preload 0.95), on every row of a good log
    assert {(r["spring_kN_m"], r["preload_ratio"]) for r in ok} == {(42.1, 0.95)}
    # the step the rows name is the one rig analyze names, in its text and in its JSON
    import contextlib
    import io
    import json

    from rig.cli import main

    text, js = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(text):
        main(["analyze", str(good)])
    with contextlib.redirect_stdout(js):
        main(["analyze", str(good), "--json"])
    dwell = [st for st in json.loads(js.getvalue())["steps"] if st["kind"] == "dwell"]
    assert {r["step"] for r in ok} == {st["step"] for st in dwell} == {1}  # its only step
    assert any(line.startswith("step 1: dwell") for line in text.getvalue().splitlines())
    assert all(r["valid"] for r in ok)


def _long_run(motor, frequency_hz, force, x0, v0, periods=300):
    """Eq 4.10 by DOP853 (not the RK4 of the basin map), much longer: the final offset and
    velocity amplitude of the fundamental (mm, mm/s)."""
    from analysis.theory import Model

    m = Model.of(motor)
    z, w = -motor.z_from_force(force), motor.omega_from_hz(frequency_hz)

    def f(t, y):
        g, gp = y
        return [gp, z * math.cos(w * t) - m.eta * gp - m.eta_a * gp * abs(gp) - m.a * g
                - m.b * g**3]

    t_end = 2 * math.pi / w * periods
    last = np.linspace(t_end - 2 * math.pi / w, t_end, 257)[:-1]
    sol = solve_ivp(f, (0, t_end), [x0 / motor.length, v0 / (motor.length * motor.omega0)],
                    method="DOP853", rtol=1e-10, atol=1e-12, t_eval=last)
    g, gp = sol.y
    v1 = 2 * abs(np.mean(gp * np.exp(-1j * w * last)))
    return g.mean() * motor.length * 1e3, v1 * motor.length * motor.omega0 * 1e3


def basin_map_shows_both_wells(t):
    """The bistable motor's map (16 Hz, 2 mN): both wells, each from at least 5% of the grid,
    each checked from three of its states by an independent long integration."""
    from rig.files.config import load_rig

    counts = Counter(t.attractor)
    assert len(counts) == 2, counts
    assert all(n >= 5 for n in counts.values())  # each from at least 5% of the 100 states
    assert "non-periodic" not in counts
    rig, _ = load_rig(RIG)
    motor = rig.motor(spring_stiffness=42.1e3, preload_ratio=1.1)
    for label in counts:
        mine = t[t.attractor == label].iloc[[0, len(t[t.attractor == label]) // 2, -1]]
        for _, r in mine.iterrows():
            offset, v = _long_run(motor, 16.0, 2e-3, r.x0_mm * 1e-3, r.v0_mm_s * 1e-3)
            assert offset == pytest.approx(r.offset_mm, abs=0.01)
            assert v == pytest.approx(r.velocity_mm_s, rel=0.01)
    assert {np.sign(x) for x in t.offset_mm.unique()} == {-1.0, 1.0}  # the two wells


@pytest.mark.slow
def test_predictions_against_the_linear_closed_form(tmp_path):
    text = """spec: 1
name: linear
kind: predictions
grid: {springs: [2370 kN/m], preloads: [0], frequencies: [30 Hz, 60 Hz], levels: [1 mN]}
"""
    _, t = run(tmp_path, text, tmp_path / "p", 1)
    from rig.files.config import load_rig

    rig, _ = load_rig(RIG)
    m = rig.motor(spring_stiffness=2370e3, preload_ratio=0.0)
    for _, r in t.iterrows():
        w, w0 = 2 * math.pi * r.frequency_hz, m.omega0 * math.sqrt(m.linear_coefficient)
        v = 1e-3 / m.modal_mass * w / abs(w0**2 - w**2 + 1j * m.eta * m.omega0 * w)
        assert r.stable and r.velocity_mm_s == pytest.approx(v * 1e3, rel=0.01)


def test_campaign_file_errors_name_file_line_and_key(tmp_path):
    with pytest.raises(FileError) as e:
        campaign(tmp_path, GRID.replace("springs:", "sprigs:"))
    assert "c.yaml:6" in str(e.value) and "grid.sprigs" in str(e.value)
    c, doc = campaign(tmp_path, "spec: 1\nname: x\nprotocols: [nothing-*.yaml]\n")
    with pytest.raises(FileError, match="matches no file"):
        tasks_of(c, doc)


def _chunk_spans(log: Path) -> list[float]:
    """Seconds of log time each chunk of a finished log holds, from its chunk index."""
    from mcap.reader import make_reader

    with open(log, "rb") as fh:
        chunks = make_reader(fh).get_summary().chunk_indexes
    return [(c.message_end_time - c.message_start_time) / 1e9 for c in chunks]


@pytest.mark.slow
def test_a_run_task_logs_in_one_second_chunks_and_rig_run_in_quarter_seconds(tmp_path):
    """A killed task runs again from the start, so its log's chunks can be longer than
    ``rig run``'s (whose chunks bound what a crash loses)."""
    from rig.files.protocol import load_protocol
    from rig.planning.plan import plan
    from rig.session.assemble import run_protocol
    from rig.workflows.campaign.build import run_task
    from rig.workflows.campaign.tasks import TASK_CHUNK_SECONDS, execute

    (tmp_path / "dwell.yaml").write_text(DWELL)
    task = run_task(tmp_path / "dwell.yaml", DWELL, "sim", "dwell")
    rows = execute(task, "c", str(tmp_path / "c"))
    [log] = {r["log"] for r in rows}
    assert {r["outcome"] for r in rows} == {"completed"}
    spans = _chunk_spans(tmp_path / "c" / log)
    block = 256 / 4266.67
    assert TASK_CHUNK_SECONDS == 1.0 and len(spans) >= 3
    assert all(1.0 - 2 * block <= s <= 1.0 + block for s in spans[:-1]), spans
    _, path = run_protocol(plan(load_protocol(tmp_path / "dwell.yaml")), backend_spec="sim",
                           out=str(tmp_path / "run.mcap"))
    quarter = _chunk_spans(path)
    assert len(quarter) >= 3 * len(spans)
    assert all(0.25 - 2 * block <= s <= 0.25 + block for s in quarter[1:-1]), quarter


@pytest.mark.slow
def test_a_summary_log_keeps_the_records_without_the_samples(tmp_path):
    """A campaign's ``log: summary``: the same run, its log without /raw, /drive and /signals
    (read back topic by topic with the mcap library itself), its rows the live response windows,
    which are the full log's own, and which the offline analysis of the full log's samples
    agrees with (a second method)."""
    from mcap.reader import make_reader

    from analysis.recording import read
    from rig.workflows.campaign.build import run_task
    from rig.workflows.campaign.tasks import execute

    dwell = "- dwell: {frequency: 26 Hz, excitation: 10 mN, settle: 1 s, record: 1 s}"
    assert dwell in DWELL
    sweep = DWELL.replace(dwell, "- level_sweep: {frequency: 16 Hz, excitation: {from: 0 mN, "
                          "to: 4 mN}, modulation_frequency: 0.1 Hz}")
    (tmp_path / "sweep.yaml").write_text(sweep)
    full = execute(run_task(tmp_path / "sweep.yaml", sweep, "sim", "s"), "c", str(tmp_path / "f"))
    summ = execute(run_task(tmp_path / "sweep.yaml", sweep, "sim", "s", "summary"), "c",
                   str(tmp_path / "s"))
    [full_log] = {tmp_path / "f" / r["log"] for r in full}
    [summ_log] = {tmp_path / "s" / r["log"] for r in summ}

    def topics(path):
        with open(path, "rb") as f:
            return Counter(ch.topic for _, ch, _ in make_reader(f).iter_messages())

    t_full, t_summ = topics(full_log), topics(summ_log)
    assert {"/raw", "/drive", "/signals"} <= set(t_full)
    assert not {"/raw", "/drive", "/signals"} & set(t_summ)
    for topic in ("/control", "/response", "/events"):
        assert t_summ[topic] == t_full[topic] > 0, topic
    assert summ_log.stat().st_size < 0.15 * full_log.stat().st_size
    rec_s, rec_f = read(summ_log), read(full_log)
    assert rec_s.summary and not rec_f.summary and rec_s.index.size == 0
    # the rows: one per live response window, the full log's own windows
    assert [r["velocity_mm_s"] for r in summ] == \
        [w["velocity_amplitude_mm_s"] for w in rec_f.response]
    assert {r["step_kind"] for r in summ} == {"level_sweep"}
    # the offline analysis of the full log's samples reads the same response, window by window
    offline = [r for r in full if r["velocity_mm_s"] is not None]
    live = np.interp([r["excitation_mN"] for r in offline],
                     *zip(*sorted((r["excitation_mN"], r["velocity_mm_s"]) for r in summ
                                  if r["direction"] == "up"), strict=True))
    up = [k for k, r in enumerate(offline) if r["direction"] == "up" and r["excitation_mN"] > 1]
    assert up and max(abs(live[k] - offline[k]["velocity_mm_s"]) /
                      offline[k]["velocity_mm_s"] for k in up) < 0.05
    code, out = cli("analyze", str(summ_log))
    assert code == 2 and "summary log" in out


@pytest.mark.slow
def test_the_table_is_written_task_by_task_in_memory_that_does_not_grow(tmp_path):
    """write_table_of gives the table write_table gives from every row at once, and its peak
    memory (tracemalloc) for 400 tasks is that for 40: one task's rows at a time."""
    import tracemalloc

    from rig.workflows.campaign.tasks import Task, row

    def store_of(folder, n_tasks):
        store = ResultStore(folder)
        keys = []
        for k in range(n_tasks):
            t = Task("predict", f"t{k}", {"k": k})
            store.put(t.key, [row(t, "c", outcome="completed", window=w, excitation_mN=w * 0.1,
                                  velocity_mm_s=k + w / 1000) for w in range(200)])
            keys.append(t.key)
        return store, keys

    small, small_keys = store_of(tmp_path / "small", 40)
    path, n = small.write_table_of(small_keys)
    whole = small.write_table(small.rows(small_keys), name="whole.parquet")
    assert n == 40 * 200 and pq.read_table(path).equals(pq.read_table(whole))
    big, big_keys = store_of(tmp_path / "big", 400)

    def peak(store, keys):
        tracemalloc.start()
        store.write_table_of(keys)
        out = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        return out

    assert peak(big, big_keys) < 1.5 * peak(small, small_keys)
    assert pq.read_table(tmp_path / "big" / "results.parquet").num_rows == 400 * 200


def test_a_run_task_with_outcome_rows_then_its_analysis_gives_the_rows_of_a_full_task(tmp_path):
    """``rows: outcome`` (what rig reproduce runs): one row, the log and how the run ended;
    analysed_rows on that log gives the rows a task that analyses its own log gives (the same
    deterministic run, logged twice), and the step results its figures are drawn from."""
    from rig.workflows.campaign.build import run_task
    from rig.workflows.campaign.tasks import analysed_rows, execute

    dwell = "- dwell: {frequency: 26 Hz, excitation: 10 mN, settle: 1 s, record: 1 s}"
    sweep = DWELL.replace(dwell, "- level_sweep: {frequency: 16 Hz, excitation: {from: 0 mN, "
                          "to: 4 mN}, modulation_frequency: 0.1 Hz}")
    (tmp_path / "sweep.yaml").write_text(sweep)
    full = execute(run_task(tmp_path / "sweep.yaml", sweep, "sim", "s"), "c", str(tmp_path / "f"))
    task = run_task(tmp_path / "sweep.yaml", sweep, "sim", "s", rows="outcome")
    [one] = execute(task, "c", str(tmp_path / "o"))
    assert one["outcome"] == "completed" and one["window"] is None and one["log"]
    results, rows = analysed_rows(task, "c", tmp_path / "o" / one["log"],
                                  relative_to=tmp_path / "o")
    [sweep_result] = [r for r in results if r.kind == "level_sweep"]
    assert sweep_result.data is None and len(sweep_result.windows) > 20
    assert len(rows) == len(full) > 20

    def same(r):
        return {k: v for k, v in r.items() if k not in ("task", "log")}

    assert [same(r) for r in rows] == [same(r) for r in full]
    assert [r["velocity_mm_s"] for r in rows if r["step_kind"] == "level_sweep"] == \
        [w["velocity_amplitude_mm_s"] for w in sweep_result.windows]
