"""``rig report LOG``: the run's test report, one self-contained HTML page
(:mod:`rig.offline.report`): printable to PDF from the browser."""

from __future__ import annotations

import sys


def main(args) -> int:
    from rig.offline.report import report_log
    from rig.session.say import say

    say(f"report: {report_log(args.log, args.out)}", sys.stdout)
    return 0
