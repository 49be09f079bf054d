"""``rig layout [FILE]``: the Foxglove layout for a run log (open the log in Foxglove, then
import this layout: signals against time, the control loop, the response curve, the events)."""

from __future__ import annotations

from pathlib import Path

from rig.errors import UsageError


def main(args) -> int:
    from rig.subscribers.foxglove_layout import layout_json

    text = layout_json()
    if args.file is None:
        print(text)
        return 0
    path = Path(args.file)
    if path.exists():
        raise UsageError(f"{path} exists; give a new file name")
    path.write_text(text + "\n")
    print(f"layout written to {path}: in Foxglove, open the run's .mcap, then Layout > Import")
    return 0
