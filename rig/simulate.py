"""Open-loop excitation of the simulated rig: the operator's quick "what would the rig do".

A sine of fixed frequency and level is sent through the whole simulated chain (amplifier,
shaker, specimen, sensors, ADC) without control: the drive amplitude comes from the shaker's
nominal gain at that frequency. The steady state is read from the sensors over the last part of
the record, as the real rig's data would be.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from analysis.steady import (
    SteadyResponse,
    base_acceleration_amplitude,
    relative_motion,
    steady_response,
)
from drivers.base import BackendRequest
from rig.shaker_model import ShakerModel
from rig.synthesis import sine
from sim.backend import SimBackend
from sim.config import SimConfig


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


def run_open_loop(
    config: SimConfig,
    frequency_hz: float,
    base_acceleration: float,
    *,
    duration_s: float = 20.0,
    analyse_s: float | None = None,
    ramp_s: float = 0.0,
    sample_rate_hz: float = 4096.0,
    block_size: int = 256,
    progress: Callable[[float], None] | None = None,
) -> OpenLoopResult:
    """Run a fixed sine and describe the steady state of its last ``analyse_s`` seconds."""
    if not frequency_hz > 0:
        raise ValueError(f"frequency must be > 0, got {frequency_hz}")
    if not duration_s > 0:
        raise ValueError(f"duration must be > 0, got {duration_s}")
    analyse_s = min(2.0, duration_s / 4) if analyse_s is None else analyse_s
    if not 0 < analyse_s <= duration_s:
        raise ValueError("the analysed part must be within the run")
    request = BackendRequest(sample_rate_hz=sample_rate_hz, block_size=block_size)
    backend = SimBackend(config, request)
    rate = backend.info.sample_rate_hz
    motor = config.motor
    gain = simulated_shaker_model(config).gain_magnitude(frequency_hz)
    drive_amp = base_acceleration / gain
    if drive_amp > backend.info.ao_range_v:
        raise ValueError(
            f"{base_acceleration:g} m/s^2 needs {drive_amp:.2f} V, beyond the AO range"
        )
    total = int(round(duration_s * rate))
    keep = int(round(analyse_s * rate))
    ramp = max(1, int(round(ramp_s * rate)))

    def drive(start: int, n: int) -> np.ndarray:
        if ramp_s <= 0:
            return sine(start, n, rate, frequency_hz, drive_amp)
        a0, a1 = (drive_amp * min(1.0, i / ramp) for i in (start, start + n))
        return sine(start, n, rate, frequency_hz, a0, a1)

    tail = np.empty((3, keep))
    tail_start = total - keep
    written = block_size
    backend.start(drive(0, block_size))
    try:
        done = 0
        while done < total:
            n = min(block_size, total - done)
            backend.write(drive(written, n))
            written += n
            blk = backend.read(n)
            lo, hi = blk.index, blk.index + blk.n
            if hi > tail_start:
                s = max(lo, tail_start)
                tail[:, s - tail_start : hi - tail_start] = blk.data[:, s - lo :]
            done += n
            if progress is not None:
                progress(done / total)
    finally:
        backend.stop()
    frame = config.vibrometer.frame
    vel, disp = relative_motion(
        tail[0], tail[1], tail[2], rate, frequency_hz, frame=frame, first_index=tail_start,
        ac_coupling_hz=config.accelerometer.ac_coupling_hz,
    )
    resp = steady_response(
        vel, disp, rate, frequency_hz,
        displacement_reference=backend.info.rest_displacement_m,
        first_index=tail_start,
    )
    measured_accel = base_acceleration_amplitude(
        tail[0], rate, frequency_hz, first_index=tail_start,
        ac_coupling_hz=config.accelerometer.ac_coupling_hz,
    )
    return OpenLoopResult(
        response=resp,
        sample_rate_hz=rate,
        target_acceleration=base_acceleration,
        measured_acceleration=measured_accel,
        modal_force=motor.modal_force(measured_accel),
        drive_amplitude_v=drive_amp,
        duration_s=total / rate,
        analysed_s=keep / rate,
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
