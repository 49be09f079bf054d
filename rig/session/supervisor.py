"""The supervisor of a hardware run: what puts 0 V on the output when the worker cannot.

A stopped or dead process leaves an NI analog output at its last sample. Signals that can be
caught ramp down in the worker itself (``rig.run.signals``); SIGKILL, a segfault or running out of
memory cannot be caught. So ``rig run`` on hardware is two processes: this small parent,
which does nothing but wait, and the worker (the same command with ``--worker``), which runs
the engine. When the worker ends for any reason the supervisor puts 0 V on the output at once by the
backend's emergency zero, an optional method of the backend contract (NI-DAQmx: a fresh task
on the AO channel; harmless after a clean end, essential after a crash), and when
the worker died rather than ended, records what it did in ``LOG.supervisor.json`` beside the
log, where ``rig info`` and ``rig recover`` find it. Signals sent to the supervisor are passed
on to the worker, so ``kill`` of either ramps down.

The worker tells the supervisor its log's path through a small file the supervisor names in
``RIG_SUPERVISOR_FILE`` (a file, not a pipe: the same on Windows, where NI-DAQmx rigs mostly
run, as on POSIX).
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

from rig.run.signals import signal_name, stop_signals

WORKER_ENV = "RIG_SUPERVISOR_FILE"
SIDECAR_SUFFIX = ".supervisor.json"
#: Exit codes a worker gives when it ended the run itself (see rig.commands.run).
WORKER_EXITS = (0, 2, 3, 4, 130)


@dataclass(frozen=True)
class Verdict:
    exit_code: int  # what `rig run` exits with
    worker_exit: int  # the worker's return code (negative: killed by that signal)
    died: bool  # the worker did not end the run itself
    signal: str  # the signal that killed it, if any
    log: str  # the log's path, as the worker announced it ("" if it made none)
    #: None: the worker ended cleanly and had zeroed it itself, or the backend has no output
    #: outside the worker (no emergency zero: the simulated rig)
    output_zeroed: bool | None
    zeroed_after_s: float  # from the worker's end to 0 V written


def announce(path: Path | str) -> None:
    """In a worker: tell the supervisor where the log is (no-op without a supervisor)."""
    handshake = os.environ.pop(WORKER_ENV, "")
    if not handshake:
        return
    try:
        with open(handshake, "w", encoding="utf-8") as fh:
            fh.write(f"{path}\n")
    except OSError:
        pass


def supervise(argv: list[str], zero_output: Callable[[], bool | None], *,
              clock: Callable[[], float] = time.monotonic) -> Verdict:
    """Run the worker ``argv`` and put 0 V on the output when it ends, however it ends.
    ``zero_output``: the backend's emergency zero (:meth:`drivers.base.BackendRegistry.
    emergency_zero`): whether 0 V was written, None when the backend has no output outside
    the worker."""
    fd, handshake = tempfile.mkstemp(prefix="rig-supervisor-", suffix=".txt")
    os.close(fd)
    env = {**os.environ, WORKER_ENV: handshake}
    proc = subprocess.Popen(argv, env=env)

    def forward(signum, _frame):
        # (a console's Ctrl-C reaches the worker itself; Windows sends only some signals)
        if proc.poll() is None:
            with contextlib.suppress(OSError, ValueError):
                proc.send_signal(signum)

    old = {}
    try:
        for sig in stop_signals():
            with contextlib.suppress(OSError, ValueError, RuntimeError):
                old[sig] = signal.signal(sig, forward)
        code = proc.wait()
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)
    ended = clock()
    zeroed = zero_output()  # first: nothing may delay this
    after = clock() - ended
    try:
        lines = Path(handshake).read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError:
        lines = []
    with contextlib.suppress(OSError):
        os.unlink(handshake)
    log = lines[-1] if lines else ""
    died = code < 0 or code not in WORKER_EXITS
    name = signal_name(-code) if code < 0 else ""
    verdict = Verdict(exit_code=code if not died else 3, worker_exit=code, died=died,
                      signal=name, log=log, output_zeroed=zeroed if died else None,
                      zeroed_after_s=after)
    if died and log:
        record = {**asdict(verdict), "at_unix_s": time.time(),
                  "what": (f"the worker died ({name or f'exit {code}'}); the supervisor set the "
                           f"output to 0 V {after * 1e3:.1f} ms later" if zeroed else
                           f"the worker died ({name or f'exit {code}'}); the backend has no "
                           "output outside the worker (its output died with it)"
                           if zeroed is None else
                           f"the worker died ({name or f'exit {code}'}); the supervisor could "
                           "NOT write 0 V")}
        try:
            with open(log + SIDECAR_SUFFIX, "x") as fh:
                json.dump(record, fh, indent=1)
        except OSError:
            pass
    return verdict


def sidecar(log: str | Path) -> dict | None:
    """What the supervisor recorded beside a log, if anything (untrusted: a dict or None)."""
    path = Path(str(log) + SIDECAR_SUFFIX)
    try:
        if not path.is_file() or path.stat().st_size > 64 * 1024:
            return None
        value = json.loads(path.read_text())
    except (OSError, ValueError, RecursionError):
        return None
    return value if isinstance(value, dict) else None
