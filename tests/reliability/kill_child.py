"""Run a protocol and SIGKILL this process when the rig time reaches argv[3] seconds.

Used by test_crash.py: the kill point is on the simulator's virtual clock, not wall time.
"""

import os
import signal
import sys
from pathlib import Path

from drivers.registry import BackendRegistry
from rig.files.protocol import load_protocol
from rig.planning.plan import plan
from rig.session.assemble import engine_for
from rig.subscribers.console import ProgressTracker
from rig.subscribers.recorder import Recorder


def main():
    protocol, log, kill_at = sys.argv[1], sys.argv[2], float(sys.argv[3])
    proto = load_protocol(protocol)
    pl = plan(proto, predict=False)
    backend = BackendRegistry.from_entry_points().open("sim",
                                                       proto.rig.backend_request(proto.motor()))

    def progress(p):
        if p.elapsed_s >= kill_at:
            Path(log + ".killed_at").write_text(repr(p.elapsed_s))
            os.kill(os.getpid(), signal.SIGKILL)

    engine_for(pl, backend, subscribers=[Recorder(log), ProgressTracker(progress, every_s=0.05)],
               handle_signals=False).run()


if __name__ == "__main__":
    main()
