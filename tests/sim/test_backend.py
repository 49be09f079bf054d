"""The simulated backend: virtual clock, queue, latency, faults, pacing (with a fake clock)."""

import math

import numpy as np
import pytest

from drivers.base import (
    FLAG_FAULT,
    BackendRequest,
    BackendSpecError,
    DeviceError,
    DriveRejectedError,
    DriveUnderflowError,
    InputOverflowError,
)
from drivers.registry import BackendRegistry
from sim.backend import SimBackend
from sim.config import SimConfig
from sim.faults import Fault, parse_faults
from sim.sensors import AccelerometerParams
from sim.shaker import ShakerParams

N = 256


def sine(start, n, rate, f=16.0, amp=0.3):
    return amp * np.cos(2 * math.pi * f * np.arange(start, start + n) / rate)


def run_blocks(backend, blocks, amp=0.3):
    rate = backend.info.sample_rate_hz
    backend.start(sine(0, N, rate, amp=amp))
    out = []
    for b in range(blocks):
        backend.write(sine((b + 1) * N, N, rate, amp=amp))
        out.append(backend.read(N))
    return out


def open_sim(spec="sim", **cfg):
    request = BackendRequest(sample_rate_hz=4096.0, extras={"sim": SimConfig(**cfg)})
    return BackendRegistry.from_entry_points().open(spec, request)


def test_registry_finds_the_simulator_through_entry_points():
    reg = BackendRegistry.from_entry_points()
    assert "sim" in reg.prefixes
    assert isinstance(reg.open("sim", BackendRequest()), SimBackend)
    with pytest.raises(BackendSpecError, match="unknown backend 'nope'"):
        reg.open("nope:1", BackendRequest())


def test_coerced_rate_is_reported():
    b = open_sim()
    assert b.info.requested_rate_hz == 4096.0
    assert b.info.sample_rate_hz == pytest.approx(51200 / 12)
    assert b.info.rate_coerced
    assert not open_sim("sim:module=multiplexed").info.rate_coerced


def test_indices_are_contiguous_and_the_clock_is_virtual():
    b = open_sim()
    blocks = run_blocks(b, 20)
    assert [blk.index for blk in blocks] == [i * N for i in range(20)]
    assert all(blk.data.shape == (3, N) for blk in blocks)
    assert b.samples_read == 20 * N
    assert b.drive_queued == N  # one block ahead, as written


def test_ai_latency_delays_the_response_by_whole_samples():
    quiet = AccelerometerParams(noise_rms_g=0.0)
    late = open_sim("sim:latency=40", accelerometer=quiet)
    none = open_sim("sim:latency=0", accelerometer=quiet)
    a = np.concatenate([blk.data[0] for blk in run_blocks(late, 8)])
    b = np.concatenate([blk.data[0] for blk in run_blocks(none, 8)])
    # the delayed record is the undelayed one shifted by exactly 40 samples
    np.testing.assert_array_equal(a[40:], b[:-40])
    assert np.all(a[:40] == 0.0)


def test_underflow_when_the_runner_falls_behind():
    b = open_sim()
    rate = b.info.sample_rate_hz
    b.start(sine(0, N, rate))
    b.read(N)
    with pytest.raises(DriveUnderflowError) as err:
        b.read(N)
    assert err.value.code == -200290
    assert b.output_voltage == 0.0
    with pytest.raises(DriveUnderflowError):  # the task stays failed, like hardware
        b.read(N)
    b.stop()
    b.stop()  # idempotent


def test_stop_leaves_zero_volts_and_refuses_more_io():
    b = open_sim()
    run_blocks(b, 3)
    assert b.output_voltage != 0.0
    b.stop()
    assert b.output_voltage == 0.0 and b.drive_queued == 0
    with pytest.raises(DeviceError, match="stopped"):
        b.write(np.zeros(N))


def test_drive_beyond_the_ao_range_is_refused():
    b = open_sim()
    with pytest.raises(DriveRejectedError, match="AO range"):
        b.start(np.full(N, 11.0))
    with pytest.raises(DriveRejectedError, match="NaN"):
        open_sim().start(np.full(N, np.nan))


def test_fault_spec_parsing():
    f = parse_faults("accel_open@12s;vibrometer_loss@30s+2s;device_error@4.5s=-200279")
    assert f == (
        Fault("accel_open", 12.0),
        Fault("vibrometer_loss", 30.0, 2.0),
        Fault("device_error", 4.5, None, -200279.0),
    )
    for bad in ("accel_open", "melt@3s", "accel_open@-1s", "accel_open@1s+0s"):
        with pytest.raises(BackendSpecError):
            parse_faults(bad)
    with pytest.raises(BackendSpecError, match="unknown option"):
        open_sim("sim:colour=red")


def test_accelerometer_open_fault_is_flagged_from_its_time():
    b = open_sim("sim:faults=accel_open@0.5s")
    blocks = run_blocks(b, 16)
    rate = b.info.sample_rate_hz
    for blk in blocks:
        t_end = (blk.index + N + b.info.ai_latency_samples) / rate
        if t_end < 0.5:
            assert not blk.fault(0)
        if blk.index / rate > 0.5 + 0.02:
            assert blk.fault(0) and np.all(blk.data[0] == 0.0)


def test_vibrometer_loss_lasts_its_duration():
    b = open_sim("sim:faults=vibrometer_loss@0.2s+0.2s")
    flags = [blk.fault(1) for blk in run_blocks(b, 16)]
    assert any(flags) and not flags[0] and not flags[-1]


def test_amplifier_clipping_limits_the_base_acceleration():
    ok = run_blocks(open_sim(shaker=ShakerParams(ideal=True)), 24, amp=0.5)
    clip = open_sim("sim:faults=amplifier_clip@0s=0.1", shaker=ShakerParams(ideal=True))
    clipped = run_blocks(clip, 24, amp=0.5)
    peak_ok = np.max(np.abs(ok[-1].data[0]))
    peak_clip = np.max(np.abs(clipped[-1].data[0]))
    assert peak_ok == pytest.approx(0.5 * 9.80665, rel=0.05)
    assert peak_clip == pytest.approx(0.1 * 9.80665, rel=0.1)


def test_lost_samples_show_as_a_jump_of_the_index():
    b = open_sim("sim:faults=lost_samples@0.1s=100")
    rate = b.info.sample_rate_hz
    b.start(sine(0, 4 * N, rate))
    idx = []
    for i in range(6):
        b.write(sine((4 + i) * N, N, rate))
        idx.append(b.read(N).index)
    steps = np.diff(idx)
    assert sorted(set(steps)) == [N, N + 100]


def test_a_device_error_stops_the_whole_device_at_0_v():
    b = open_sim("sim:faults=device_error@0.1s=-200324")
    with pytest.raises(DeviceError) as err:
        run_blocks(b, 10)
    assert err.value.code == -200324 and not err.value.output_running
    assert b.output_voltage == 0.0
    with pytest.raises(DeviceError):
        b.play_out([np.zeros(N)])


def test_an_input_error_stops_the_inputs_and_the_output_plays_on():
    # -200361, an input FIFO overflow: the output task runs on its own clock
    b = open_sim("sim:faults=device_error@0.1s=-200361")
    with pytest.raises(InputOverflowError) as err:
        run_blocks(b, 10)
    assert err.value.code == -200361 and err.value.output_running
    assert b.output_voltage != 0.0  # still playing what was queued
    with pytest.raises(InputOverflowError):
        b.read(N)
    read_before = b.samples_read
    queued = b.drive_queued
    b.play_out([np.full(N, 0.05), np.zeros(N)])
    assert b.drive_queued == 0 and b.samples_read == read_before + queued + 2 * N
    assert b.output_voltage == 0.0
    b.stop()


def test_injected_drive_underflow():
    b = open_sim("sim:faults=drive_underflow@0.1s")
    with pytest.raises(DriveUnderflowError) as err:
        run_blocks(b, 10)
    assert err.value.code == -200290


class FakeClock:
    def __init__(self):
        self.now = 0.0
        self.slept = []

    def __call__(self):
        return self.now

    def sleep(self, s):
        self.slept.append(s)
        self.now += s


def test_paced_run_waits_for_the_hardware_clock_without_sleeping_for_real():
    clock = FakeClock()
    b = SimBackend(SimConfig(pace=1.0), BackendRequest(), clock=clock, sleep=clock.sleep)
    rate = b.info.sample_rate_hz
    run_blocks(b, 4)
    # four blocks of 256 samples take 4 * 256 / rate seconds of (fake) wall-clock time
    assert clock.now == pytest.approx(4 * N / rate)
    assert sum(clock.slept) == pytest.approx(4 * N / rate)


def test_paced_run_that_falls_behind_overflows_the_input_buffer():
    clock = FakeClock()
    b = SimBackend(SimConfig(pace=1.0, buffer_seconds=1.0), BackendRequest(), clock=clock,
                   sleep=clock.sleep)
    rate = b.info.sample_rate_hz
    b.start(sine(0, 16 * 4096, rate))
    b.read(N)
    clock.now += 2.0  # the host was away for two seconds
    with pytest.raises(InputOverflowError) as err:
        b.read(N)
    assert err.value.code == -200279


def test_paced_run_whose_drive_runs_dry_underflows():
    clock = FakeClock()
    b = SimBackend(SimConfig(pace=1.0), BackendRequest(), clock=clock, sleep=clock.sleep)
    rate = b.info.sample_rate_hz
    b.start(sine(0, N, rate))
    clock.now += 0.5  # the output consumed its 256 samples long ago
    with pytest.raises(DriveUnderflowError):
        b.read(N)


def test_fault_flag_constant_is_the_contracts():
    b = open_sim("sim:faults=accel_open@0s")
    blk = run_blocks(b, 2)[-1]
    assert blk.flags[0] & FLAG_FAULT


def test_over_travel_trips_the_amplifier_interlock():
    # a steady 1 V pushes the armature 50 N against a 2 Hz suspension: about 0.13 m
    b = open_sim()
    b.start(np.full(N, 1.0))
    with pytest.raises(DeviceError, match="over-travel"):
        for _ in range(200):
            b.write(np.full(N, 1.0))
            b.read(N)
    assert b.output_voltage == 0.0
