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
    from rig.planning.plan import plan
    from rig.run.prompts import AutoConfirm
    from rig.session.assemble import run_protocol
    from rig.session.say import say
    from rig.subscribers.console import ConsolePrompter, LiveDisplay

    proto = load(args)
    if args.plugins:
        from rig.subscribers.plugins import check_names

        check_names(args.plugins)
    pl = plan(proto)
    if not pl.ok:
        for s in pl.steps:
            for v in s.violations:
                print(f"step {s.index + 1} ({s.kind}): {v}", file=sys.stderr)
        raise UsageError("the protocol would exceed its limits or cannot run on this rig (see rig "
                         "check); nothing was run")
    prompts = [s for s in pl.steps if any(g.kind == "prompt" for g in s.segments)]
    terminal = sys.stdin.isatty()
    if prompts and not args.yes and not terminal and not args.live:
        raise UsageError(f"the protocol has {len(prompts)} prompt(s) and there is no terminal "
                         "to answer them: use --yes for unattended runs, or --live to answer "
                         "them from the live view (nothing was opened)")
    if not args.worker and (args.supervisor == "on" or args.supervisor == "auto" and
                            not args.backend.strip().lower().startswith("sim")):
        return _supervised(args, proto)
    if proto.resolved is not None and not args.worker:
        for line in proto.resolved.lines():
            say(line, sys.stderr)
    from datetime import UTC, datetime

    from rig.files.channels import overdue_warnings

    overdue = overdue_warnings(proto.rig.channels, datetime.now(UTC).date())
    if overdue and getattr(args, "strict", False):
        raise UsageError("; ".join(w.removeprefix("WARNING: ") for w in overdue)
                         + ": refused with --strict (calibrate it, or run without --strict)")
    if not args.worker:
        for line in overdue:
            say(line, sys.stderr)
    prompter = AutoConfirm() if args.yes else ConsolePrompter() if terminal or not args.live \
        else None  # no terminal: the live view alone answers
    display = LiveDisplay(every_s=max(10.0, pl.duration_s / 10)) if not args.quiet else None
    live = _live_view(args.live) if args.live else None
    if live is not None:  # its prompts are answered from the live view too
        prompter = live.prompter(prompter)
    res, path = run_protocol(pl, backend_spec=args.backend, out=args.out, prompter=prompter,
                             display=display, vibrometer=not args.no_vibrometer, live=live,
                             plugins=args.plugins, operator=args.operator, sample=args.sample)
    say(f"{res.outcome}: {res.reason}", sys.stderr)
    say(f"log: {path}", sys.stdout)
    if getattr(args, "report", False):
        from rig.offline.report import report_log

        say(f"report: {report_log(path)}", sys.stdout)
    say(next_steps(res.outcome, path), sys.stderr)
    return EXIT_CODES.get(res.outcome, 3)


def _live_view(address: str):
    """The live view's server, started before anything runs, with a warning off loopback."""
    from rig.session.say import say
    from rig.subscribers.live_view import LiveView, parse_address

    try:
        host, port = parse_address(address)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if host not in ("127.0.0.1", "localhost", "::1"):
        say(f"warning: the live view listens on {host}, not only on this computer: anyone who "
            "can reach it can watch the run and abort it", sys.stderr)
    try:
        live = LiveView(host, port).start()
    except Exception as exc:  # noqa: BLE001 - the SDK raises its own errors for a busy port
        raise UsageError(f"--live {address}: cannot listen there ({exc})") from None
    say(f"live view: {live.address} (Foxglove: Open connection > Foxglove WebSocket); to "
        f"command it too (abort, confirm or decline a prompt, hold, resume, level_up, "
        f"level_down): {live.command_address}", sys.stderr)
    return live


def next_steps(outcome: str, log) -> str:
    """What to do with the log now."""
    plots = f"rig analyze {log} --plot plots/"
    if outcome == "completed":
        return f"next: {plots}"
    return f"next: rig info {log} --events (what happened), then {plots}"


def _supervised(args, proto) -> int:
    """Run the worker under the supervisor (``rig.session.supervisor``); say what it saw."""
    from rig.session.say import say
    from rig.session.supervisor import supervise

    # the worker is this very command with --worker: no option of rig run can be lost
    argv = [sys.executable, "-m", "rig.cli", *args.argv, "--worker"]
    request = proto.rig.backend_request(proto.motor())

    def zero() -> bool | None:
        from drivers.registry import BackendRegistry

        return BackendRegistry.from_entry_points().emergency_zero(args.backend, request)

    v = supervise(argv, zero)
    if v.died:
        what = v.signal or f"exit status {v.worker_exit}"
        done = (f"the output was set to 0 V {v.zeroed_after_s * 1e3:.1f} ms later"
                if v.output_zeroed else "no output to zero (its output ended with the worker)"
                if v.output_zeroed is None else "0 V could NOT be written: check the output")
        say(f"error: the run's worker died ({what}); {done}", sys.stderr)
        if v.log:
            say(f"log: {v.log}", sys.stdout)
            say(f"next: rig recover {v.log} (a complete copy of what reached the disk), then "
                f"rig info and rig analyze on the copy", sys.stderr)
    return v.exit_code
