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


def main(args) -> int:
    from rig.commands.campaign import run_and_report
    from rig.session.assemble import say
    from rig.workflows.campaign.tasks import Task

    logs = logs_of(args.logs)
    # the log's content is part of the key: a log rewritten (recovered) is analysed again
    tasks = [Task("reanalyze", p.name, {"log": str(p.resolve()), "size": p.stat().st_size,
                                         "mtime_ns": p.stat().st_mtime_ns}) for p in logs]
    folder = Path(args.out) if args.out else Path("campaigns") / "reanalysis"
    say(f"reanalyze: {len(tasks)} logs into {folder}", sys.stderr)
    return run_and_report(tasks, folder, "reanalyze", args)
