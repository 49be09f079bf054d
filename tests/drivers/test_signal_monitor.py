"""The vibrometer's signal level polled during a hardware run: through pyvisa-sim's model of
the controller, and into the DAQ backend's flags, where the safety monitor sees the same
sensor fault the simulator raises."""

from __future__ import annotations

import threading
import warnings
from pathlib import Path

import numpy as np
import pytest

from drivers.base import FLAG_FAULT, Role
from drivers.polytec import Ofv3001
from drivers.signal_monitor import LINK_SHARE, SignalMonitor
from rig.control.safety import ABORT, SafetyLimits, SafetyMonitor

SIM = Path(__file__).parent / "data" / "ofv3001.yaml"


@pytest.fixture
def device():
    pyvisa = pytest.importorskip("pyvisa")
    rm = pyvisa.ResourceManager(f"{SIM}@sim")
    dev = Ofv3001.open("ASRL1::INSTR", resource_manager=rm)
    dev.res.write("LEVSET12")  # pyvisa-sim keeps a device's state for the whole process
    yield dev
    dev.res.write("LEVSET12")
    dev.close()


def test_a_lost_signal_is_seen_after_two_low_polls(device):
    mon = SignalMonitor(device.signal_level, min_level=1, hold=2)
    assert not mon.poll() and mon.level == 12
    device.res.write("LEVSET0")  # the beam off the tape
    assert not mon.poll()  # one low reading is not yet a loss
    assert mon.poll() and mon.level == 0
    assert "lost" in mon.describe()
    device.res.write("LEVSET9")
    assert not mon.poll()


def test_a_failing_query_counts_as_lost():
    def dead():
        raise TimeoutError("no answer")

    mon = SignalMonitor(dead, hold=2)
    mon.poll()
    assert mon.poll() and "TimeoutError" in mon.error


def test_polls_leave_the_link_nine_tenths_free():
    t = [0.0]

    def slow():
        t[0] += 0.08  # each query takes 80 ms of the link
        return 5

    mon = SignalMonitor(slow, interval_s=0.1, clock=lambda: t[0])
    mon.poll()
    assert mon.interval_s == pytest.approx(LINK_SHARE * 0.08)


def test_the_thread_polls_until_stopped():
    seen = threading.Event()
    count = [0]

    def query():
        count[0] += 1
        if count[0] >= 3:
            seen.set()
        return 7

    mon = SignalMonitor(query, interval_s=0.001).start()
    try:
        assert seen.wait(5.0)  # bounded
    finally:
        mon.stop()
    assert mon.polls >= 3 and not mon.lost


def test_a_lost_signal_flags_the_vibrometer_channels_and_aborts(device):
    from tests.drivers.test_daq import backend

    b, _, _ = backend()
    mon = SignalMonitor(device.signal_level, hold=1)
    b.attach_monitor(mon)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        b.start(np.zeros(256))
    rows = [i for i, c in enumerate(b.request.channels)
            if c.role in (Role.BEAM_VELOCITY, Role.BEAM_DISPLACEMENT)]
    mon.poll()
    b.write(np.zeros(256))
    blk = b.read(256)
    assert not any(blk.fault(i) for i in range(len(b.request.channels)))
    device.res.write("LEVSET0")
    mon.poll()
    b.write(np.zeros(256))
    blk = b.read(256)
    assert all(blk.flags[i] & FLAG_FAULT for i in rows)
    assert not blk.fault(b.info.row(Role.BASE_ACCELERATION))
    safety = SafetyMonitor(SafetyLimits(100.0, 2.0, 10.0), b.info.channels, 4096.0)
    d = safety.check_block(blk)
    assert d.level == ABORT and d.code == "fault"
    # the same words as the simulator's lost signal (tests/reliability/test_fault_matrix.py)
    assert d.reason == "sensor fault: vibrometer velocity (open cable or lost signal)"
    b.stop()
