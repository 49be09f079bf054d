"""Building runs for the tests: a protocol from text, the simulated backend, a log in tmp."""

from __future__ import annotations

import textwrap
from dataclasses import replace
from pathlib import Path

from analysis.recording import read
from drivers.base import BackendRegistry
from rig.plan import plan
from rig.protocol import load_protocol
from rig.recorder import Recorder
from rig.runner import AutoConfirm, Runner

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
             handle_signals=False, keep_backend=False):
    path = tmp_path / "protocol.yaml"
    path.write_text(text)
    proto = load_protocol(path)
    pl = plan(proto, predict=False)
    request = proto.rig.backend_request(proto.motor())
    if sim is not None:
        request = replace(request, extras={**request.extras,
                                           "sim": sim(request.extras["sim"])})
    backend = BackendRegistry.from_entry_points().open(spec, request)
    log = tmp_path / "run.mcap"
    runner = Runner(pl, backend, Recorder(log), prompter=prompter or AutoConfirm(),
                    progress=progress, handle_signals=handle_signals, backend_spec=spec)
    return runner, backend, log


def run(tmp_path, text, **kw):
    runner, backend, log = make_run(tmp_path, text, **kw)
    result = runner.run()
    return result, backend, read(log), runner
