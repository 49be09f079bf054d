"""A worker for the supervisor test: the NI-DAQmx backend on the fake nidaqmx layer, whose AO
terminal is a file shared with the supervisor, drives a dwell and SIGKILLs itself at argv[4]
seconds of rig time (no handler can catch that)."""

import os
import signal
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the tests package

from drivers.daq import DaqBackend  # noqa: E402
from rig.files.protocol import load_protocol
from rig.planning.plan import plan
from rig.run.records import InputBlock
from rig.session.assemble import engine_for
from rig.session.supervisor import announce
from rig.subscribers.recorder import Recorder
from tests.drivers.fake_daqmx import FakeDevice


def main():
    protocol, log, output_file, kill_at = sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4])
    proto = load_protocol(protocol)
    pl = plan(proto, predict=False)
    dev = FakeDevice(output_file=output_file)
    backend = DaqBackend("cDAQ1", proto.rig.backend_request(proto.motor()),
                         daqmx=dev.namespace())
    announce(log)

    def killer(record):
        if isinstance(record, InputBlock) and record.index > kill_at * backend.info.sample_rate_hz:
            os.kill(os.getpid(), signal.SIGKILL)

    Path(log).parent.mkdir(parents=True, exist_ok=True)
    engine_for(pl, backend, subscribers=[Recorder(log), killer], handle_signals=False).run()


if __name__ == "__main__":
    main()
