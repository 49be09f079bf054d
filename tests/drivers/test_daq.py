"""The NI-DAQmx backend against a fake of the nidaqmx task layer (tests/drivers/fake_daqmx.py):
what it asks of the library, and how it translates the library's errors."""

import math
import warnings

import numpy as np
import pytest
from nidaqmx import constants

from drivers.base import (
    BackendError,
    BackendRequest,
    BackendSpec,
    ChannelRequest,
    DeviceError,
    DeviceNotFoundError,
    DriveRejectedError,
    DriveUnderflowError,
    InputOverflowError,
    ReadTimeoutError,
)
from drivers.daq import DaqBackend
from rig.files.protocol import load_protocol
from tests.drivers.fake_daqmx import FakeDevice

N = 256


def request():
    proto = load_protocol()
    return proto.rig.backend_request(proto.motor())


def ni9234(rate):
    n = math.floor(51200 / rate * (1 + 1e-12))
    return 51200 / n


def backend(dev=None, sync="start_trigger", req=None):
    dev = dev or FakeDevice(rate_coercion=ni9234)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        b = DaqBackend("cDAQ1", req or request(), daqmx=dev.namespace(), sync=sync)
    return b, dev, w


def calls(dev, name):
    return [c for c in dev.calls if c[0] == name]


def test_the_accelerometer_channel_is_set_up_explicitly():
    b, dev, _ = backend()
    (acc,) = calls(dev, "add_ai_accel_chan")
    _, task, physical, p = acc
    assert physical == "cDAQ1Mod1/ai0"
    assert p["units"] == constants.AccelUnits.METERS_PER_SECOND_SQUARED
    assert p["sensitivity_units"] == constants.AccelSensitivityUnits.MILLIVOLTS_PER_G
    assert p["sensitivity"] == pytest.approx(100.0)  # the rig file's, not the 1000 mV/g default
    assert p["current_excit_source"] == constants.ExcitationSource.INTERNAL
    assert p["current_excit_val"] == pytest.approx(0.002)  # NI 9234: 2 mA, not 4 mA
    assert p["max_val"] == pytest.approx(5.0 / 0.1 * 9.80665)  # +-5 V at 100 mV/g, in m/s^2
    assert ("set", task, "cDAQ1Mod1/ai0", "ai_coupling", constants.Coupling.AC) in dev.calls
    volts = calls(dev, "add_ai_voltage_chan")
    assert [c[2] for c in volts] == ["cDAQ1Mod1/ai1", "cDAQ1Mod1/ai2"]
    assert all(c[3]["min_val"] == -5.0 and c[3]["max_val"] == 5.0 for c in volts)


def test_timing_regeneration_and_the_start_trigger():
    b, dev, warned = backend()
    ai_timing, ao_timing = calls(dev, "cfg_samp_clk_timing")
    assert ai_timing[2] == 4096.0 and ai_timing[4] == constants.AcquisitionType.CONTINUOUS
    assert ai_timing[5] >= 4 * N  # the buffer follows from the rig file (10 s)
    assert ao_timing[2] == pytest.approx(51200 / 12)  # AO runs at the actual rate
    assert ("cfg_dig_edge_start_trig", ao_timing[1], "/cDAQ1/ai/StartTrigger") in dev.calls
    regen = [c for c in dev.calls if c[0] == "out_stream"]
    assert regen == [("out_stream", ao_timing[1], "regen_mode",
                      constants.RegenerationMode.DONT_ALLOW_REGENERATION)]
    assert b.info.ai_latency_samples == 40  # the rig file's calibrated AO-to-AI delay
    # the coerced rate is read back, reported and warned about
    assert b.info.sample_rate_hz == pytest.approx(51200 / 12)
    assert b.info.requested_rate_hz == 4096.0 and b.info.rate_coerced
    assert any("coerced" in str(w.message) for w in warned)


def test_shared_sample_clock_on_a_multifunction_board():
    dev = FakeDevice()  # exact rates: no coercion, no warning
    b, dev, warned = backend(dev, sync="shared_clock")
    _, ao_timing = calls(dev, "cfg_samp_clk_timing")
    assert ao_timing[3] == "/cDAQ1/ai/SampleClock"
    assert not calls(dev, "cfg_dig_edge_start_trig")
    assert not warned and not b.info.rate_coerced


def test_start_writes_first_then_arms_ao_then_starts_ai():
    b, dev, _ = backend()
    b.start(np.zeros(N))
    order = [c[0] for c in dev.calls if c[0] in ("write_many_sample", "start")]
    assert order == ["write_many_sample", "start", "start"]
    starts = [c[1] for c in calls(dev, "start")]
    ao_task = calls(dev, "add_ao_voltage_chan")[0][1]
    assert starts[0] == ao_task  # AO armed before AI starts


def test_the_read_write_loop_delivers_scaled_contiguous_blocks():
    b, dev, _ = backend()
    rate = b.info.sample_rate_hz
    k = np.arange(5 * N)
    drive = 0.2 * np.cos(2 * np.pi * 16 * k / rate)
    b.start(drive[:N])
    b.write(drive[N:2 * N])
    out = []
    for i in range(3):
        blk = b.read(N)
        out.append(blk)
        b.write(drive[(i + 2) * N:(i + 3) * N])
    assert [blk.index for blk in out] == [0, N, 2 * N]
    data = np.concatenate([blk.data for blk in out], axis=1)
    np.testing.assert_allclose(data[0], 9.80665 * drive[:3 * N])  # m/s^2 as DAQmx scales it
    np.testing.assert_allclose(data[1], drive[:3 * N] * 1.0)  # 1000 mm/s/V -> m/s
    np.testing.assert_allclose(data[2], 0.5 * drive[:3 * N] * 5.12e-3)  # 5120 um/V -> m
    assert b.drive_queued == 2 * N


def test_stop_puts_zero_volts_out_and_releases_every_task():
    b, dev, _ = backend()
    b.start(np.full(N, 0.3))
    b.read(N)
    assert dev.output_voltage == pytest.approx(0.3)
    b.stop()
    assert dev.output_voltage == 0.0  # a fresh on-demand task wrote 0 V
    assert all(t.closed for t in dev.tasks)
    b.stop()  # idempotent
    with pytest.raises(DeviceError):
        b.write(np.zeros(N))


@pytest.mark.parametrize(
    ("where", "code", "cls"),
    [
        ("read", -200279, InputOverflowError),
        ("read", -200010, InputOverflowError),
        ("read", -200361, InputOverflowError),
        ("read", -200714, InputOverflowError),
        ("read", -200284, ReadTimeoutError),
        ("write", -200290, DriveUnderflowError),
        ("write", -200016, DriveUnderflowError),
        ("write", -200621, DriveUnderflowError),
        ("read", -200018, DriveUnderflowError),
        ("start", -200022, DeviceError),
        ("start", -200324, DeviceNotFoundError),
    ],
)
def test_daqmx_errors_become_project_errors_with_their_code_and_zero_volts(where, code, cls):
    # with a shared clock the output stops with any error, an input error's included
    dev = FakeDevice(rate_coercion=ni9234, fail={where: (2 if where == "write" else 1, code)})
    b, dev, _ = backend(dev, sync="shared_clock")
    with pytest.raises(cls) as err:
        b.start(np.full(N, 0.4))
        b.write(np.full(N, 0.4))
        b.read(N)
    assert err.value.code == code and not err.value.output_running
    assert dev.output_voltage == 0.0
    assert all(t.closed for t in dev.tasks)
    b.stop()


@pytest.mark.parametrize("code", [-200279, -200010, -200361, -200714, -200284])
def test_an_input_error_leaves_an_output_on_its_own_clock_playing_the_ramp_down(code):
    # start_trigger: the AO task has its own sample clock, so an input error stops the AI task
    # only; the engine's ramp is written and played out, then stop() puts 0 V out
    dev = FakeDevice(rate_coercion=ni9234, fail={"read": (1, code)})
    b, dev, _ = backend(dev)
    b.start(np.full(N, 0.4))
    b.write(np.full(N, 0.4))
    with pytest.raises(BackendError) as err:
        b.read(N)
    assert err.value.code == code and err.value.output_running
    ai, ao = dev.tasks[0], dev.tasks[1]
    assert ai.closed and not ao.closed and dev.output_voltage == pytest.approx(0.4)
    with pytest.raises(DeviceError):
        b.read(N)
    ramp = [np.linspace(0.4, 0.2, N), np.linspace(0.2, 0.0, N), np.zeros(N)]
    b.play_out(ramp)
    np.testing.assert_array_equal(np.concatenate(dev.ao_samples[-3:]), np.concatenate(ramp))
    b.stop()
    assert dev.output_voltage == 0.0 and all(t.closed for t in dev.tasks)


def test_an_output_that_does_not_play_out_its_ramp_is_stopped_at_0_v(monkeypatch):
    dev = FakeDevice(rate_coercion=ni9234, fail={"read": (1, -200279)})
    b, dev, _ = backend(dev)
    b.start(np.full(N, 0.4))
    with pytest.raises(InputOverflowError):
        b.read(N)
    # the AO task stalls: it never generates what is written (a clock that stopped)
    monkeypatch.setattr(type(dev.tasks[1].out_stream), "total_samp_per_chan_generated",
                        property(lambda self: 0))
    clock = iter(range(0, 1000, 1))
    monkeypatch.setattr("drivers.daq.time.monotonic", lambda: float(next(clock)))
    monkeypatch.setattr("drivers.daq.time.sleep", lambda s: None)
    with pytest.raises(DeviceError, match="did not play out"):
        b.play_out([np.zeros(N)])
    assert dev.output_voltage == 0.0 and all(t.closed for t in dev.tasks)


def test_underflow_when_the_drive_runs_dry():
    b, dev, _ = backend()
    b.start(np.full(N, 0.1))
    b.read(N)
    with pytest.raises(DriveUnderflowError) as err:
        b.read(N)
    assert err.value.code == -200290 and dev.output_voltage == 0.0


def test_without_the_driver_one_clear_error():
    dev = FakeDevice(driver_present=False)
    with pytest.raises(DeviceNotFoundError, match="NI-DAQmx driver not found"):
        DaqBackend("cDAQ1", request(), daqmx=dev.namespace())


def test_the_real_library_without_driver_gives_the_same_error():
    with pytest.raises(DeviceNotFoundError, match="NI-DAQmx driver not found"):
        DaqBackend.from_spec(BackendSpec.parse("nidaq:Dev1"), request())


def test_overrange_and_open_channel_flags():
    b, dev, _ = backend()
    b.start(np.zeros(N))
    b.write(np.zeros(N))
    dev.overloaded = ["cDAQ1Mod1/ai1"]
    dev.open = ["cDAQ1Mod1/ai0"]
    blk = b.read(N)
    assert blk.overrange(1) and not blk.overrange(0)
    assert blk.fault(0) and not blk.fault(1)


def test_a_drive_beyond_the_ao_range_is_not_written():
    b, dev, _ = backend()
    with pytest.raises(DriveRejectedError, match="AO range"):
        b.start(np.full(N, 12.0))
    assert not calls(dev, "write_many_sample")


def test_no_channels_or_an_unknown_kind_is_refused():
    from drivers.base import BackendSpecError

    with pytest.raises(BackendSpecError, match="input channels"):
        DaqBackend("cDAQ1", BackendRequest(), daqmx=FakeDevice().namespace())
    req = BackendRequest(channels=(ChannelRequest("strain", "bridge"),))
    with pytest.raises(BackendSpecError, match="bridge"):
        DaqBackend("cDAQ1", req, daqmx=FakeDevice().namespace())


def test_a_fourth_channel_in_another_order_is_set_up_and_scaled_by_its_role():
    from dataclasses import replace

    from drivers.base import Role

    base = request()
    extra = ChannelRequest("microphone", "voltage", "cDAQ1Mod1/ai3", 0.5, 20.0, unit="Pa")
    acc, vel, disp = base.channels
    req = replace(base, channels=(vel, extra, acc, disp))
    b, dev, _ = backend(req=req)
    assert [c[2] for c in dev.calls if c[0] in ("add_ai_accel_chan", "add_ai_voltage_chan")] \
        == ["cDAQ1Mod1/ai1", "cDAQ1Mod1/ai3", "cDAQ1Mod1/ai0", "cDAQ1Mod1/ai2"]
    info = b.info
    assert [c.role for c in info.channels] == [Role.BEAM_VELOCITY, Role.OTHER,
                                               Role.BASE_ACCELERATION, Role.BEAM_DISPLACEMENT]
    drive = 0.05 * np.sin(np.arange(4 * N) / 7.0)
    b.start(drive[:N])
    b.write(drive[N:2 * N])
    blk = b.read(N)
    d = drive[:N]
    # the fake reads 1 g/V on the accelerometer and 1, 0.5, 0.25 V/V on the voltage channels
    np.testing.assert_allclose(blk.data[info.row(Role.BEAM_VELOCITY)], d * 1.0)
    np.testing.assert_allclose(blk.data[1], 0.5 * d / 0.5)  # 0.5 V/Pa
    np.testing.assert_allclose(blk.data[info.row(Role.BASE_ACCELERATION)], 9.80665 * d)
    np.testing.assert_allclose(blk.data[info.row(Role.BEAM_DISPLACEMENT)], 0.25 * d * 5.12e-3)
    b.stop()


def test_the_hardware_watchdog_is_armed_at_start_kicked_per_block_and_closed():
    from dataclasses import replace

    req = replace(request(), extras={**request().extras, "watchdog_s": 0.8})
    dev = FakeDevice(rate_coercion=ni9234)
    b = DaqBackend("cDAQ1", req, daqmx=dev.namespace(), watchdog_s=0.8)
    (wd,) = dev.watchdogs
    assert wd.timeout == 0.8 and not wd.started
    (state,) = wd.states
    assert state.physical_channel == req.ao_physical and state.expiration_state == 0.0
    assert state.output_type == constants.WatchdogAOExpirState.VOLTAGE
    assert b.info.settings["hardware_watchdog"].startswith("armed")
    b.start(np.zeros(N))
    assert wd.started
    for _ in range(3):
        b.write(np.zeros(N))
    assert wd.resets == 3
    b.stop()
    assert wd.closed


def test_a_device_without_a_watchdog_is_named_and_the_run_can_go_on():
    dev = FakeDevice(rate_coercion=ni9234, watchdog_supported=False)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        b = DaqBackend("cDAQ1", request(), daqmx=dev.namespace(), watchdog_s=1.0)
    assert "no hardware watchdog" in b.info.settings["hardware_watchdog"]
    assert any("no hardware watchdog" in str(x.message) for x in w)
    b.start(np.zeros(N))
    b.stop()


def test_the_fake_layer_fails_a_misspelt_keyword_or_property_as_the_real_package_would():
    """Deliberate mistakes: every call is bound against nidaqmx's own signatures and every
    property set must exist on nidaqmx's classes."""
    task = FakeDevice().namespace().Task()
    with pytest.raises(TypeError, match="sensitivty"):
        task.ai_channels.add_ai_accel_chan("cDAQ1Mod1/ai0", sensitivty=100.0)
    ch = task.ai_channels.add_ai_accel_chan("cDAQ1Mod1/ai0", sensitivity=100.0)
    with pytest.raises(AttributeError, match="ai_couplng"):
        ch.ai_couplng = constants.Coupling.AC
    ch.ai_coupling = constants.Coupling.AC  # the real property passes
    with pytest.raises(TypeError, match="sampl_mode"):
        task.timing.cfg_samp_clk_timing(4096.0, sampl_mode=constants.AcquisitionType.CONTINUOUS)
    with pytest.raises(AttributeError, match="regen_mod"):
        task.out_stream.regen_mod = constants.RegenerationMode.DONT_ALLOW_REGENERATION
    with pytest.raises(TypeError, match="trigger_sourc"):
        task.triggers.start_trigger.cfg_dig_edge_start_trig(trigger_sourc="/cDAQ1/ai/StartTrigger")
    ao = FakeDevice().namespace().Task()
    with pytest.raises(TypeError, match="maxval"):
        ao.ao_channels.add_ao_voltage_chan("cDAQ1Mod2/ao0", maxval=10.0)


def test_an_output_rate_other_than_the_input_rate_is_refused():
    from drivers.base import BackendSpecError

    dev = FakeDevice(rate_coercion=ni9234, ao_rate_coercion=lambda r: 4000.0)
    with pytest.raises(BackendSpecError, match="drift"):
        DaqBackend("cDAQ1", request(), daqmx=dev.namespace())


def test_a_module_without_overload_or_open_flags_is_said_to_lack_them_and_still_runs():
    dev = FakeDevice(rate_coercion=ni9234, unsupported_flags={"open"})
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        b = DaqBackend("cDAQ1", request(), daqmx=dev.namespace())
    assert b.info.settings["overload_flags"] is True
    assert b.info.settings["open_channel_flags"] is False
    assert any("no open flags" in str(x.message) for x in w)
    b.start(np.zeros(N))
    b.write(np.zeros(N))
    for _ in range(3):  # every read works: the flag is not asked again
        b.read(N)
        b.write(np.zeros(N))
    b.stop()


@pytest.mark.parametrize("make, words", [
    (lambda e: e.DaqFunctionNotSupportedError("DAQmxCfgWatchdog is not supported"),
     "not supported"),
    (lambda e: e.RpcError(14, "connection refused"), "remote NI-DAQmx"),
])
def test_every_nidaqmx_exception_becomes_a_project_exception(make, words):
    from nidaqmx import errors

    from drivers.base import BackendError
    from drivers.daq import load_daqmx
    from drivers.daq_errors import translate

    out = translate(make(errors), "starting the tasks", load_daqmx())
    assert isinstance(out, BackendError) and words in str(out)
