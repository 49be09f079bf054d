"""``rig run``: run a protocol (the simulated rig unless ``--backend``) into a new log.

The exit status is the run's outcome, the same as the log's end record and the last line on
the screen: :data:`EXIT_CODES`.
"""

from __future__ import annotations

import sys

from rig.commands.common import load
from rig.errors import UsageError

#: Exit status by outcome (2 is a bad input: nothing was run). The same list is in the
#: README and in `rig run --help`.
EXIT_CODES = {"completed": 0, "error": 3, "aborted": 4, "interrupted": 130}


def main(args) -> int:
    from rig.console import ConsolePrompter, LiveDisplay
    from rig.plan import plan
    from rig.prompts import AutoConfirm
    from rig.session import run_protocol, say

    proto = load(args)
    pl = plan(proto)
    if not pl.ok:
        for s in pl.steps:
            for v in s.violations:
                print(f"step {s.index + 1} ({s.kind}): {v}", file=sys.stderr)
        raise UsageError("the protocol would exceed its limits (see rig check); nothing was run")
    if not args.yes and not sys.stdin.isatty():
        raise UsageError("the protocol has prompts and there is no terminal to answer them: "
                         "use --yes for unattended runs")
    prompter = AutoConfirm() if args.yes else ConsolePrompter()
    display = LiveDisplay(every_s=max(10.0, pl.duration_s / 10)) if not args.quiet else None
    res, path = run_protocol(pl, backend_spec=args.backend, out=args.out, prompter=prompter,
                             display=display, vibrometer=not args.no_vibrometer)
    say(f"{res.outcome}: {res.reason}", sys.stderr)
    say(f"log: {path}", sys.stdout)
    return EXIT_CODES.get(res.outcome, 3)
