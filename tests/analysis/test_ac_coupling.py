"""The accelerometer's AC coupling taken out of its readings (``analysis.steady``), for an
AC-coupled channel and a DC-coupled one (a rig file's ``ac_coupling: 0 Hz``, the default),
against the closed forms of a first-order high-pass and of a sine's integrals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from analysis.steady import ac_coupling_response, base_acceleration_amplitude, base_motion

RATE, F, A = 4096.0, 16.0, 2.0


def _accel():
    t = np.arange(8192) / RATE
    return A * np.cos(2 * math.pi * F * t + 0.3)


def test_the_coupling_is_a_first_order_high_pass_and_nothing_at_0_hz():
    fc = 0.5
    r = ac_coupling_response(F, fc)
    assert abs(r) == pytest.approx(1 / math.sqrt(1 + (fc / F) ** 2), rel=1e-12)
    assert np.angle(r) == pytest.approx(math.atan(fc / F), rel=1e-12)
    for corner in (0.0, None):
        assert ac_coupling_response(F, corner) == 1
        np.testing.assert_array_equal(ac_coupling_response(np.array([1.0, F]), corner), 1)


@pytest.mark.parametrize("corner", [0.0, None])
def test_a_dc_coupled_accelerometer_reads_as_measured(corner):
    """A DC-coupled channel's amplitude is the sine's; it was NaN (a division by the response
    of a 0 Hz corner) where the caller did not test for the corner itself."""
    assert base_acceleration_amplitude(_accel(), RATE, F, ac_coupling_hz=corner) == \
        pytest.approx(A, rel=1e-9)
    vel, disp = base_motion(_accel(), RATE, F, ac_coupling_hz=corner)
    w = 2 * math.pi * F
    assert np.max(np.abs(vel)) == pytest.approx(A / w, rel=1e-4)
    assert np.max(np.abs(disp)) == pytest.approx(A / w**2, rel=1e-4)


def test_an_ac_coupled_accelerometers_gain_is_taken_out():
    fc = 0.5
    measured = abs(ac_coupling_response(F, fc)) * _accel()
    assert base_acceleration_amplitude(measured, RATE, F, ac_coupling_hz=fc) == \
        pytest.approx(A, rel=1e-9)


def test_a_level_sweep_from_a_dc_coupled_accelerometer_has_its_excitation():
    """The sweep's windows (analysis.sweep) with a 0 Hz corner: the modal force is the
    participation times the base acceleration's amplitude, here a closed-form ramp."""
    from analysis.sweep import sweep_curve

    n = int(20 * RATE)
    t = np.arange(n) / RATE
    amp = 1.0 + 0.1 * t  # m/s^2, a slow ramp up
    w = 2 * math.pi * F
    accel = amp * np.cos(w * t)
    vel = np.zeros(n)  # a lab-frame vibrometer reading nothing: the beam moves with the base
    curve = sweep_curve(accel, vel, np.zeros(n), RATE, F, 0.01, frame="lab", ac_coupling_hz=0.0)
    assert np.all(np.isfinite(curve.excitation))
    np.testing.assert_allclose(curve.base_acceleration, 1.0 + 0.1 * curve.time_s, rtol=2e-3)
    np.testing.assert_allclose(curve.excitation, 0.01 * curve.base_acceleration, rtol=1e-12)
