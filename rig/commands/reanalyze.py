"""``rig reanalyze FOLDER_OR_GLOB``: the analysis of ``rig analyze`` over an archive of logs, in
parallel on Dask, into the campaign table; a damaged log is a row with its error."""

from __future__ import annotations

import glob
import sys
from pathlib import Path

from rig.errors import UsageError


def logs_of(where: str) -> list[Path]:
    p = Path(where)
    found = sorted(p.rglob("*.mcap")) if p.is_dir() else sorted(Path(x) for x in glob.glob(where))
    if not found:
        raise UsageError(f"{where}: no .mcap log there")
    return found


def _identity(p: Path) -> dict:
    """Size and time of a log; a dangling link or a file that cannot be seen is still a task
    (its row says why it could not be read), never a stop before anything runs."""
    try:
        st = p.stat()
    except OSError as exc:
        return {"size": None, "mtime_ns": None, "unreadable": exc.strerror or str(exc)}
    return {"size": st.st_size, "mtime_ns": st.st_mtime_ns}


def main(args) -> int:
    from rig.commands.campaign import run_and_report
    from rig.session.say import say
    from rig.workflows.campaign.tasks import Task

    logs = logs_of(args.logs)
    # the log's content is part of the key: a log rewritten (recovered) is analysed again
    tasks = [Task("reanalyze", p.name, {"log": str(p.absolute()), **_identity(p)})
             for p in logs]
    folder = Path(args.out) if args.out else Path("campaigns") / "reanalysis"
    say(f"reanalyze: {len(tasks)} logs into {folder}", sys.stderr)
    return run_and_report(tasks, folder, "reanalyze", args)
