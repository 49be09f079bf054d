"""``rig catalog`` (issue 25, item 6): 30 logs (3 of them damaged) indexed into SQLite, three
queries answered as the logs' own metadata says, and a second indexing that reads only the log
made since."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

from analysis.recording import read
from tests.rig.helpers import RIG, cli

PROTOCOL = """spec: 1
name: {name}
rig: {rig}
specimen: {{spring_stiffness: {spring}, preload_ratio: {preload}}}
limits: {{base_acceleration: 2 g, drive: 2 V, response_velocity: 2500 mm/s}}
steps:
  - {step}
"""
DWELL = "dwell: {frequency: 26 Hz, excitation: 5 mN, settle: 1 s, record: 1 s}"
SWEEP = ("level_sweep: {frequency: 16 Hz, excitation: {from: 0 mN, to: 4 mN}, "
         "modulation_frequency: 0.2 Hz}")



def _run(tmp: Path, name: str, spring: str, preload: float, step: str, operator: str) -> Path:
    p = tmp / f"{name}.yaml"
    p.write_text(PROTOCOL.format(name=name, rig=RIG, spring=spring, preload=preload, step=step))
    log = tmp / f"{name}.mcap"
    code, out = cli("run", str(p), "--yes", "--quiet", "--operator", operator, "--out",
                     str(log))
    assert code == 0, out
    return log


@pytest.fixture(scope="module")
def archive(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("catalog")
    made = [_run(tmp, "dwell-a", "42.1 kN/m", 0.95, DWELL, "Ann"),
            _run(tmp, "dwell-b", "99.8 kN/m", 0.75, DWELL, "Bob"),
            _run(tmp, "sweep-a", "42.1 kN/m", 0.95, SWEEP, "Ann")]
    arc = tmp / "archive"
    for k in range(27):  # copies in a tree of folders: 9 of each
        folder = arc / f"day{k % 3}"
        folder.mkdir(parents=True, exist_ok=True)
        shutil.copy(made[k % 3], folder / f"run{k:02d}.mcap")
    data = made[0].read_bytes()
    (arc / "cut.mcap").write_bytes(data[:300])
    (arc / "garbage.mcap").write_bytes(os.urandom(5000))
    (arc / "empty.mcap").write_bytes(b"")
    return arc, made, tmp


def _meta(path: Path) -> dict | None:
    try:
        rec = read(path)
    except Exception:  # noqa: BLE001 - damaged
        return None
    return {"outcome": rec.outcome, "spring": rec.specimen.spring_stiffness_n_per_m / 1e3,
            "preload": rec.specimen.preload_ratio, "operator": rec.metadata["audit"]["operator"],
            "kinds": {s.kind for s in rec.plan.steps}}


def test_thirty_logs_indexed_queried_and_indexed_again_incrementally(archive):
    arc, made, tmp = archive
    code, out = cli("catalog", str(arc))
    assert code == 0 and "30 logs read (new or changed; 3 damaged), 0 unchanged" in out
    truth = {str(p.relative_to(arc)): _meta(p) for p in sorted(arc.rglob("*.mcap"))}
    assert sum(m is None for m in truth.values()) == 3

    def logs(*argv) -> set[str]:
        code, out = cli("catalog", str(arc), *argv, "--json")
        assert code == 0, out
        return {r["log"] for r in json.loads(out[out.index("["):out.rindex("]") + 1])}

    # 1. every completed level sweep of the 42.1 kN/m spring at preload 0.95
    want = {k for k, m in truth.items() if m and m["outcome"] == "completed" and
            "level_sweep" in m["kinds"] and m["spring"] == 42.1 and m["preload"] == 0.95}
    assert len(want) == 9
    assert logs("--query", "outcome=completed", "kind=level_sweep", "spring=42.1",
                "preload=0.95") == want
    # 2. Bob's runs this month (his are the 99.8 kN/m dwells)
    month = read(made[1]).run.start_unix_ns
    from datetime import UTC, datetime

    since = datetime.fromtimestamp(month / 1e9, UTC).strftime("%Y-%m-01")
    want = {k for k, m in truth.items() if m and m["operator"] == "Bob"}
    assert len(want) == 9 and logs("--query", "operator=Bob", f"since={since}") == want
    # 3. plain SQL: the damaged logs
    want = {k for k, m in truth.items() if m is None}
    assert logs("--sql", "SELECT log FROM runs WHERE damaged IS NOT NULL") == want

    # one more log, made after the first indexing: only it is read
    new = _run(tmp, "dwell-c", "337 kN/m", 1.1, DWELL, "Cy")
    shutil.copy(new, arc / "day0" / "new.mcap")
    code, out = cli("catalog", str(arc))
    assert "1 logs read (new or changed; 0 damaged), 30 unchanged, 0 gone" in out
    assert logs("--query", "operator=Cy") == {"day0/new.mcap"}
    # the steps table numbers steps as rig analyze does (from 1), with their validity
    code, out = cli("catalog", str(arc), "--sql",
                     "SELECT DISTINCT step, kind, valid FROM steps WHERE log = 'day0/new.mcap'",
                     "--json")
    rows = json.loads(out[out.index("["):out.rindex("]") + 1])
    assert rows == [{"step": 1, "kind": "dwell", "valid": 1}]


def test_a_bad_query_is_refused_with_the_keys(archive):
    arc, _, _ = archive
    cli("catalog", str(arc))
    code, out = cli("catalog", str(arc), "--query", "colour=red")
    assert code == 2 and "KEY one of" in out
    code, out = cli("catalog", str(arc), "--sql", "DELETE FROM runs")
    assert code == 2 and "the query failed" in out
