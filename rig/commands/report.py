"""``rig report LOG``: the run's test report, one self-contained HTML page
(:mod:`rig.offline.report`): printable to PDF from the browser."""

from __future__ import annotations

import sys
from pathlib import Path


def main(args) -> int:
    from analysis.recording import read
    from rig.offline.analyze import analyze
    from rig.offline.report import write
    from rig.session.assemble import say

    rec = read(args.log)
    out = Path(args.out) if args.out else Path(args.log).with_suffix(".html")
    path = write(rec, analyze(rec), out)
    say(f"report: {path}", sys.stdout)
    return 0
