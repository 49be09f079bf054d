"""``rig recover``: turn a crashed log into a complete, indexed copy."""

from __future__ import annotations

from rig.errors import UsageError


def main(args) -> int:
    from pathlib import Path

    from rig.offline.recover import recover

    src = Path(args.log)
    dst = Path(args.out) if args.out else src.with_name(src.stem + "-recovered.mcap")
    if dst.exists():
        raise UsageError(f"{dst} exists: choose another --out")
    summary = recover(src, dst)
    state = "was crashed; recovered" if summary["recovered"] else "was complete; copied"
    print(f"{src} {state}: {summary['messages']} messages into {dst}")
    if summary["problem"]:
        print(f"the copy stopped at damage: {summary['problem']}")
    return 0
