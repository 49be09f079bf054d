"""Building runs for the tests: a protocol from text, the simulated backend, a log in tmp."""

from __future__ import annotations

import textwrap
from dataclasses import replace
from pathlib import Path

from analysis.recording import read
from drivers.registry import BackendRegistry
from rig.files.protocol import load_protocol
from rig.planning.plan import plan
from rig.run.prompts import AutoConfirm
from rig.session.assemble import engine_for
from rig.subscribers.console import ProgressTracker
from rig.subscribers.recorder import Recorder

RIG = Path(__file__).resolve().parents[2] / "protocols" / "rigs" / "harne-wang-2015.yaml"


def protocol_text(steps: str, *, spring="42.1 kN/m", preload="0.95", limits=None,
                  control="") -> str:
    lim = limits or {"base_acceleration": "2 g", "drive": "2 V",
                     "response_velocity": "2500 mm/s"}
    lim_text = "\n".join(f"  {k}: {v}" for k, v in lim.items())
    ctl = f"control:\n{textwrap.indent(textwrap.dedent(control), '  ')}" if control else ""
    return (f"spec: 1\nname: test\nrig: {RIG}\nspecimen:\n  spring_stiffness: {spring}\n"
            f"  preload_ratio: {preload}\nlimits:\n{lim_text}\n{ctl}\nsteps:\n"
            + textwrap.indent(textwrap.dedent(steps), "  "))


def make_run(tmp_path, text, *, spec="sim", sim=None, prompter=None, progress=None,
             progress_every_s=0.5, handle_signals=False, subscribers=(), steps=None,
             wrap=None):
    path = tmp_path / "protocol.yaml"
    path.write_text(text)
    proto = load_protocol(path, steps=steps)
    pl = plan(proto, predict=False)
    request = proto.rig.backend_request(proto.motor())
    if sim is not None:
        request = replace(request, extras={**request.extras,
                                           "sim": sim(request.extras["sim"])})
    backend = BackendRegistry.from_entry_points().open(spec, request)
    if wrap is not None:  # a test's own backend around the simulated one
        backend = wrap(backend)
    log = tmp_path / "run.mcap"
    subs = [Recorder(log), *subscribers]
    if progress is not None:
        subs.append(ProgressTracker(progress, every_s=progress_every_s))
    runner = engine_for(pl, backend, subscribers=subs, prompter=prompter or AutoConfirm(),
                        handle_signals=handle_signals, backend_spec=spec, idle=lambda: None)
    return runner, backend, log


def run(tmp_path, text, **kw):
    runner, backend, log = make_run(tmp_path, text, **kw)
    result = runner.run()
    return result, backend, read(log), runner


def crash(runner, log, blocks: int) -> None:
    """Run ``blocks`` blocks by hand, then leave the log as a crash would: the recorder
    abandoned and the file's last 100 bytes cut off, as a kill mid-write does."""
    import numpy as np

    runner._start()
    for _ in range(blocks):
        runner._pump(np.zeros(runner.n))
    recorder_of(runner).abandon()
    with open(log, "r+b") as fh:
        fh.truncate(log.stat().st_size - 100)


def recorder_of(engine) -> Recorder:
    return next(s for s in engine.stream.subscribers if isinstance(s, Recorder))


class WrappedBackend:
    """A test's backend around another one: every call passes through; override what the test
    changes."""

    def __init__(self, inner):
        self._b = inner
        self.info, self.request = inner.info, inner.request

    def start(self, first):
        self._b.start(first)

    def write(self, drive):
        self._b.write(drive)

    def read(self, n, timeout=10.0):
        return self._b.read(n, timeout)

    def stop(self):
        self._b.stop()

    @property
    def drive_queued(self):
        return self._b.drive_queued

    @property
    def output_voltage(self):
        return self._b.output_voltage


def cli(*argv) -> tuple[int, str]:
    """``rig ARGV`` in this process: (exit status, what it printed on stdout and stderr)."""
    import contextlib
    import io

    from rig.cli import main

    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
        code = main(list(argv))
    return code, out.getvalue()
