"""Ending the ``rig`` process without the interpreter's teardown.

When a verb has returned, its files are closed and its hardware is at 0 V: what is left is
Python's finalisation, which frees every module and object one by one. With numpy, numba and
scipy loaded that is 0.1-0.5 s after the last line is printed (a third of the imports' own
time), a wait a person sees on every command. :func:`quick_exit` runs what the process has
registered to run at exit (:mod:`atexit`: logging's flush, a Dask cluster's close, temporary
directories' clean-up), flushes stdout and stderr, and ends the process with ``os._exit``.

It falls back to the interpreter's own exit (``sys.exit``) where skipping the teardown could
lose something: another non-daemon thread still running (the interpreter would wait for it),
an exit status that is not a number (``sys.exit`` prints it), a profiler or debugger
attached (``python -m cProfile`` writes its figures after the program returns), or a Python
without the ``atexit`` runner this relies on. It is used by the console script and
``python -m rig.cli`` only; :func:`rig.cli.main`, which tests call in their own process,
returns as before.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import sys
import threading
from typing import NoReturn


def quick_exit(code: int | str | None) -> NoReturn:
    """End the process with ``code`` (None: 0), skipping the interpreter's teardown where that
    is safe, else as ``sys.exit(code)``."""
    run_exit_functions = getattr(atexit, "_run_exitfuncs", None)
    if (not (code is None or isinstance(code, int)) or run_exit_functions is None
            or _other_threads_running() or sys.getprofile() or sys.gettrace()):
        sys.exit(code)
    run_exit_functions()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):  # closed, or a pipe with no reader
            stream.flush()
    os._exit(code or 0)


def _other_threads_running() -> bool:
    main = threading.main_thread()
    return any(t is not main and t.is_alive() and not t.daemon for t in threading.enumerate())
