"""The compiled kernels a run uses at every block are ready before its output starts. On the
real rig a first block that waited for numba (about 0.1 s to load a kernel from its cache,
seconds to compile it) would let the output's queue run dry. Run in a fresh interpreter: in
the suite's own process other tests have loaded the kernels already."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

SCRIPT = """
import json, os, sys, tempfile
from analysis import filters, wire
from drivers import drive_check
from drivers.registry import BackendRegistry
from rig.control import safety
from rig.subscribers import plot_signals
from rig.planning.plan import plan
from rig.files.protocol import load_protocol
from rig.subscribers.recorder import Recorder
from rig.session.assemble import engine_for

kernels = {"log": wire._raw_message, "signals": plot_signals._block_samples,
           "low-pass": filters._sosfilt_rows, "safety": safety._peaks}
proto = load_protocol()
backend = BackendRegistry.from_entry_points().open("sim", proto.rig.backend_request(
    proto.motor()))
at_start = {}
start = backend.start

def started(first_block):
    at_start.update({k: len(f.signatures) for k, f in kernels.items()})
    start(first_block)  # checks the first block before its output starts
    at_start["drive check"] = len(drive_check._verdict.signatures)
    runner.request_stop("the test")  # the rest of the run is not needed

backend.start = started
with tempfile.TemporaryDirectory() as folder:
    rec = Recorder(os.path.join(folder, "run.mcap"))
    runner = engine_for(plan(proto, predict=False), backend, subscribers=[rec],
                        handle_signals=False)
    before = {k: len(f.signatures) for k, f in kernels.items()}
    result = runner.run()
after = {k: len(f.signatures) for k, f in kernels.items()}
after["drive check"] = len(drive_check._verdict.signatures)
print(json.dumps({"before": before, "at_start": at_start, "after": after,
                  "outcome": result.outcome}))
"""


@pytest.mark.slow
def test_the_compiled_kernels_are_loaded_before_the_output_starts():
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True,
                         timeout=120, check=True)
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["outcome"] == "interrupted"
    assert got["at_start"] == {"log": 1, "signals": 1, "low-pass": 1, "safety": 1,
                               "drive check": 1}, got
    assert got["after"] == got["at_start"]  # the blocks' own types: nothing compiled again
