"""Signals that end a run: each only asks the engine to stop; the engine ramps down itself.

Every signal whose default action ends the process and that can be caught is turned into an
interruption: SIGINT (Ctrl-C), SIGTERM (kill, a service manager), SIGHUP (the terminal or the
SSH session dropped), SIGQUIT (Ctrl-\\), SIGUSR1 and SIGUSR2; on Windows SIGINT and SIGBREAK
(Ctrl-Break; closing the console window also arrives as SIGBREAK, with a few seconds' grace
before Windows ends the process). SIGKILL, SIGSTOP, a segfault or running out of memory cannot
be caught by any process: for those a hardware run has its supervisor (``rig.session.supervisor``),
which puts 0 V on the output when the worker dies.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator

#: The signals a run turns into an interruption (a ramp-down, outcome ``interrupted``).
STOP_SIGNALS = tuple(getattr(signal, name) for name in (
    "SIGINT", "SIGTERM", "SIGHUP", "SIGQUIT", "SIGUSR1", "SIGUSR2", "SIGBREAK")
    if hasattr(signal, name))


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
