"""Open-loop excitation of the simulated rig: the operator's quick "what would the rig do".

A sine of fixed frequency and level is sent through the whole simulated chain (amplifier,
shaker, specimen, sensors, ADC) without control: the drive amplitude comes from the simulated
shaker's rigid-specimen gain at that frequency. It runs through the engine like any protocol,
as a plan of one ``open`` segment (the engine's safety checks and ramp-down included), and the
steady state is read from the sensors over the last part of the segment, as the real rig's
data would be.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from analysis.steady import (
    SteadyResponse,
    base_acceleration_amplitude,
    relative_motion,
    steady_response,
)
from drivers.base import BackendRequest, DeviceError, Role
from rig.control.safety import SafetyLimits
from rig.control.shaker_model import ShakerModel
from rig.control.sine import ControlSettings
from rig.planning.plan import PlannedStep, Segment
from rig.run.engine import Engine
from rig.run.metadata import build_metadata
from rig.run.programs import Envelope, SineOpen
from rig.run.records import InputBlock, RunStart, SegmentStart
from rig.run.settings import EngineSettings
from sim.backend import SimBackend
from sim.config import SimConfig

#: Drive blocks kept queued ahead of the simulated output.
QUEUE_BLOCKS = 4
#: Ramp-down at the end of the run, s (the analysed stretch is over by then).
RAMP_DOWN_S = 0.5


@dataclass(frozen=True)
class OpenLoopResult:
    response: SteadyResponse
    sample_rate_hz: float
    target_acceleration: float  # m/s^2 amplitude
    measured_acceleration: float  # m/s^2, fundamental at the drive frequency
    modal_force: float  # N, from the measured acceleration
    drive_amplitude_v: float
    duration_s: float
    analysed_s: float


class SegmentTail:
    """A subscriber keeping the last ``keep`` input samples of the first open segment, by role
    (base acceleration, beam velocity, beam displacement)."""

    name = "segment tail"
    essential = True

    def __init__(self, keep: int) -> None:
        self.keep = keep
        self.data = np.full((3, keep), np.nan)
        self.first = 0

    def __call__(self, record) -> None:
        if isinstance(record, InputBlock):
            blk = record.block
            lo, hi = max(blk.index, self.first), min(blk.index + blk.n, self.first + self.keep)
            if hi > lo:
                self.data[:, lo - self.first:hi - self.first] = \
                    blk.data[self._rows, lo - blk.index:hi - blk.index]
        elif isinstance(record, SegmentStart):
            # the segment's inputs follow its drive by the latency
            end = record.drive_index + self._latency + record.samples
            self.first = end - self.keep
        elif isinstance(record, RunStart):
            info = record.info
            self._rows = [info.row(r) for r in (Role.BASE_ACCELERATION, Role.BEAM_VELOCITY,
                                                Role.BEAM_DISPLACEMENT)]
            self._latency = info.ai_latency_samples


def run_open_loop(
    config: SimConfig,
    frequency_hz: float,
    base_acceleration: float,
    *,
    duration_s: float = 20.0,
    analyse_s: float | None = None,
    sample_rate_hz: float = 4096.0,
    block_size: int = 256,
) -> OpenLoopResult:
    """Run a fixed sine and describe the steady state of its last ``analyse_s`` seconds."""
    if not frequency_hz > 0:
        raise ValueError(f"frequency must be > 0, got {frequency_hz}")
    if not duration_s > 0:
        raise ValueError(f"duration must be > 0, got {duration_s}")
    analyse_s = min(2.0, duration_s / 4) if analyse_s is None else analyse_s
    if not 0 < analyse_s <= duration_s:
        raise ValueError("the analysed part must be within the run")
    backend = SimBackend(config, BackendRequest(sample_rate_hz=sample_rate_hz,
                                                block_size=block_size))
    info = backend.info
    rate = info.sample_rate_hz
    shaker = simulated_shaker_model(config)
    drive_amp = base_acceleration / shaker.gain_magnitude(frequency_hz)
    if drive_amp > info.ao_range_v:
        raise ValueError(
            f"{base_acceleration:g} m/s^2 needs {drive_amp:.2f} V, beyond the AO range"
        )
    blocks = max(1, math.ceil(round(duration_s * rate) / block_size))
    seconds = blocks * block_size / rate
    keep = min(int(round(analyse_s * rate)), blocks * block_size)
    motor = config.motor
    seg = Segment(SineOpen(frequency_hz, Envelope("hold", drive_amp)), "open loop", seconds)
    force = motor.modal_force(base_acceleration)
    step = PlannedStep(0, "open_loop", (seg,), frequency_hz, base_acceleration, drive_amp,
                       (0.0, 0.0), (force, force),
                       f"{frequency_hz:g} Hz, {drive_amp:.3g} V open loop")
    settings = EngineSettings(
        block_size=block_size, queue_blocks=QUEUE_BLOCKS, ramp_down_s=RAMP_DOWN_S,
        control=ControlSettings(drive_limit_v=info.ao_range_v),
        safety=SafetyLimits(base_acceleration=math.inf, drive=info.ao_range_v,
                            response_velocity=math.inf),
        prior_gain=shaker.gain_magnitude)
    meta = build_metadata(name="rig simulate", steps=(step,), info=info, motor=motor,
                          backend_spec="sim", block_size=block_size, queue_blocks=QUEUE_BLOCKS)
    tail = SegmentTail(keep)
    result = Engine((step,), backend, settings, meta, subscribers=[tail],
                    handle_signals=False).run()
    if result.outcome != "completed":
        raise DeviceError(f"the simulated run ended as {result.outcome}: {result.reason}")
    acc, vel, disp = tail.data
    frame = config.vibrometer.frame
    ac = config.accelerometer.ac_coupling_hz
    v, d = relative_motion(acc, vel, disp, rate, frequency_hz, frame=frame,
                           first_index=tail.first, ac_coupling_hz=ac)
    resp = steady_response(v, d, rate, frequency_hz,
                           displacement_reference=info.rest_displacement_m,
                           first_index=tail.first)
    measured = base_acceleration_amplitude(acc, rate, frequency_hz, first_index=tail.first,
                                           ac_coupling_hz=ac)
    return OpenLoopResult(
        response=resp, sample_rate_hz=rate, target_acceleration=base_acceleration,
        measured_acceleration=measured, modal_force=motor.modal_force(measured),
        drive_amplitude_v=drive_amp, duration_s=seconds, analysed_s=keep / rate,
    )


def simulated_shaker_model(config: SimConfig) -> ShakerModel:
    """The rigid-specimen gain model of the simulated shaker (its open-loop drive)."""
    s = config.shaker
    return ShakerModel(
        moving_mass=s.moving_mass(config.motor.rigid_mass),
        suspension_frequency_hz=s.suspension_frequency_hz,
        suspension_damping_ratio=s.suspension_damping_ratio,
        force_per_volt=s.force_per_volt, amplifier_bandwidth_hz=s.amplifier_bandwidth_hz,
        ideal_accel_per_volt=s.ideal_accel_per_volt if s.ideal else None,
    )
