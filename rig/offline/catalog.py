"""A catalog of run logs: one SQLite database over a folder tree of logs, searched by metadata.

**Why SQLite** (Python's own ``sqlite3``): a catalog is a few rows per run, written now and
then and read by people's queries; SQLite is one file beside the archive, safe against a
crash mid-write (transactions), readable by any SQL tool and by every language, and needs no
package or server. DuckDB would be faster on analytical scans of millions of rows, which the
result tables (Parquet) already serve.

Tables (``rig catalog ARCHIVE --sql "..."`` runs plain SQL on them):

``runs``: one row per log: ``log`` (its path under the archive), ``size``, ``mtime_ns``,
``protocol``, ``outcome``, ``reason``, ``start_utc``, ``end_utc`` (ISO 8601, UTC),
``operator``, ``sample``, ``host``, ``software``, ``rig``, ``rig_revision``, ``spring_kN_m``,
``preload_ratio``, ``valid`` (1: every sine step's record valid, 0: not, NULL: no sine step)
and ``damaged`` (why the log could not be read; NULL for a good one).

``steps``: one row per planned step of a log: ``log``, ``step`` (from 1, as ``rig analyze``
numbers them), ``kind``, ``summary``, ``frequency_hz``, ``reached`` (1 if it ran), ``valid``
and ``invalid`` (rig.planning.steps.validity), and its key results from the run's own
response records: ``windows``, ``excitation_mN_max``, ``velocity_mm_s_max``.

Indexing is incremental: a log whose size and modification time are those already
catalogued is not read again; a changed one is read again, a removed one dropped.
"""

from __future__ import annotations

import sqlite3
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from analysis.log_meta import ISO_UTC, utc

SCHEMA = """
CREATE TABLE IF NOT EXISTS runs (
    log TEXT PRIMARY KEY, size INTEGER, mtime_ns INTEGER, protocol TEXT, outcome TEXT,
    reason TEXT, start_utc TEXT, end_utc TEXT, operator TEXT, sample TEXT, host TEXT,
    software TEXT, rig TEXT, rig_revision INTEGER, spring_kN_m REAL, preload_ratio REAL,
    valid INTEGER, damaged TEXT);
CREATE TABLE IF NOT EXISTS steps (
    log TEXT, step INTEGER, kind TEXT, summary TEXT, frequency_hz REAL, reached INTEGER,
    valid INTEGER, invalid TEXT, windows INTEGER, excitation_mN_max REAL,
    velocity_mm_s_max REAL, PRIMARY KEY (log, step));
"""

#: ``--query`` keys: what each one matches (a column of runs, or of steps for ``kind``).
QUERY_KEYS = {
    "protocol": "runs.protocol = ?", "outcome": "runs.outcome = ?",
    "operator": "runs.operator = ?", "sample": "runs.sample = ?",
    "spring": "abs(runs.spring_kN_m - ?) < 1e-6", "preload": "abs(runs.preload_ratio - ?) < 5e-4",
    "since": "runs.start_utc >= ?", "before": "runs.start_utc < ?",
    "valid": "runs.valid = ?", "rig": "runs.rig = ?",
    "kind": "runs.log IN (SELECT log FROM steps WHERE kind = ? AND reached = 1)",
}


@dataclass(frozen=True)
class Indexed:
    read: int  # logs read (new or changed)
    unchanged: int
    removed: int
    damaged: int  # of those read


def connect(db: Path) -> sqlite3.Connection:
    con = sqlite3.connect(db)
    con.executescript(SCHEMA)
    return con


def index(archive: Path, db: Path, progress=None) -> Indexed:
    """Bring the catalog ``db`` up to date with the logs under ``archive``."""
    archive = Path(archive)
    logs = sorted(p for p in archive.rglob("*.mcap") if p.is_file())
    con = connect(db)
    try:
        known = {row[0]: (row[1], row[2]) for row in
                 con.execute("SELECT log, size, mtime_ns FROM runs")}
        seen, read, damaged = set(), 0, 0
        for n, path in enumerate(logs, 1):
            name = str(path.relative_to(archive))
            seen.add(name)
            st = path.stat()
            if known.get(name) == (st.st_size, st.st_mtime_ns):
                continue
            run, steps = _rows(path, name, st)
            read += 1
            damaged += run["damaged"] is not None
            with con:  # one transaction a log: a crash leaves the catalog as it was
                con.execute("DELETE FROM steps WHERE log = ?", (name,))
                con.execute(f"INSERT OR REPLACE INTO runs ({', '.join(run)}) VALUES "
                            f"({', '.join('?' * len(run))})", tuple(run.values()))
                for s in steps:
                    con.execute(f"INSERT INTO steps ({', '.join(s)}) VALUES "
                                f"({', '.join('?' * len(s))})", tuple(s.values()))
            if progress is not None:
                progress(n, len(logs), name)
        gone = [k for k in known if k not in seen]
        with con:
            for name in gone:
                con.execute("DELETE FROM runs WHERE log = ?", (name,))
                con.execute("DELETE FROM steps WHERE log = ?", (name,))
        return Indexed(read, len(logs) - read, len(gone), damaged)
    finally:
        con.close()


def query(db: Path, terms: dict[str, str]) -> list[dict]:
    """The runs matching every ``--query`` term (KEY=VALUE, :data:`QUERY_KEYS`)."""
    where, args = [], []
    for key, value in terms.items():
        if key not in QUERY_KEYS:
            raise KeyError(key)
        where.append(QUERY_KEYS[key])
        args.append(_typed(key, value))
    sql = "SELECT * FROM runs" + (" WHERE " + " AND ".join(where) if where else "") + \
        " ORDER BY start_utc, log"
    return sql_rows(db, sql, args)


def sql_rows(db: Path, sql: str, args=()) -> list[dict]:
    """Plain SQL on the catalog (read-only)."""
    con = sqlite3.connect(f"file:{Path(db).absolute()}?mode=ro", uri=True)
    try:
        cur = con.execute(sql, tuple(args))
        names = [d[0] for d in cur.description or ()]
        return [dict(zip(names, row, strict=True)) for row in cur]
    finally:
        con.close()


def _typed(key: str, value: str):
    if key in ("spring", "preload"):
        return float(value.lower().removesuffix("kn/m").strip())
    if key == "valid":
        return int(value.lower() in ("1", "true", "yes"))
    if key in ("since", "before") and len(value) == 10:
        return value  # a date: ISO strings compare in time order
    return value


def _rows(path: Path, name: str, st) -> tuple[dict, list[dict]]:
    from analysis.recording import read

    base = {"log": name, "size": st.st_size, "mtime_ns": st.st_mtime_ns}
    try:
        rec = read(path)
    except Exception as exc:  # noqa: BLE001 - a damaged log is a row saying why
        return {**base, "damaged": f"{type(exc).__name__}: {exc}"[:500]}, []
    steps = list(_steps(rec, name))
    judged = [s["valid"] for s in steps if s["valid"] is not None]
    audit, rig = rec.metadata.get("audit", {}), rec.metadata.get("rig", {})
    sp = rec.specimen
    run = {**base, "protocol": rec.run.protocol, "outcome": rec.outcome,
           "reason": rec.end_meta.reason if rec.end_meta else None,
           "start_utc": utc(rec.run.start_unix_ns, ISO_UTC),
           "end_utc": utc(rec.end_meta.finished_unix_ns, ISO_UTC) if rec.end_meta else None,
           "operator": audit.get("operator"), "sample": audit.get("sample"),
           "host": audit.get("host"), "software": rec.run.software, "rig": rig.get("name"),
           "rig_revision": rig.get("revision"),
           "spring_kN_m": sp.spring_stiffness_n_per_m / 1e3 if sp else None,
           "preload_ratio": sp.preload_ratio if sp else None,
           "valid": (int(all(judged)) if judged else None),
           "damaged": "; ".join(rec.problems) or None}
    return run, steps


def _steps(rec, name: str) -> Iterator[dict]:
    from rig.planning.steps.validity import CAUSES, bounds_of, flagged

    b = bounds_of(rec)
    for step in rec.plan.steps if rec.plan is not None else ():
        mine = [s for s in rec.segments if s.step == step.index]
        spans = [((s.drive_index + rec.run.ai_latency_samples) / rec.sample_rate_hz,
                  (s.drive_index + rec.run.ai_latency_samples + s.samples) / rec.sample_rate_hz)
                 for s in mine if s.segment.record and s.segment.kind != "check"]
        found = flagged(rec, b, step.index, spans) if b is not None and spans else None
        valid, why = None, None
        if found is not None:
            bad = [c for c in CAUSES if found[0][c] > 0]
            valid, why = int(not bad), ", ".join(bad) or None
        resp = [r for r in rec.response if r.get("step") == step.index]
        yield {"log": name, "step": step.index + 1, "kind": step.kind, "summary": step.summary,
               "frequency_hz": step.frequency_hz or None, "reached": int(bool(mine)),
               "valid": valid, "invalid": why, "windows": len(resp),
               "excitation_mN_max": max((r["excitation_mN"] for r in resp), default=None),
               "velocity_mm_s_max": max((r["velocity_amplitude_mm_s"] for r in resp),
                                        default=None)}
