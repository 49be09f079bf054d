"""Where a campaign's results go: one file per task, then one Parquet table.

``FOLDER/tasks/KEY.json`` holds the rows of the task whose key is KEY, written atomically
(a temporary file renamed into place), so a campaign killed at any moment keeps every task that
finished and none half-written. A task whose run failed (an exception, a worker that died, a
run that ended in error, crashed or was interrupted: :data:`RETRIED`) is stored as
``KEY.failed.json`` with its attempts: started again, the campaign skips the tasks that are
done and runs the failed ones again, up to :data:`MAX_ATTEMPTS` attempts in all; a task that
failed that often is left failed, and counted so in the exit status. A task whose result is
*not completed* for a reason of its own (a run aborted at a limit, a damaged log reanalysed)
is done: running it again would give the same.

``FOLDER/results.parquet`` is the table of every row (the columns of
:data:`rig.workflows.campaign.tasks.COLUMNS`), rewritten atomically when the campaign ends;
pandas, polars, DuckDB and pyarrow read it as it is.

**One campaign at a time**: :meth:`ResultStore.locked` holds an exclusive lock on
``FOLDER/.campaign.lock`` (``flock``: released by the system when the process ends, however
it ends); a second campaign on the same folder is refused with the first one's process id.
**A full disk** (or any error storing) stops the campaign with :class:`StoreError`, naming
the folder; nothing half-written is left, and every task stored so far is kept.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import socket
from collections.abc import Iterator
from pathlib import Path

from rig.errors import IncompleteError
from rig.workflows.campaign.tasks import COLUMNS

TABLE = "results.parquet"
LOCK = ".campaign.lock"
MAX_ATTEMPTS = 3
#: Row outcomes that say the task did not do its work (and is run again on resume).
RETRIED = frozenset({"failed", "error", "crashed", "interrupted"})


class StoreError(IncompleteError):
    """A campaign's results could not be stored (its folder named): exit status 4."""


class FolderInUseError(StoreError):
    """Another campaign holds the folder."""


def task_failed(rows: list[dict]) -> bool:
    return any(r.get("outcome") in RETRIED for r in rows)


class ResultStore:
    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        self.tasks = self.folder / "tasks"
        try:
            self.tasks.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise StoreError(_cannot(self.folder, exc)) from None
        self._lock_file = None
        self._lock_depth = 0

    # ---- one campaign at a time --------------------------------------------------------------

    @contextlib.contextmanager
    def locked(self) -> Iterator[ResultStore]:
        """Hold the folder for this campaign (re-entrant for this store)."""
        import fcntl

        if self._lock_depth == 0:
            f = open(self.folder / LOCK, "a+")  # noqa: SIM115 - held until the campaign ends
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                f.seek(0)
                holder = f.read(200).strip() or "another process"
                f.close()
                raise FolderInUseError(
                    f"{self.folder}: another campaign is using this folder ({holder}); wait "
                    "for it to end, or give this one another --out") from None
            f.seek(0)
            f.truncate()
            f.write(f"pid {os.getpid()} on {socket.gethostname()}\n")
            f.flush()
            self._lock_file = f
        self._lock_depth += 1
        try:
            yield self
        finally:
            self._lock_depth -= 1
            if self._lock_depth == 0 and self._lock_file is not None:
                self._lock_file.close()  # the lock goes with it
                self._lock_file = None

    # ---- tasks -------------------------------------------------------------------------------

    def _path(self, key: str, failed: bool = False) -> Path:
        return self.tasks / (f"{key}.failed.json" if failed else f"{key}.json")

    def done(self, key: str) -> bool:
        return self._path(key).exists()

    def attempts(self, key: str) -> int:
        """How often a task failed before (0 if it never ran or is done)."""
        path = self._path(key, failed=True)
        if self.done(key) or not path.exists():
            return 0
        try:
            return int(json.loads(path.read_text())["attempts"])
        except (ValueError, KeyError, TypeError, OSError):
            return MAX_ATTEMPTS  # a record we cannot read: do not run it again blindly

    def to_run(self, key: str) -> bool:
        return not self.done(key) and self.attempts(key) < MAX_ATTEMPTS

    def put(self, key: str, rows: list[dict]) -> bool:
        """Store a task's rows; True if it is done, False if it failed (and may run again)."""
        if task_failed(rows):
            n = self.attempts(key) + 1
            self._write(self._path(key, failed=True), json.dumps({"attempts": n,
                                                                 "rows": rows}))
            return False
        self._write(self._path(key), json.dumps(rows))
        self._path(key, failed=True).unlink(missing_ok=True)  # this campaign's own record
        return True

    def rows(self, keys=None) -> list[dict]:
        """The rows of the tasks ``keys`` (every stored task when None), in that order: a done
        task's, else its last failed attempt's."""
        if keys is None:
            keys = sorted({p.name.split(".")[0] for p in self.tasks.glob("*.json")})
        out = []
        for k in keys:
            if self._path(k).exists():
                out += json.loads(self._path(k).read_text())
            elif self._path(k, failed=True).exists():
                out += json.loads(self._path(k, failed=True).read_text())["rows"]
        return out

    def write_table_of(self, keys, name: str = TABLE) -> tuple[Path, int]:
        """The table of the tasks ``keys`` (as :meth:`rows` orders them), written task by task:
        one task's rows are in memory at a time, whatever the campaign's size. Returns the
        table's path and its row count."""
        return self._write_parquet((self.rows([key]) for key in keys), name)

    def write_table(self, rows: list[dict], name: str = TABLE) -> Path:
        return self._write_parquet([rows], name)[0]

    def _write_parquet(self, batches, name: str) -> tuple[Path, int]:
        """Each batch of rows as a row group of one Parquet file, written beside and moved into
        place (a reader never sees half a table)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        schema = pa.schema([(c, getattr(pa, t)()) for c, t in COLUMNS.items()])
        path = self.folder / name
        tmp = path.with_name(f".{name}.{os.getpid()}.tmp")
        count = 0
        try:
            with pq.ParquetWriter(tmp, schema) as writer:
                for rows in batches:
                    if rows:
                        writer.write_table(pa.Table.from_pylist(
                            [{c: r.get(c) for c in COLUMNS} for r in rows], schema=schema))
                        count += len(rows)
                if not count:  # an empty table still has its columns
                    writer.write_table(schema.empty_table())
            os.replace(tmp, path)
        except OSError as exc:
            tmp.unlink(missing_ok=True)
            raise StoreError(_cannot(self.folder, exc)) from None
        return path, count

    def _write(self, path: Path, text: str) -> None:
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        try:
            with open(tmp, "w") as f:
                f.write(text)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
        except OSError as exc:
            with contextlib.suppress(OSError):
                tmp.unlink(missing_ok=True)
            raise StoreError(_cannot(self.folder, exc)) from None


def _cannot(folder: Path, exc: OSError) -> str:
    why = "the disk is full" if exc.errno in (errno.ENOSPC, errno.EDQUOT) else \
        (exc.strerror or str(exc))
    return (f"campaign folder {folder}: cannot store results ({why}); every task stored "
            "before is kept, and the campaign goes on from there when started again")
