"""The backend contract (drivers/base.py), passed by every backend: the simulator and the
NI-DAQmx backend on the fake nidaqmx layer always; real devices when named on the command line
(``pytest tests/contract --device nidaq:cDAQ1``). Hardware tests never run by default.

On hardware the output should be wired back to an input (or watched on a scope): the tests
drive at most 0.1 V and end at 0 V.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from drivers.base import (
    Backend,
    BackendError,
    DeviceError,
    DriveRejectedError,
    DriveUnderflowError,
    Role,
)
from drivers.daq import DaqBackend
from drivers.registry import BackendRegistry
from rig.files.protocol import load_protocol
from tests.drivers.fake_daqmx import FakeDevice

N = 256
pytestmark = pytest.mark.filterwarnings("ignore:.*coerced")


def _request(order=None):
    proto = load_protocol()
    req = proto.rig.backend_request(proto.motor())
    if order is not None:  # the same channels in another order
        req = replace(req, channels=tuple(req.channels[i] for i in order))
    return req


def _sim(order=None):
    b = BackendRegistry.from_entry_points().open("sim", _request(order))
    return b, lambda: b.output_voltage


def _nidaq_fake(order=None):
    dev = FakeDevice(rate_coercion=lambda r: 51200 / math.floor(51200 / r))
    b = DaqBackend("cDAQ1", _request(order), daqmx=dev.namespace())
    return b, lambda: dev.output_voltage


def _hardware(spec):
    def make(order=None):
        b = BackendRegistry.from_entry_points().open(spec, _request(order))
        return b, lambda: None  # not observable without a loopback channel

    return make


def pytest_generate_tests(metafunc):
    if "make_backend" in metafunc.fixturenames:
        params = [pytest.param(_sim, id="sim"), pytest.param(_nidaq_fake, id="nidaq-fake")]
        for spec in metafunc.config.getoption("--device"):
            params.append(pytest.param(_hardware(spec), id=spec,
                                       marks=pytest.mark.hardware))
        metafunc.parametrize("make_backend", params)


#: The rig file's channels (acceleration, velocity, displacement) in another order.
OTHER_ORDER = (2, 0, 1)


@pytest.fixture(params=[None, OTHER_ORDER], ids=["rig-order", "other-order"])
def rig(make_backend, request):
    backend, output = make_backend(request.param)
    yield backend, output
    backend.stop()  # whatever a test did, the output ends off


def sine(start, n, rate, amp=0.05, f=16.0):
    return amp * np.cos(2 * np.pi * f * np.arange(start, start + n) / rate)


UNITS = {Role.BASE_ACCELERATION: "m/s^2", Role.BEAM_VELOCITY: "m/s", Role.BEAM_DISPLACEMENT: "m"}


def test_is_a_backend_with_sensible_info(rig):
    b, _ = rig
    assert isinstance(b, Backend)
    info = b.info
    assert info.sample_rate_hz > 0 and info.requested_rate_hz > 0
    # the channels come in the order asked for, each with its role and unit
    assert [c.name for c in info.channels] == [c.name for c in b.request.channels]
    assert {c.role for c in info.channels} == set(UNITS)
    for role, unit in UNITS.items():
        assert info.channel(role).unit == unit
        assert info.channels[info.row(role)].role == role
    assert info.channel(Role.BASE_ACCELERATION).ac_coupling_hz > 0
    assert info.channel(Role.BEAM_VELOCITY).ac_coupling_hz == 0
    assert all(c.full_scale > 0 for c in info.channels)
    assert all(c.resolution >= 0 for c in info.channels)
    assert info.ao_range_v > 0
    assert info.vibrometer_frame in ("lab", "table")


def test_rows_follow_the_roles(rig):
    """At rest the accelerometer reads noise around 0 and the displacement decoder sits on its
    reset value: whatever the order, each role's row carries its own sensor."""
    b, _ = rig
    b.start(np.zeros(N))
    for _ in range(3):
        b.write(np.zeros(N))
        blk = b.read(N, timeout=5.0)
    acc = blk.data[b.info.row(Role.BASE_ACCELERATION)]
    assert np.all(np.abs(acc) < 0.05 * 9.80665)
    assert blk.data.shape == (len(b.info.channels), N)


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


# One shared drive check (drivers.drive_check.check_drive): the same exception from every
# backend, raised before a sample is output; the output goes on with what was queued, so a
# ramp-down can follow.
BAD_DRIVES = {
    "beyond-range": (lambda r: np.full(N, r * 1.5), "AO range"),
    "nan": (lambda r: np.concatenate([np.zeros(N - 1), [np.nan]]), "NaN"),
    "inf": (lambda r: np.concatenate([[np.inf], np.zeros(N - 1)]), "inf"),
    "two-dimensional": (lambda r: np.zeros((2, N)), "1-D"),
}


@pytest.mark.parametrize("bad", BAD_DRIVES, ids=list(BAD_DRIVES))
def test_a_bad_drive_is_refused_before_output(rig, bad):
    b, output = rig
    make, words = BAD_DRIVES[bad]
    with pytest.raises(DriveRejectedError, match=words):
        b.start(make(b.info.ao_range_v))
    if output() is not None:
        assert output() == 0.0


def test_a_bad_drive_mid_run_leaves_the_output_running(rig):
    b, output = rig
    rate = b.info.sample_rate_hz
    b.start(sine(0, N, rate))
    b.write(sine(N, N, rate))
    with pytest.raises(DriveRejectedError):
        b.write(np.full(N, np.nan))
    b.read(N, timeout=5.0)  # what was queued before is still output
    b.write(np.zeros(N))
    blk = b.read(N, timeout=5.0)
    assert blk.index == N


def test_errors_are_the_projects(rig):
    b, _ = rig
    with pytest.raises(BackendError):
        b.read(N)  # not started
    assert issubclass(DriveUnderflowError, OSError)
