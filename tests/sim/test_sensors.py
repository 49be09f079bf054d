"""Sensors and ADC: what they report for known inputs, fed straight into the sensor kernel."""

import math

import numpy as np
import pytest

from analysis.harmonics import fit_harmonics
from sim.adc import AdcParams, RateError
from sim.sensors import (
    FAULT_ACCEL_OPEN,
    FAULT_VIBROMETER_LOSS,
    SENSOR_STATE,
    STANDARD_GRAVITY,
    AccelerometerParams,
    VibrometerParams,
    sense,
    sensor_vector,
)

RATE = 4096.0


def read(phys, accel=None, vib=None, adc=None, faults=0, seed=1):
    accel = accel or AccelerometerParams()
    vib = vib or VibrometerParams()
    adc = adc or AdcParams()
    p = sensor_vector(accel, vib, adc, RATE)
    n = phys.shape[1]
    out = np.empty((3, n))
    flags = np.zeros((3, n), dtype=np.uint8)
    noise = np.random.default_rng(seed).standard_normal((2, n))
    sense(phys, noise, p, np.zeros(SENSOR_STATE), faults, out, flags)
    return out, np.bitwise_or.reduce(flags, axis=1)


def sine_phys(n, base_acc=0.0, beam_vel=0.0, beam_disp=0.0, f=16.0):
    t = np.arange(n) / RATE
    w = 2 * math.pi * f
    phys = np.zeros((5, n))
    phys[0] = base_acc * np.cos(w * t)
    phys[1] = base_acc / w * np.sin(w * t)
    phys[2] = -base_acc / w**2 * np.cos(w * t)
    phys[3] = beam_disp * np.cos(w * t)
    phys[4] = beam_vel * np.cos(w * t)
    return phys


def test_accelerometer_reads_known_base_motion_within_its_noise():
    n = 6 * 4096  # the AC coupling's start-up transient (RC = 0.32 s) is gone after 5 s
    accel = AccelerometerParams()
    out, flags = read(sine_phys(n, base_acc=0.5 * STANDARD_GRAVITY), accel=accel)
    fit = fit_harmonics(out[0][n - 4096:], RATE, 16.0, first_index=n - 4096)
    # AC coupling: first-order high-pass at 0.5 Hz, |H| at 16 Hz in closed form
    h = 1 / math.sqrt(1 + (accel.ac_coupling_hz / 16.0) ** 2)
    expected = 0.5 * STANDARD_GRAVITY * h
    # amplitude error of a fit to white noise: sigma * sqrt(2 / N)
    sigma = accel.noise_rms_g * STANDARD_GRAVITY
    assert fit.amplitude == pytest.approx(expected, abs=5 * sigma * math.sqrt(2 / 4096) + 1e-4)
    resid = out[0][n - 4096:] - (fit.offset + fit.amplitude * np.cos(
        2 * math.pi * 16 * np.arange(n - 4096, n) / RATE + fit.phase))
    assert np.std(resid) == pytest.approx(sigma, rel=0.1)
    assert flags[0] == 0


def test_open_accelerometer_cable_reads_zero_and_is_flagged():
    out, flags = read(sine_phys(512, base_acc=5.0), faults=FAULT_ACCEL_OPEN)
    assert np.all(out[0] == 0.0)
    assert flags[0] & 2 and not flags[1] & 2


def test_vibrometer_clips_at_its_range_and_flags_overrange():
    vib = VibrometerParams(velocity_scale=0.125, frame="table")  # 125 mm/s/V: +-1.25 m/s
    adc = AdcParams(input_range_v=10.0)
    out, flags = read(sine_phys(2048, beam_vel=2.0), vib=vib, adc=adc)
    assert np.max(out[1]) == pytest.approx(1.25, rel=1e-4)
    assert np.min(out[1]) == pytest.approx(-1.25, rel=1e-4)
    assert flags[1] & 1
    ok, flags_ok = read(sine_phys(2048, beam_vel=1.0), vib=vib, adc=adc)
    assert not flags_ok[1] & 1 and np.max(ok[1]) < 1.25


def test_adc_range_clips_before_the_decoder_does():
    # NI 9234-like +-5 V input behind a +-10 V vibrometer output: full scale is 5 V x scale
    vib = VibrometerParams(velocity_scale=0.125, frame="table")
    out, flags = read(sine_phys(2048, beam_vel=1.0), vib=vib, adc=AdcParams(input_range_v=5.0))
    assert np.max(out[1]) == pytest.approx(0.625, rel=1e-3)
    assert flags[1] & 1


def test_displacement_is_a_4_millivolt_staircase():
    vib = VibrometerParams(displacement_scale=20e-6, frame="table")  # 20 um/V
    out, _ = read(sine_phys(4096, beam_disp=50e-6), vib=vib, adc=AdcParams(bits=24))
    step = 0.004 * 20e-6  # 80 nm: lambda/8 of the He-Ne laser
    levels = out[2] / step
    assert np.allclose(levels, np.round(levels), atol=0.01)
    assert np.max(out[2]) == pytest.approx(50e-6, abs=step)


def test_lab_frame_sees_base_plus_beam():
    n = 4096
    vib_lab = VibrometerParams(frame="lab", velocity_noise_rms=0.0)
    vib_tab = VibrometerParams(frame="table", velocity_noise_rms=0.0)
    phys = sine_phys(n, base_acc=5.0, beam_vel=0.1)
    lab, _ = read(phys, vib=vib_lab)
    tab, _ = read(phys, vib=vib_tab)
    base_v = phys[1]
    assert np.max(np.abs(lab[1] - tab[1] - base_v)) < 1e-5


def test_vibrometer_signal_loss_is_noise_and_flagged():
    out, flags = read(sine_phys(1024, beam_vel=0.1, beam_disp=1e-3), faults=FAULT_VIBROMETER_LOSS)
    assert flags[1] & 2 and flags[2] & 2
    fit = fit_harmonics(out[1], RATE, 16.0)
    assert fit.amplitude < 0.05  # the 0.1 m/s sine is gone
    assert np.ptp(out[2]) == 0.0  # the fringe counter holds


def test_quantisation_of_a_16_bit_adc():
    adc = AdcParams.x_series()
    vib = VibrometerParams(frame="table", velocity_noise_rms=0.0)
    out, _ = read(sine_phys(1024, beam_vel=0.5), vib=vib, adc=adc)
    volts = out[1] / vib.velocity_scale
    lsb = 20.0 / 2**16
    assert np.allclose(volts / lsb, np.round(volts / lsb), atol=1e-6)


@pytest.mark.parametrize(
    ("adc", "requested", "actual"),
    [
        (AdcParams.ni9234(), 4096.0, 51200 / 12),  # 4266.67 S/s
        (AdcParams.ni9234(), 51200.0, 51200.0),
        (AdcParams.ni9234(), 2000.0, 51200 / 25),
        (AdcParams.x_series(), 4096.0, 4096.0),
    ],
)
def test_sample_rate_coercion(adc, requested, actual):
    assert adc.coerce_rate(requested) == pytest.approx(actual, rel=1e-12)


def test_rates_out_of_reach():
    with pytest.raises(RateError, match="below"):
        AdcParams.ni9234().coerce_rate(1000.0)
    with pytest.raises(RateError, match="above"):
        AdcParams.ni9234().coerce_rate(60e3)
