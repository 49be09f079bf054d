"""Signals that end a run: each only asks the engine to stop; the engine ramps down itself.

The set is taken from the platform, not from a list: every signal the process can receive
(:func:`signal.valid_signals`) whose default action ends it and that a handler can catch. On
Linux that is SIGINT (Ctrl-C), SIGTERM (kill, a service manager), SIGHUP (the terminal or the
SSH session dropped), SIGQUIT (Ctrl-\\), SIGUSR1, SIGUSR2, SIGALRM, SIGVTALRM, SIGPROF, SIGXCPU
(a soft CPU-time limit), SIGPWR, SIGSTKFLT, SIGIO/SIGPOLL, SIGSYS and every real-time signal
SIGRTMIN-SIGRTMAX; on Windows SIGINT and SIGBREAK (Ctrl-Break; closing the console window also
arrives as SIGBREAK, with a few seconds' grace before Windows ends the process).

Left out, each for its reason (:data:`NOT_STOPS`): SIGKILL and SIGSTOP cannot be caught by any
process; SIGCHLD, SIGCONT, SIGURG and SIGWINCH do not end a process, and SIGTSTP, SIGTTIN and
SIGTTOU only pause it; SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGTRAP and SIGABRT report a fault in
the process itself, where Python code can no longer run safely (``faulthandler`` prints their
trace); and a signal the process already ignores when the run starts (Python ignores SIGPIPE and
SIGXFSZ, so that a closed pipe or a full file is an error where it happens) is left ignored. For
what cannot be caught, a hardware run has its supervisor (``rig.session.supervisor``), which
puts 0 V on the output when the worker dies.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator

#: Signals that are not a request to stop, by name (those this platform has are skipped).
NOT_STOPS = frozenset({
    "SIGKILL", "SIGSTOP",  # cannot be caught
    "SIGCHLD", "SIGCLD", "SIGCONT", "SIGURG", "SIGWINCH",  # default action: ignore or go on
    "SIGTSTP", "SIGTTIN", "SIGTTOU",  # default action: pause
    "SIGSEGV", "SIGBUS", "SIGFPE", "SIGILL", "SIGTRAP", "SIGABRT", "SIGIOT", "SIGEMT",  # faults
})


def stop_signals() -> tuple[signal.Signals, ...]:
    """The signals a run turns into an interruption (a ramp-down, outcome ``interrupted``):
    every valid signal of this platform but :data:`NOT_STOPS` and those ignored now."""
    found = []
    for number in sorted(signal.valid_signals()):
        try:
            sig = signal.Signals(number)
        except ValueError:  # a real-time signal has no name of its own in Python
            sig = number
        name = sig.name if isinstance(sig, signal.Signals) else ""
        if name in NOT_STOPS:
            continue
        try:
            if signal.getsignal(number) is signal.SIG_IGN:
                continue
        except (OSError, ValueError):
            continue
        found.append(sig)
    return tuple(found)


def signal_name(number: int) -> str:
    """``SIGTERM``, or ``SIGRTMIN+3`` for a real-time signal."""
    try:
        return signal.Signals(number).name
    except ValueError:
        rtmin = getattr(signal, "SIGRTMIN", None)
        return f"SIGRTMIN+{number - rtmin}" if rtmin is not None else f"signal {number}"


@contextlib.contextmanager
def stop_on_signals(stop: Callable[[str], None], *, enabled: bool = True) -> Iterator[None]:
    """While inside, each of :func:`stop_signals` calls ``stop(signal name)`` instead of its
    default action. Handlers can only be installed from the main thread; elsewhere (and with
    ``enabled`` False) this does nothing."""
    if not enabled or threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, _frame):
        stop(signal_name(signum))

    old = {}
    try:
        for sig in stop_signals():
            try:
                old[sig] = signal.signal(sig, handler)
            except (OSError, ValueError, RuntimeError):  # one the platform will not hand over
                continue
        yield
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)
