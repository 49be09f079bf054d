"""The phase loop's design (rig/control/lock_design.py) against independent references: the
plant's unstable pole against the Floquet multiplier of the orbit that scipy's shooting finds on
the middle branch, and the designed gains against a time-domain simulation of the loop with its
exact delay (the design itself uses a Pade approximant)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rig.control.lock_design import design, plant_c, stretch, unstable_pole
from sim.motor import MotorParams
from tests.rig.shooting import guess_of, shoot

MOTOR = MotorParams(spring_stiffness=2370e3)
TAU = 2 / (MOTOR.eta * MOTOR.omega0)


def _stretch(force: float) -> float:
    m = MOTOR
    return stretch(m.linear_coefficient, m.cubic_coefficient, m.eta, m.eta_a, m.omega0,
                   float(m.z_from_force(force)))


def test_a_linear_mode_has_the_plant_of_a_lag_and_a_beat():
    h = 1 / TAU
    for deg in (-10, -45, -90, -135, -170):
        phi = math.radians(deg)
        assert plant_c(phi, TAU, 0.0) == pytest.approx(-(h / math.tan(phi)) ** 2, abs=1e-9)
        assert unstable_pole(phi, TAU, 0.0) == 0.0


@pytest.mark.filterwarnings("ignore:The iteration is not making good progress")
@pytest.mark.parametrize("f_hz, v_mm_s, phase_deg", [(51.52, 72.8, -130.0),
                                                     (51.86, 82.1, -120.0)])
def test_the_unstable_pole_is_the_floquet_multipliers_within_the_slow_flows_error(
        f_hz, v_mm_s, phase_deg):
    # a guess on the middle branch at 5 mN (Newton finds the orbit; its multiplier says which)
    x = v_mm_s * 1e-3 / (2 * math.pi * f_hz)
    orbit = shoot(MOTOR, 5e-3, f_hz, guess_of(MOTOR, x, math.radians(phase_deg), f_hz))
    assert orbit.multiplier > 1.0  # the middle branch: unstable at a fixed frequency
    floquet = math.log(orbit.multiplier) * f_hz  # 1/s
    predicted = unstable_pole(orbit.phase, TAU, _stretch(5e-3))
    # the one-term slow flow without the air damping overstates the pole, by less than a third
    assert floquet <= predicted <= 1.35 * floquet


def _loop(c: float, g, seconds: float, dt: float = 2e-4) -> np.ndarray:
    """The linear slow flow (lag y, amplitude-like x) under the PI loop with the exact delay:
    ``x' = -h x + y``, ``y' = u - h y + c x`` (so ``y = (s + h) / ((s + h)^2 - c) u``),
    ``u = -Kc (y_d + int y_d / Ti)`` with ``y_d`` delayed by ``theta``; from y = 0.1 rad."""
    h = 1 / g.mode_time_s
    kc = g.kp_hz_per_rad * 2 * math.pi
    lag = round(g.delay_s / dt)
    n = round(seconds / dt)
    ys = np.zeros(n + lag)
    x, y, integ = 0.0, 0.1, 0.0
    for k in range(n):
        yd = ys[k]  # what the loop sees: y a delay ago (zero before the start)
        integ += yd * dt
        u = -kc * (yd + integ / g.ti_s)
        x, y = x + dt * (-h * x + y), y + dt * (u - h * y + c * x)
        ys[k + lag] = y
    return ys[lag:]


@pytest.mark.parametrize("phase_deg", [-90.0, -130.0, -10.0])
def test_the_designed_loop_holds_the_plant_with_its_exact_delay(phase_deg):
    phi = math.radians(phase_deg)
    s = _stretch(5e-3)
    g = design(TAU, 0.067, phi, s)
    assert g.decay_per_s > 0
    c = plant_c(phi, TAU, s)
    seconds = 10 / g.decay_per_s
    y = _loop(c, g, seconds)
    assert np.max(np.abs(y[-len(y) // 5:])) < 0.01 * 0.1  # decayed (exp(-8) would be 3e-4)
    if unstable_pole(phi, TAU, s) > 0:  # the same plant at a fixed frequency runs away
        fixed = _loop(c, type(g)(1e-12, 1.0, g.delay_s, g.mode_time_s), 2.0)
        assert abs(fixed[-1]) > 1.0


def test_a_loop_too_slow_for_the_branch_is_said_to_be():
    phi = math.radians(-130.0)
    assert design(TAU, 0.311, phi, _stretch(5e-3)).decay_per_s <= 0  # the default rig's delay
    assert design(TAU, 0.311, math.radians(-90.0), _stretch(5e-3)).decay_per_s > 0
