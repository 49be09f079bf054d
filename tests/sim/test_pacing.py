"""Paced rehearsals: the simulated clock held to pace x wall-clock time, the host's lateness
judged on the real rig's time scale (tests on an injected clock: no waiting)."""

import pytest

from drivers.base import DriveUnderflowError, InputOverflowError
from rig.cli import main as rig_main
from sim.pacing import PacedClock
from tests.rig.helpers import protocol_text

RATE = 4000.0
QUEUE = 1000  # samples: 0.25 s of drive at the real rig's pace


class Clock:
    def __init__(self):
        self.t = 0.0
        self.slept = []

    def __call__(self):
        return self.t

    def sleep(self, s):
        self.slept.append(s)
        self.t += s


def paced(pace):
    clock = Clock()
    pc = PacedClock(RATE, pace, 10.0, clock, clock.sleep)
    pc.start()
    return pc, clock


def test_on_time_it_waits_for_the_hardware():
    pc, clock = paced(50)
    assert pc.check(256, 0, QUEUE, 0, 10.0) is None
    assert clock.slept == [pytest.approx(256 / (RATE * 50))]
    assert pc.slip_s == 0


def test_a_stall_the_queue_covers_at_real_time_slips_the_clock():
    pc, clock = paced(50)
    pc.check(256, 0, QUEUE, 0, 10.0)
    clock.t += 0.1  # 100 ms: 5 s of rig time at pace 50, yet less than the 0.25 s queue
    assert pc.check(512, 256, QUEUE, 256, 10.0) is None
    # the clock stood still for the stall less what the queue covers at pace 50
    assert 0.09 < pc.slip_s < 0.1


def test_a_stall_longer_than_the_queue_underflows_as_on_hardware():
    pc, clock = paced(50)
    pc.check(256, 0, QUEUE, 0, 10.0)
    clock.t += 0.5  # longer than the 0.25 s the queue holds at real time
    assert isinstance(pc.check(512, 256, QUEUE, 256, 10.0), DriveUnderflowError)


def test_at_pace_one_the_queue_is_the_margin():
    pc, clock = paced(1)
    pc.check(256, 0, QUEUE, 0, 10.0)
    clock.t += 0.2  # within the queue: nothing is late at all
    assert pc.check(512, 256, QUEUE, 256, 10.0) is None and pc.slip_s == 0
    clock.t += 1.0
    assert isinstance(pc.check(768, 512, QUEUE, 512, 10.0), DriveUnderflowError)


def test_a_reader_far_behind_overflows_the_input_buffer():
    pc, clock = paced(1)
    pc.check(256, 0, 100 * RATE, 0, 10.0)
    clock.t += 12.0  # the output had plenty queued, the reader fell 12 s behind
    assert isinstance(pc.check(512, 12 * RATE, 90 * RATE, 256, 10.0), InputOverflowError)


@pytest.mark.slow
@pytest.mark.parametrize("pace", [1, 5, 20, 50])
def test_paced_rehearsals_run_to_completion(tmp_path, pace, capsys):
    path = tmp_path / "p.yaml"
    path.write_text(protocol_text("    - dwell: {frequency: 16 Hz, excitation: 20 mN, "
                                  "settle: 0.5 s, record: 1 s}\n"))
    assert rig_main(["run", str(path), "--yes", "--out", str(tmp_path),
                     "--backend", f"sim:pace={pace}"]) == 0, capsys.readouterr().err
