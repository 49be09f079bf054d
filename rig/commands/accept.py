"""``rig accept REVISION``: make a rig file's revision current, after showing what it changes.

The revision's own history entry (written by ``rig calibrate``: the date, the workflow, each
changed key as ``old -> new``, the result and its log) is shown first; a person confirms (or
``--yes``). From then on every protocol that names the rig file by its base name runs on this
revision (:mod:`rig.files.current`).
"""

from __future__ import annotations

import sys
from pathlib import Path

from rig.errors import UsageError


def main(args) -> int:
    from rig.files.config import load_rig
    from rig.files.current import accept, resolve
    from rig.session.say import say

    path = Path(args.revision)
    if not path.is_file():
        raise UsageError(f"{path}: no such rig file")
    rig, _ = load_rig(path)
    before = resolve(path.with_name(path.name))
    print(f"{path}: revision {rig.revision} of {rig.name} (the current one is "
          f"{before.current})")
    for h in rig.history:
        if h.revision == rig.revision:
            print(f"  {h.date}  {h.workflow}: {h.result}" + (f"  (log {h.log})" if h.log else ""))
            for key, change in h.changed.items():
                print(f"    {key}: {change}")
    if not args.yes:
        if not sys.stdin.isatty():
            raise UsageError("accepting a revision asks for a confirmation: use --yes")
        if input("make it current? [y/N] ").strip().lower() not in ("y", "yes"):
            say("not accepted", sys.stderr)
            return 4
    ptr = accept(path, by=args.operator)
    say(f"accepted: runs use revision {rig.revision} ({ptr})", sys.stdout)
    return 0
