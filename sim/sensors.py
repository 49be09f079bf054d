"""Sensors of the rig as the simulator models them, and the compiled kernel that reads them.

- PCB 352C33 accelerometer on the armature: sensitivity in V/g, IEPE AC coupling (first-order
  high-pass), broadband noise, an open cable that reads 0 V and is flagged.
- Polytec OFV-3001 S / OFV-303 vibrometer on the beam centre: velocity decoder (scale in m/s/V,
  output clipped at +-10 V with an overrange flag), displacement decoder (a fringe counter:
  4 mV staircase, +-8 V swing), lab-frame (absolute) or table-frame (relative) measurement,
  signal loss (noise on the velocity output, the counter holds, flagged).
- Every channel then goes through the ADC: clipped at its input range (flagged) and quantised.

Delivered values are engineering units (m/s^2, m/s, m), as a DAQ scaled channel delivers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from drivers.base import STANDARD_GRAVITY, Role
from sim.adc import AdcParams
from sim.plant import OUT_BASE_A, OUT_BASE_V, OUT_BASE_X, OUT_BEAM_V, OUT_BEAM_X

#: Rows of the kernel's readings, and what each measures.
ROW_ACC, ROW_VEL, ROW_DISP = range(3)
SENSOR_ROLES = (Role.BASE_ACCELERATION, Role.BEAM_VELOCITY, Role.BEAM_DISPLACEMENT)
UNITS = ("m/s^2", "m/s", "m")

FAULT_ACCEL_OPEN = 1
FAULT_VIBROMETER_LOSS = 2


@dataclass(frozen=True)
class AccelerometerParams:
    """PCB 352C33 on the armature.

    Attributes
    ----------
    sensitivity_v_per_g : float
        From the calibration sheet (nominal 100 mV/g).
    noise_rms_g : float
        Broadband noise at the sample rate, g rms (datasheet resolution 0.00015 g rms, 1-10 kHz).
    ac_coupling_hz : float
        -3 dB corner of the IEPE AC coupling, Hz.
    read_v_per_g : float or None
        The sensitivity the DAQ scales the channel with (the rig file's), when it differs from
        the accelerometer's true one (a sheet value that is wrong: what calibration finds).
    calibrator : (amplitude m/s^2, frequency Hz) or None
        The accelerometer sits on a handheld calibrator (a reference sine), not on the table.
    """

    sensitivity_v_per_g: float = 0.100
    noise_rms_g: float = 1.5e-4
    ac_coupling_hz: float = 0.5
    read_v_per_g: float | None = None
    calibrator: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if not self.sensitivity_v_per_g > 0:
            raise ValueError(
                f"AccelerometerParams.sensitivity_v_per_g must be > 0, "
                f"got {self.sensitivity_v_per_g!r}"
            )
        if not (self.noise_rms_g >= 0 and self.ac_coupling_hz > 0):
            raise ValueError("AccelerometerParams: noise must be >= 0 and ac_coupling_hz > 0")

    @property
    def volts_per_si(self) -> float:
        return self.sensitivity_v_per_g / STANDARD_GRAVITY

    @property
    def read_volts_per_si(self) -> float:
        return (self.read_v_per_g or self.sensitivity_v_per_g) / STANDARD_GRAVITY


@dataclass(frozen=True)
class VibrometerParams:
    """Polytec OFV-3001 S controller with the OFV-303 head.

    Attributes
    ----------
    velocity_scale : float
        Velocity decoder range, m/s per V (1000 mm/s/V = 1.0).
    displacement_scale : float
        Displacement decoder range, m per V (5120 um/V = 5.12e-3).
    frame : str
        ``"lab"``: the head stands on the floor and sees base plus beam motion;
        ``"table"``: it rides on the shaker table and sees the beam relative to its supports.
    velocity_noise_rms : float
        Velocity output noise, m/s rms (*unverified*).
    read_velocity_scale : float or None
        The velocity scale the DAQ reads the decoder with (the rig file's), when the decoder's
        true scale differs from it.
    target : str
        What the head is aimed at: ``"beam"`` (its centre) or ``"table"`` (the shaker table,
        for the vibrometer's cross-check against the accelerometer; lab frame).
    """

    velocity_scale: float = 1.0
    displacement_scale: float = 5.12e-3
    frame: str = "lab"
    velocity_noise_rms: float = 2e-4
    velocity_limit_v: float = 10.0
    displacement_limit_v: float = 8.0
    staircase_step_v: float = 0.004
    loss_noise_v: float = 0.3
    read_velocity_scale: float | None = None
    target: str = "beam"

    def __post_init__(self) -> None:
        if self.frame not in ("lab", "table"):
            raise ValueError(f"VibrometerParams.frame must be 'lab' or 'table', got {self.frame!r}")
        if not (self.velocity_scale > 0 and self.displacement_scale > 0):
            raise ValueError("VibrometerParams: decoder scales must be > 0")
        if self.target not in ("beam", "table") or (self.target == "table" and
                                                     self.frame != "lab"):
            raise ValueError("VibrometerParams.target must be 'beam', or 'table' in the lab "
                             f"frame; got {self.target!r} ({self.frame} frame)")

    @property
    def velocity_full_scale(self) -> float:
        return self.velocity_limit_v * self.velocity_scale

    @property
    def displacement_full_scale(self) -> float:
        return self.displacement_limit_v * self.displacement_scale

    @property
    def displacement_resolution(self) -> float:
        return self.staircase_step_v * self.displacement_scale


# Layout of the sensor parameter vector handed to the kernel.
(S_ACC_V_PER_SI, S_ACC_NOISE, S_HP_B0, S_HP_A1, S_LAB, S_VEL_SCALE, S_VEL_NOISE, S_VEL_LIMIT,
 S_DISP_SCALE, S_DISP_STEP, S_DISP_LIMIT, S_ADC_RANGE, S_ADC_LSB, S_LOSS_NOISE, S_ACC_READ,
 S_VEL_READ, S_CAL_AMP, S_CAL_W, S_TABLE, S_COUNT) = range(20)


def sensor_vector(
    accel: AccelerometerParams, vib: VibrometerParams, adc: AdcParams, sample_rate_hz: float
) -> np.ndarray:
    p = np.zeros(S_COUNT)
    # analog RC high-pass s / (s + w_c), discretised by the bilinear transform: at the drive
    # frequencies it matches the analog response to better than 1e-6
    half = math.pi * accel.ac_coupling_hz / sample_rate_hz  # w_c T / 2
    p[S_ACC_V_PER_SI] = accel.volts_per_si
    p[S_ACC_NOISE] = accel.noise_rms_g * STANDARD_GRAVITY
    p[S_HP_B0] = 1.0 / (1.0 + half)
    p[S_HP_A1] = (1.0 - half) / (1.0 + half)
    p[S_LAB] = 1.0 if vib.frame == "lab" else 0.0
    p[S_VEL_SCALE] = vib.velocity_scale
    p[S_VEL_NOISE] = vib.velocity_noise_rms
    p[S_VEL_LIMIT] = vib.velocity_limit_v
    p[S_DISP_SCALE] = vib.displacement_scale
    p[S_DISP_STEP] = vib.staircase_step_v
    p[S_DISP_LIMIT] = vib.displacement_limit_v
    p[S_ADC_RANGE] = adc.input_range_v
    p[S_ADC_LSB] = adc.lsb_v
    p[S_LOSS_NOISE] = vib.loss_noise_v
    p[S_ACC_READ] = 1.0 / accel.read_volts_per_si
    p[S_VEL_READ] = vib.read_velocity_scale or vib.velocity_scale
    if accel.calibrator is not None:
        p[S_CAL_AMP] = accel.calibrator[0]
        p[S_CAL_W] = 2.0 * math.pi * accel.calibrator[1] / sample_rate_hz
    p[S_TABLE] = 1.0 if vib.target == "table" else 0.0
    return p


def full_scales(accel: AccelerometerParams, vib: VibrometerParams, adc: AdcParams):
    """Largest deliverable magnitude per channel, SI: the smaller of sensor and ADC limits."""
    acc = adc.input_range_v / accel.volts_per_si
    vel = min(vib.velocity_limit_v, adc.input_range_v) * vib.velocity_scale
    disp = min(vib.displacement_limit_v, adc.input_range_v) * vib.displacement_scale
    return acc, vel, disp


#: Sensor kernel state: high-pass previous input and output, held displacement volts,
#: displacement at the decoder's reset (m). The fringe counter only counts from its reset.
SS_HP_IN, SS_HP_OUT, SS_DISPLACEMENT_HELD, SS_DISPLACEMENT_ZERO, SS_CAL_N = range(5)
SENSOR_STATE = 5


@njit(cache=True)
def _adc(v, rng, lsb):
    over = False
    top = rng - lsb
    if v > top:
        v = top
        over = True
    elif v < -top:
        v = -top
        over = True
    return math.floor(v / lsb + 0.5) * lsb, over


@njit(cache=True)
def sense(phys, noise, p, st, faults, out, flags):
    """Turn plant states into ADC readings in engineering units.

    Parameters
    ----------
    phys : (5, n) base acceleration, base velocity, base displacement, beam g_hat, beam g_hat_t
    noise : (2, n) standard normal draws (accelerometer, velocity)
    p : sensor vector (``sensor_vector``)
    st : (SENSOR_STATE,) carried across blocks
    faults : int, OR of FAULT_* active during this block
    out : (3, n) written
    flags : (3, n) uint8, per sample: FLAG_OVERRANGE (1) | FLAG_FAULT (2)
    """
    n = phys.shape[1]
    rng = p[S_ADC_RANGE]
    lsb = p[S_ADC_LSB]
    acc_open = (faults & FAULT_ACCEL_OPEN) != 0
    vib_loss = (faults & FAULT_VIBROMETER_LOSS) != 0
    f_acc = np.uint8(2) if acc_open else np.uint8(0)
    f_vib = np.uint8(2) if vib_loss else np.uint8(0)
    acc_v = p[S_ACC_V_PER_SI]
    inv_acc_v = p[S_ACC_READ]
    cal = p[S_CAL_AMP]
    table = p[S_TABLE] > 0.5
    vel_scale = p[S_VEL_SCALE]
    inv_vel_scale = 1.0 / vel_scale
    vel_noise_v = p[S_VEL_NOISE] * inv_vel_scale
    disp_scale = p[S_DISP_SCALE]
    step = p[S_DISP_STEP]
    inv_disp_step = 1.0 / (disp_scale * step)
    lab = p[S_LAB] > 0.5
    for k in range(n):
        fa = f_acc
        fv = f_vib
        fd = f_vib
        # accelerometer: noise at the sensor, AC coupling, ADC
        a_src = phys[OUT_BASE_A, k]
        if cal > 0.0:  # on the handheld calibrator instead of the table
            a_src = cal * math.cos(p[S_CAL_W] * st[SS_CAL_N])
            st[SS_CAL_N] += 1.0
        a_in = a_src + p[S_ACC_NOISE] * noise[0, k]
        hp = p[S_HP_A1] * st[SS_HP_OUT] + p[S_HP_B0] * (a_in - st[SS_HP_IN])
        if abs(hp) < 1e-200:  # no subnormals in a noise-free decay: they are 100x slower
            hp = 0.0
        st[SS_HP_IN] = a_in
        st[SS_HP_OUT] = hp
        v_acc = 0.0 if acc_open else hp * acc_v
        q, over = _adc(v_acc, rng, lsb)
        if over:
            fa |= 1
        out[ROW_ACC, k] = q * inv_acc_v
        # vibrometer velocity decoder
        vel = phys[OUT_BEAM_V, k]
        disp = phys[OUT_BEAM_X, k]
        if table:  # the head aimed at the table: its motion alone
            vel = 0.0
            disp = st[SS_DISPLACEMENT_ZERO]
        if lab:
            vel += phys[OUT_BASE_V, k]
            disp += phys[OUT_BASE_X, k]
        disp -= st[SS_DISPLACEMENT_ZERO]
        if vib_loss:
            v_vel = p[S_LOSS_NOISE] * noise[1, k]
        else:
            v_vel = vel * inv_vel_scale + vel_noise_v * noise[1, k]
        lim = p[S_VEL_LIMIT]
        if v_vel > lim:
            v_vel = lim
            fv |= 1
        elif v_vel < -lim:
            v_vel = -lim
            fv |= 1
        q, over = _adc(v_vel, rng, lsb)
        if over:
            fv |= 1
        out[ROW_VEL, k] = q * p[S_VEL_READ]
        # displacement decoder: fringe counter staircase; holds while the signal is lost
        if not vib_loss:
            v_d = math.floor(disp * inv_disp_step + 0.5) * step
            lim = p[S_DISP_LIMIT]
            if v_d > lim:
                v_d = lim
                fd |= 1
            elif v_d < -lim:
                v_d = -lim
                fd |= 1
            st[SS_DISPLACEMENT_HELD] = v_d
        q, over = _adc(st[SS_DISPLACEMENT_HELD], rng, lsb)
        if over:
            fd |= 1
        out[ROW_DISP, k] = q * disp_scale
        flags[ROW_ACC, k] = fa
        flags[ROW_VEL, k] = fv
        flags[ROW_DISP, k] = fd
