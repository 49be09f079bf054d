"""Where a campaign's results go: one file per finished task, then one Parquet table.

``FOLDER/tasks/KEY.json`` holds the rows of the task whose key is KEY, written atomically
(a temporary file renamed into place), so a campaign killed at any moment keeps every task that
finished and none half-written; started again, it skips them. ``FOLDER/results.parquet`` is
the table of every row (the columns of :data:`rig.workflows.campaign.tasks.COLUMNS`), rewritten
atomically when the campaign ends; pandas, polars, DuckDB and pyarrow read it as it is.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from rig.workflows.campaign.tasks import COLUMNS

TABLE = "results.parquet"


class ResultStore:
    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        self.tasks = self.folder / "tasks"
        self.tasks.mkdir(parents=True, exist_ok=True)

    def done(self, key: str) -> bool:
        return (self.tasks / f"{key}.json").exists()

    def put(self, key: str, rows: list[dict]) -> None:
        path = self.tasks / f"{key}.json"
        tmp = path.with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(json.dumps(rows))
        os.replace(tmp, path)

    def rows(self, keys=None) -> list[dict]:
        """The rows of the tasks ``keys`` (every finished task when None), in that order."""
        paths = [self.tasks / f"{k}.json" for k in keys] if keys is not None else \
            sorted(self.tasks.glob("*.json"))
        out = []
        for p in paths:
            if p.exists():
                out += json.loads(p.read_text())
        return out

    def write_table(self, rows: list[dict], name: str = TABLE) -> Path:
        import pyarrow as pa
        import pyarrow.parquet as pq

        schema = pa.schema([(c, getattr(pa, t)()) for c, t in COLUMNS.items()])
        table = pa.Table.from_pylist([{c: r.get(c) for c in COLUMNS} for r in rows],
                                     schema=schema)
        path = self.folder / name
        tmp = path.with_suffix(".parquet.tmp")
        pq.write_table(table, tmp)
        os.replace(tmp, path)
        return path
