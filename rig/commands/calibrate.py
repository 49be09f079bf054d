"""``rig calibrate WORKFLOW``: run one commissioning workflow (:mod:`rig.workflows.calibration`) and
write the rig file's next revision."""

from __future__ import annotations

import sys

from rig.errors import UsageError


def options(args):
    from rig.files.units import parse_quantity
    from rig.workflows.calibration import Options

    try:
        o = Options(preload_ratio=args.preload_ratio)
        if args.spring:
            o.spring_stiffness = parse_quantity(args.spring, "stiffness").value
        if args.level:
            o.level = parse_quantity(args.level, "acceleration").value
        level, _, freq = args.reference.partition("@")
        o.reference_level = parse_quantity(level, "acceleration").value
        o.reference_frequency = parse_quantity(freq or "159.2 Hz", "frequency").value
        o.tolerance = float(args.tolerance.rstrip("% ")) / (100 if "%" in args.tolerance else 1)
        lo, _, hi = args.range.partition(":")
        o.f_low = parse_quantity(lo, "frequency").value
        o.f_high = parse_quantity(hi, "frequency").value
    except ValueError as exc:
        raise UsageError(f"rig calibrate: {exc}") from None
    if not (o.reference_level > 0 and o.reference_frequency > 0):
        raise UsageError(f"rig calibrate: --reference {args.reference!r}: the calibrator's "
                         "level and frequency must be above 0 (e.g. '1 g@159.2 Hz')")
    if not (0 < o.tolerance < 1 and 0 < o.f_low < o.f_high and o.preload_ratio >= 0):
        raise UsageError("rig calibrate: --tolerance in (0, 100%), --range LOW:HIGH rising, "
                         "--preload-ratio >= 0")
    return o


def main(args) -> int:
    from rig.files.config import builtin_rig_path
    from rig.run.prompts import AutoConfirm
    from rig.session.say import say
    from rig.subscribers.console import ConsolePrompter
    from rig.workflows.calibration import WORKFLOWS, calibrate

    opts = options(args)
    if args.plot:
        from rig.commands.common import output_folder

        output_folder(args.plot, "--plot")
    wf = WORKFLOWS[args.workflow]
    rig_path = args.rig or str(builtin_rig_path())
    rig_out = args.rig_out
    if args.rig is None and rig_out is None:  # never into the installed package's folder
        from pathlib import Path

        from rig.files.config import load_rig
        from rig.files.revision import revision_path

        rig_out = str(revision_path(Path.cwd() / Path(rig_path).name,
                                    load_rig(rig_path)[0].revision + 1))
    if not args.yes and not sys.stdin.isatty():
        raise UsageError("a calibration asks the operator to set things up: use --yes for "
                         "unattended runs (the simulated rig sets itself up)")
    prompter = AutoConfirm() if args.yes else ConsolePrompter()
    say(f"calibrate {wf.name}: {wf.title}", sys.stderr)
    cal, log, new = calibrate(wf, rig_path, opts=opts, backend=args.backend, out=args.out,
                              prompter=prompter, write=not args.dry_run, rig_out=rig_out)
    print(f"# {wf.name}: {cal.summary}")
    for row in cal.rows:
        print("  " + ", ".join(f"{k} {v:.5g}" if isinstance(v, float) else f"{k} {v}"
                               for k, v in row.items()))
    for what, ok, detail in cal.checks:
        print(f"  check {'ok  ' if ok else 'FAIL'} {what}: {detail}")
    if args.plot:
        from rig.workflows.calibration.figures import figure

        fig = figure(cal)
        if fig is not None:
            from pathlib import Path

            from analysis.plots import save

            say(f"plot: {save(fig, Path(args.plot) / f'calibrate-{wf.name}.png')}", sys.stderr)
    say(f"log: {log}", sys.stdout)
    if new is not None:
        say(f"rig file: {new} (revision written; {rig_path} is unchanged)", sys.stdout)
        for key, change in cal.changes.items():
            shown = "(table)" if isinstance(change, dict | list) else change
            say(f"  {'.'.join(key)} = {shown}", sys.stdout)
        if args.accept:
            from rig.files.current import accept

            ptr = accept(new, by=args.operator)
            say(f"accepted: the next runs use {new} ({ptr})", sys.stdout)
        else:
            say(f"not current yet: runs keep their revision until it is accepted "
                f"(rig accept {new})", sys.stdout)
        return 0
    if not cal.ok:
        say("a check failed: no rig file was written", sys.stderr)
        return 4
    say("--dry-run: no rig file was written", sys.stderr)
    return 0
