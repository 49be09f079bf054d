"""``rig serve LOG``: replay a finished run to Foxglove, with playback control, until Ctrl-C."""

from __future__ import annotations

import sys

from rig.errors import UsageError


def main(args) -> int:
    from rig.offline.replay import Replay
    from rig.session.say import say
    from rig.subscribers.live_view import parse_address

    try:
        host, port = parse_address(args.live)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    from rig.offline.replay import MAX_SPEED

    if not 0 < args.speed <= MAX_SPEED:
        raise UsageError(f"--speed must be > 0 and at most {MAX_SPEED:g}, got {args.speed}")
    if host not in ("127.0.0.1", "localhost", "::1"):
        say(f"warning: serving on {host}, not only on this computer", sys.stderr)
    from mcap.exceptions import McapError

    try:
        replay = Replay(args.log, host, port, speed=args.speed)
    except (OSError, ValueError, EOFError, McapError) as exc:
        raise UsageError(f"{args.log}: cannot replay it ({exc}); a crashed log needs "
                         f"rig recover {args.log} first") from None
    try:
        replay.start()
    except OSError as exc:  # a busy port, an address this computer does not have
        raise UsageError(f"--live {args.live or ''}: cannot listen at {host}:{port} ({exc})") \
            from None
    say(f"serving {args.log} at {replay.address} ({len(replay.times)} messages, "
        f"{(replay.end_ns - replay.start_ns) / 1e9:.1f} s; Foxglove: Open connection > "
        "Foxglove WebSocket; Ctrl-C to stop)", sys.stderr)
    try:
        replay.serve()
    except KeyboardInterrupt:
        pass
    finally:
        if not replay.close():
            say("warning: the server's threads did not end within 2 s; exiting anyway",
                sys.stderr)
    return 0
