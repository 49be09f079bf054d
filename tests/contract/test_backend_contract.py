"""The backend contract (drivers/base.py), passed by every backend: the simulator and the
NI-DAQmx backend on the fake nidaqmx layer always; real devices when named on the command line
(``pytest tests/contract --device nidaq:cDAQ1``). Hardware tests never run by default.

On hardware the output should be wired back to an input (or watched on a scope): the tests
drive at most 0.1 V and end at 0 V.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from drivers.base import (
    Backend,
    BackendError,
    BackendRegistry,
    DeviceError,
    DriveUnderflowError,
)
from drivers.daq import DaqBackend
from rig.protocol import load_protocol
from tests.drivers.fake_daqmx import FakeDevice

N = 256
pytestmark = pytest.mark.filterwarnings("ignore:.*coerced")


def _request():
    proto = load_protocol()
    return proto.rig.backend_request(proto.motor())


def _sim():
    b = BackendRegistry.from_entry_points().open("sim", _request())
    return b, lambda: b.output_voltage


def _nidaq_fake():
    dev = FakeDevice(rate_coercion=lambda r: 51200 / math.floor(51200 / r))
    b = DaqBackend("cDAQ1", _request(), daqmx=dev.namespace())
    return b, lambda: dev.output_voltage


def _hardware(spec):
    def make():
        b = BackendRegistry.from_entry_points().open(spec, _request())
        return b, lambda: None  # not observable without a loopback channel

    return make


def pytest_generate_tests(metafunc):
    if "make_backend" in metafunc.fixturenames:
        params = [pytest.param(_sim, id="sim"), pytest.param(_nidaq_fake, id="nidaq-fake")]
        for spec in metafunc.config.getoption("--device"):
            params.append(pytest.param(_hardware(spec), id=spec,
                                       marks=pytest.mark.hardware))
        metafunc.parametrize("make_backend", params)


@pytest.fixture
def rig(make_backend):
    backend, output = make_backend()
    yield backend, output
    backend.stop()  # whatever a test did, the output ends off


def sine(start, n, rate, amp=0.05, f=16.0):
    return amp * np.cos(2 * np.pi * f * np.arange(start, start + n) / rate)


def test_is_a_backend_with_sensible_info(rig):
    b, _ = rig
    assert isinstance(b, Backend)
    info = b.info
    assert info.sample_rate_hz > 0 and info.requested_rate_hz > 0
    assert [c.name for c in info.channels] == ["acceleration", "velocity", "displacement"]
    assert [c.unit for c in info.channels] == ["m/s^2", "m/s", "m"]
    assert all(c.full_scale > 0 for c in info.channels)
    assert info.ao_range_v > 0


def test_blocks_are_contiguous_with_the_right_shape(rig):
    b, _ = rig
    rate = b.info.sample_rate_hz
    b.start(sine(0, N, rate))
    b.write(sine(N, N, rate))
    for k in range(6):
        blk = b.read(N, timeout=5.0)
        assert blk.index == k * N
        assert blk.data.shape == (3, N) and blk.data.dtype == np.float64
        assert blk.flags.shape == (3,) and blk.flags.dtype == np.uint8
        assert np.all(np.isfinite(blk.data))
        b.write(sine((k + 2) * N, N, rate))
    assert b.drive_queued == 2 * N


def test_underflow_is_an_error_not_regeneration(rig):
    b, output = rig
    rate = b.info.sample_rate_hz
    b.start(sine(0, N, rate))
    b.read(N, timeout=5.0)
    with pytest.raises(DriveUnderflowError) as err:
        for _ in range(4):
            b.read(N, timeout=5.0)
    assert err.value.code == -200290
    if output() is not None:
        assert output() == 0.0


def test_stop_is_idempotent_and_leaves_zero_volts(rig):
    b, output = rig
    b.start(np.full(N, 0.08))
    b.write(np.full(N, 0.08))
    b.read(N, timeout=5.0)
    b.stop()
    b.stop()
    if output() is not None:
        assert output() == 0.0
    with pytest.raises(DeviceError):
        b.write(np.zeros(N))
    with pytest.raises(DeviceError):
        b.read(N)


def test_stop_before_start_is_safe(rig):
    b, output = rig
    b.stop()
    if output() is not None:
        assert output() == 0.0


def test_drive_beyond_the_ao_range_is_refused_before_output(rig):
    b, output = rig
    with pytest.raises(DeviceError, match="AO range"):
        b.start(np.full(N, b.info.ao_range_v * 1.5))
    if output() is not None:
        assert output() == 0.0


def test_errors_are_the_projects(rig):
    b, _ = rig
    with pytest.raises(BackendError):
        b.read(N)  # not started
    assert issubclass(DriveUnderflowError, OSError)
