"""``rig catalog ARCHIVE``: index a folder tree of run logs into a SQLite catalog and search it
(:mod:`rig.offline.catalog`).

    rig catalog runs/                          index (only new or changed logs are read)
    rig catalog runs/ --query outcome=completed kind=level_sweep spring=42.1 preload=0.95 \
        since=2026-12-01
    rig catalog runs/ --sql "SELECT kind, count(*) FROM steps GROUP BY kind"
"""

from __future__ import annotations

import json
import sqlite3
import sys
from pathlib import Path

from rig.errors import UsageError

SHOWN = ("start_utc", "outcome", "protocol", "spring_kN_m", "preload_ratio", "operator",
         "sample", "valid", "log")


def main(args) -> int:
    from rig.offline import catalog as cat
    from rig.session.say import say

    archive = Path(args.archive)
    if not archive.is_dir():
        raise UsageError(f"{archive}: not a folder of logs")
    db = Path(args.db) if args.db else archive / "catalog.sqlite"
    if not (args.query or args.sql) or args.reindex:
        def progress(n, total, name):
            if n % 50 == 0 or n == total:
                say(f"  {n}/{total} logs looked at", sys.stderr)

        s = cat.index(archive, db, progress)
        say(f"catalog {db}: {s.read} logs read (new or changed; {s.damaged} damaged), "
            f"{s.unchanged} unchanged, {s.removed} gone", sys.stderr)
    if not db.exists():
        raise UsageError(f"{db}: no catalog yet: run rig catalog {archive} first")
    try:
        if args.sql:
            rows = cat.sql_rows(db, args.sql)
        elif args.query:
            terms = {}
            for term in args.query:
                key, sep, value = term.partition("=")
                if not sep or key not in cat.QUERY_KEYS:
                    raise UsageError(f"--query {term!r}: expected KEY=VALUE with KEY one of "
                                     + ", ".join(cat.QUERY_KEYS))
                terms[key] = value
            rows = cat.query(db, terms)
        else:
            return 0
    except (sqlite3.Error, ValueError) as exc:
        raise UsageError(f"the query failed: {exc}") from None
    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    if args.sql:  # the query's own columns
        cols = list(rows[0]) if rows else []
    else:
        cols = [c for c in SHOWN if rows and c in rows[0]]
    print("\t".join(cols))
    for r in rows:
        print("\t".join("" if r[c] is None else f"{r[c]:.4g}" if isinstance(r[c], float)
                        else str(r[c]) for c in cols))
    say(f"{len(rows)} rows", sys.stderr)
    return 0
