"""The OFV-3001 S driver through pyvisa-sim (tests/drivers/data/ofv3001.yaml) and through
command/response transcripts that fail on any unmatched or unconsumed exchange."""

from pathlib import Path

import pytest

from drivers.polytec import Ofv3001, PolytecError, SettingNotTaken, configure_serial

SIM = Path(__file__).parent / "data" / "ofv3001.yaml"


@pytest.fixture
def sim():
    pyvisa = pytest.importorskip("pyvisa")
    rm = pyvisa.ResourceManager(f"{SIM}@sim")
    res = rm.open_resource("ASRL1::INSTR", timeout=200)
    configure_serial(res)
    yield res
    res.close()


def test_serial_settings(sim):
    assert sim.baud_rate == 9600 and sim.data_bits == 8
    assert sim.read_termination == "\n" and sim.write_termination == "\n"


def test_ranges_are_set_and_read_back(sim):
    dev = Ofv3001(sim, sleep=lambda s: None)
    assert dev.velocity_range() == 125.0  # the model's power-on range 3
    r = dev.configure(1000, 5120)
    assert (r.velocity_mm_s_per_v, r.displacement_um_per_v) == (1000, 5120)
    assert r.velocity_scale == pytest.approx(1.0) and r.displacement_scale == pytest.approx(
        5.12e-3)
    assert r.velocity_full_scale == pytest.approx(10.0)  # +-10 V x 1000 mm/s/V
    assert "1000 mm/s/V" in dev.identify()
    assert dev.overrange() is False and dev.signal_level() == 12


def test_a_setting_that_does_not_take_fails_loudly(sim):
    # the driver believes an OVD-02 is fitted (ranges 6..9); the controller has an OVD-01 and
    # ignores VELO7 without a word: only the read-back shows it
    Ofv3001(sim, sleep=lambda s: None).set_velocity_range(125)  # range 3, known state
    dev = Ofv3001(sim, decoder="OVD-02", sleep=lambda s: None)
    with pytest.raises(SettingNotTaken, match="VELO7 did not take: the controller reads back 3"):
        dev.set_velocity_range(25)


def test_the_decoder_settles_after_a_range_change(sim):
    waits = []
    Ofv3001(sim, sleep=waits.append).set_displacement_range(320)
    assert waits == [2.0]


class Transcript:
    """A fake resource that replays an exact list of exchanges.

    Each exchange is ("w", message) for a write or ("q", message, answer) for a query; anything
    else, or an exchange left over, fails the test.
    """

    def __init__(self, exchanges):
        self.exchanges = list(exchanges)

    def _next(self, kind, message):
        assert self.exchanges, f"unexpected {kind} {message!r}: the transcript is spent"
        ex = self.exchanges.pop(0)
        assert ex[0] == kind and ex[1] == message, f"expected {ex}, got {kind} {message!r}"
        return ex

    def write(self, message):
        self._next("w", message)

    def query(self, message):
        return self._next("q", message)[2] + "\n"

    def done(self):
        assert not self.exchanges, f"exchanges not consumed: {self.exchanges}"


@pytest.mark.parametrize(
    ("call", "exchanges", "result"),
    [
        (lambda d: d.set_velocity_range(125), [("w", "VELO3"), ("q", "VELO?", "3")], None),
        (lambda d: d.set_displacement_range(80), [("w", "AMPL4"), ("q", "AMPL?", "4")], None),
        (lambda d: d.velocity_range(), [("q", "VELO?", "5")], 1.0),
        (lambda d: d.overrange(), [("q", "OVR", "1")], True),
        (lambda d: d.signal_level(), [("q", "LEV", " 7 ")], 7),
        (lambda d: d.reset_displacement(), [("w", "RES")], None),
        (lambda d: d.remote(), [("w", "REN")], None),
        (lambda d: d.local(), [("w", "GTL")], None),
        (lambda d: d.lockout(), [("w", "LLO")], None),
        (lambda d: d.echo(False), [("w", "ECHOOFF")], None),
        (lambda d: d.set_tracking_filter(1), [("w", "TRACK1"), ("q", "TRACK?", "1")], None),
    ],
)
def test_transcripts(call, exchanges, result):
    t = Transcript(exchanges)
    assert call(Ofv3001(t, sleep=lambda s: None)) == result
    t.done()


def test_transcript_of_a_setting_that_does_not_take():
    t = Transcript([("w", "AMPL7"), ("q", "AMPL?", "5")])
    with pytest.raises(SettingNotTaken, match="AMPL7 did not take"):
        Ofv3001(t, sleep=lambda s: None).set_displacement_range(5120)
    t.done()


def test_a_garbled_answer_is_an_error():
    t = Transcript([("q", "VELO?", "E?")])
    with pytest.raises(PolytecError, match="not a number"):
        Ofv3001(t).velocity_range()
    t.done()


@pytest.mark.parametrize("bad", [(lambda d: d.set_velocity_range(200)),
                                 (lambda d: d.set_displacement_range(100)),
                                 (lambda d: Ofv3001(Transcript([]), decoder="OVD-03"))])
def test_out_of_range_settings_send_nothing(bad):
    t = Transcript([])  # an empty transcript: any byte sent fails the test
    with pytest.raises(ValueError):
        bad(Ofv3001(t))
    t.done()


def test_auto_range_goes_up_on_overrange_and_down_when_the_signal_is_small():
    # starts at 125 mm/s/V with a 2 m/s peak: too big, up to 1000; then the signal drops
    # to 0.05 m/s: down to 25 mm/s/V (0.25 m/s full scale holds 0.05 m/s with margin 1.5)
    t = Transcript([
        ("q", "VELO?", "3"),
        ("q", "OVR", "1"), ("w", "VELO4"), ("q", "VELO?", "4"),
        ("q", "OVR", "0"),
    ])
    peaks = iter([2.0, 2.0])
    dev = Ofv3001(t, sleep=lambda s: None)
    assert dev.auto_range(lambda: next(peaks)) == 1000
    t.done()
    t2 = Transcript([
        ("q", "VELO?", "4"),
        ("q", "OVR", "0"), ("w", "VELO3"), ("q", "VELO?", "3"),
        ("q", "OVR", "0"), ("w", "VELO2"), ("q", "VELO?", "2"),
        ("q", "OVR", "0"),
    ])
    peaks = iter([0.05, 0.05, 0.05])
    assert Ofv3001(t2, sleep=lambda s: None).auto_range(lambda: next(peaks)) == 25
    t2.done()


def test_prepare_vibrometer_sets_the_rig_files_ranges_and_reports_them():
    pyvisa = pytest.importorskip("pyvisa")
    from rig.files.config import load_rig
    from rig.session.hardware import prepare_vibrometer

    rig, _ = load_rig()
    rig = rig.model_copy(update={"vibrometer": replace_resource(rig.vibrometer)})
    rm = pyvisa.ResourceManager(f"{SIM}@sim")
    meta = prepare_vibrometer(rig, resource_manager=rm, sleep=lambda s: None)
    assert meta["velocity_range_mm_s_per_v"] == "1000.0"
    assert meta["displacement_range_um_per_v"] == "5120.0"
    assert "OFV-3001" in meta["identity"]
    assert not rm.list_opened_resources()  # the serial port is released after the set-up


def test_open_sets_a_timeout_discards_the_echo_and_closes_on_failure():
    from drivers.polytec import TIMEOUT_MS

    class Port:
        def __init__(self, fail):
            self.fail, self.closed, self.flushed, self.timeout = fail, False, None, None

        def write(self, text):
            if self.fail:
                raise OSError("the port went away")

        def flush(self, mask):
            self.flushed = mask

        def close(self):
            self.closed = True

    class RM:
        def __init__(self, port):
            self.port = port

        def open_resource(self, name):
            return self.port

    good = Port(fail=False)
    dev = Ofv3001.open("ASRL1::INSTR", resource_manager=RM(good))
    assert good.timeout == TIMEOUT_MS and good.flushed == 1  # discard the read buffer
    dev.close()
    assert good.closed
    bad = Port(fail=True)
    with pytest.raises(OSError):
        Ofv3001.open("ASRL1::INSTR", resource_manager=RM(bad))
    assert bad.closed


def replace_resource(vib):
    return vib.model_copy(update={"resource": "ASRL1::INSTR"})


def test_discovery_says_plainly_what_is_missing():
    from drivers.discovery import daq_devices, visa_resources
    from tests.drivers.fake_daqmx import FakeDevice

    class NoDriver:
        def __init__(self):
            dev = FakeDevice(driver_present=False)
            ns = dev.namespace()
            self.errors = ns.errors

            class System:
                @staticmethod
                def local():
                    raise ns.errors.DaqNotFoundError("no NI-DAQmx")

            self.system = type("S", (), {"System": System})

    devices, note = daq_devices(NoDriver())
    assert devices == [] and "NI-DAQmx driver not installed" in note
    pyvisa = pytest.importorskip("pyvisa")
    found, vnote = visa_resources(resource_manager=pyvisa.ResourceManager(f"{SIM}@sim"))
    assert found == ["ASRL1::INSTR"] and vnote == ""
