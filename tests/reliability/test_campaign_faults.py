"""Campaigns never lose or misreport work (the fault matrix's campaign rows): a task touches
only the files it creates, a second campaign on a folder is refused, a failed task runs again
on resume and counts in the exit status, a full disk (a real one: a small tmpfs) is a clean
error that resumes, and hostile campaign files are refused before anything is built."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from rig.workflows.campaign.build import run_task, tasks_of
from rig.workflows.campaign.spec import load_campaign
from rig.workflows.campaign.store import MAX_ATTEMPTS, ResultStore
from rig.workflows.campaign.tasks import execute, row
from tests.rig.helpers import RIG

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
PREDICTIONS = """spec: 1
name: linear
kind: predictions
grid: {springs: [2370 kN/m], preloads: [0], frequencies: [30 Hz, 60 Hz], levels: [1 mN]}
"""


def _write(folder: Path, text: str, name: str = "c.yaml") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "dwell.yaml").write_text(DWELL)
    (folder / name).write_text(text)
    return folder / name


def _campaign(path: Path, out: Path, timeout: float = 300, *extra):
    return subprocess.run([sys.executable, "-m", "rig.cli", "campaign", str(path), "--out",
                           str(out), "--workers", "1", *extra], capture_output=True,
                          text=True, timeout=timeout, cwd=path.parent)


def _table(out: Path):
    return pq.read_table(out / "results.parquet").to_pylist()


@pytest.mark.slow
def test_a_task_touches_only_the_files_it_creates(tmp_path):
    """Two attempts of one run task in one folder (as two campaigns, or a resumed one, would
    make them): each writes its own log, and a file of the same task's name that it did not
    create is left alone."""
    proto = _write(tmp_path, "spec: 1\nname: x\nprotocols: [dwell.yaml]\n").parent / "dwell.yaml"
    task = run_task(proto, proto.read_text(), "sim", "dwell")
    logs = tmp_path / "out" / "logs"
    logs.mkdir(parents=True)
    theirs = [logs / f"{task.key}.mcap", logs / f"{task.key}-0000.mcap"]
    for p in theirs:
        p.write_bytes(b"another campaign's log")
    a = execute(task, "c", str(tmp_path / "out"))
    b = execute(task, "c", str(tmp_path / "out"))
    assert {r["outcome"] for r in a + b} == {"completed"}
    mine = {a[0]["log"], b[0]["log"]}
    assert len(mine) == 2, mine  # each attempt its own log
    assert all((tmp_path / "out" / p).stat().st_size > 1000 for p in mine)
    assert all(p.read_bytes() == b"another campaign's log" for p in theirs)


@pytest.mark.slow
def test_a_second_campaign_on_a_folder_is_refused_while_the_first_holds_it(tmp_path):
    path = _write(tmp_path, PREDICTIONS)
    out = tmp_path / "out"
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys\nfrom rig.workflows.campaign.store import "
         f"ResultStore\nwith ResultStore({str(out)!r}).locked():\n    print('held', "
         "flush=True)\n    sys.stdin.read()"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
        text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        second = _campaign(path, out, 60)
        assert second.returncode == 4, second.stderr
        assert "another campaign is using this folder" in second.stderr
        assert f"pid {holder.pid}" in second.stderr
        assert "Traceback" not in second.stderr
        assert not list((out / "tasks").glob("*.json"))  # it ran nothing
    finally:
        holder.stdin.close()
        holder.wait(30)
    again = _campaign(path, out)  # the first has gone (however it ended): the folder is free
    assert again.returncode == 0, again.stderr
    assert {r["outcome"] for r in _table(out)} == {"completed"}


@pytest.mark.slow
def test_a_failed_task_runs_again_on_resume_and_counts_in_the_exit_status(tmp_path):
    """The store as a crashed attempt and a thrice-failed task leave it: the first runs again
    and completes; the second is not run again, and the campaign exits 4 saying so."""
    path = _write(tmp_path, PREDICTIONS)
    c, doc = load_campaign(path)
    first, second = tasks_of(c, doc)
    out = tmp_path / "out"
    store = ResultStore(out)
    assert not store.put(first.key, [row(first, "linear", outcome="crashed")])
    for _ in range(MAX_ATTEMPTS):
        assert not store.put(second.key, [row(second, "linear", outcome="failed",
                                              error="MemoryError: planted")])
    assert store.to_run(first.key) and not store.to_run(second.key)
    done = _campaign(path, out)
    assert done.returncode == 4, done.stderr
    assert "0 done before, 1 run now (1 failed)" in done.stderr, done.stderr
    assert f"failed {MAX_ATTEMPTS} times" in done.stderr
    rows = {r["task"]: r for r in _table(out)}
    assert rows[first.key]["outcome"] == "completed" and rows[first.key]["stable"]
    assert rows[second.key]["outcome"] == "failed"
    assert ResultStore(out).done(first.key)


def _mount_tmpfs(where: Path, size: str) -> None:
    where.mkdir()
    try:
        subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)],
                       check=True, capture_output=True, timeout=10)
    except (subprocess.CalledProcessError, FileNotFoundError) as exc:
        pytest.skip(f"a small file system for a real full disk needs mount (root): {exc}")


@pytest.mark.slow
def test_a_campaign_on_a_full_disk_is_a_clean_error_and_resumes(tmp_path):
    """A real ENOSPC: the campaign's folder on a 700 KiB tmpfs, which its 8 run logs outgrow.
    The campaign ends with exit 4 and no traceback, no half-written file in its store; the
    disk made larger, the same command runs what is missing and exits 0 with every task
    completed once."""
    path = _write(tmp_path, GRID)
    disk = tmp_path / "disk"
    _mount_tmpfs(disk, "700k")
    try:
        out = disk / "out"
        full = _campaign(path, out)
        assert full.returncode == 4, full.stderr[-3000:]
        assert "Traceback" not in full.stderr, full.stderr[-3000:]
        assert not [p for p in (out / "tasks").iterdir() if p.name.endswith(".tmp")]
        stored = sorted(p.name for p in (out / "tasks").glob("*.json")
                        if not p.name.endswith(".failed.json"))
        assert len(stored) < 8, "the disk did not fill: the test proves nothing"
        subprocess.run(["mount", "-o", "remount,size=64m", str(disk)], check=True, timeout=10)
        again = _campaign(path, out)
        assert again.returncode == 0, again.stderr[-3000:]
        assert f"{len(stored)} done before, {8 - len(stored)} run now (0 failed)" in \
            again.stderr, again.stderr[-2000:]
        t = _table(out)
        assert len(t) == 8 and {r["outcome"] for r in t} == {"completed"}
        assert len({r["task"] for r in t}) == 8
        assert all((out / r["log"]).stat().st_size > 1000 for r in t)
    finally:
        subprocess.run(["umount", "-l", str(disk)], capture_output=True, timeout=10)


def _grid(n_each: list[int]) -> str:
    springs = ", ".join(f"{10 + k} kN/m" for k in range(n_each[0]))
    preloads = ", ".join(f"{k / 1000:g}" for k in range(n_each[1]))
    freqs = ", ".join(f"{1 + k / 10:g} Hz" for k in range(n_each[2]))
    levels = ", ".join(f"{1 + k / 100:g} mN" for k in range(n_each[3]))
    return (f"grid:\n  template: dwell.yaml\n  springs: [{springs}]\n  preloads: [{preloads}]"
            f"\n  frequencies: [{freqs}]\n  levels: [{levels}]\n")


def _fifo(folder: Path) -> str:
    os.mkfifo(folder / "a-fifo.yaml")
    return "protocols: ['*.yaml']\n"


HOSTILE = {
    # name: (campaign body, what the error says, the key it names)
    "a grid of 10^10 runs": (lambda d: "kind: runs\n" + _grid([100, 100, 1000, 1000]),
                             "more than 10000", "grid"),
    "a predictions grid of 10^8 readings": (
        lambda d: "kind: predictions\n" + _grid([100, 100, 10, 1000]).replace(
            "  template: dwell.yaml\n", ""), "more than", "grid"),
    "a basin count of 10^8": (
        lambda d: "kind: basins\nbasins: {spring: 42.1 kN/m, preload: 1.1, frequency: 16 Hz, "
                  "excitation: 2 mN, displacement: '-3 mm:3 mm:100000000'}\n",
        "more than 250000", "basins.displacement"),
    "a basin map of 10^8 states": (
        lambda d: "kind: basins\nbasins: {spring: 42.1 kN/m, preload: 1.1, frequency: 16 Hz, "
                  "excitation: 2 mN, displacement: '-3 mm:3 mm:10000', velocity: "
                  "'-1 m/s:1 m/s:10000'}\n", "more than 250000", "basins"),
    "rig: /dev/zero": (lambda d: "kind: predictions\nrig: /dev/zero\ngrid: {springs: "
                       "[42.1 kN/m], preloads: [1], frequencies: [16 Hz], levels: [1 mN]}\n",
                       "not a regular file", ""),
    "a protocol glob that matches a FIFO": (lambda d: _fifo(d), "not a regular file", ""),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_a_hostile_campaign_file_is_refused_before_anything_is_built(tmp_path, case):
    body, says, key = HOSTILE[case]
    path = _write(tmp_path, "")
    path.write_text("spec: 1\nname: hostile\n" + body(tmp_path))
    t0 = time.monotonic()
    done = _campaign(path, tmp_path / "out", 60)
    took = time.monotonic() - t0
    assert done.returncode == 2, done.stderr[-2000:]
    err = done.stderr
    assert says in err and "Traceback" not in err, err
    assert (f": {key}" in err) if key else True, err
    assert took < 20, took
    assert not (tmp_path / "out" / "tasks").exists() or not any(
        (tmp_path / "out" / "tasks").iterdir())


def test_a_damaged_failed_record_is_not_run_again_blindly(tmp_path):
    store = ResultStore(tmp_path)
    (store.tasks / "abc.failed.json").write_text("{not json")
    assert store.attempts("abc") == MAX_ATTEMPTS and not store.to_run("abc")
    (store.tasks / "def.failed.json").write_text(json.dumps({"attempts": 1, "rows": []}))
    assert store.to_run("def")
