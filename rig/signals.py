"""Signals that end a run: each only asks the engine to stop; the engine ramps down itself."""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator

#: The signals a run turns into an interruption (a ramp-down, outcome ``interrupted``).
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def stop_on_signals(stop: Callable[[str], None], *, enabled: bool = True) -> Iterator[None]:
    """While inside, each of :data:`STOP_SIGNALS` calls ``stop(signal name)`` instead of its
    default action. Handlers can only be installed from the main thread; elsewhere (and with
    ``enabled`` False) this does nothing."""
    if not enabled or threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, _frame):
        stop(signal.Signals(signum).name)

    old = {sig: signal.signal(sig, handler) for sig in STOP_SIGNALS}
    try:
        yield
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)
