"""Convergence of the compiled fixed-step plant integrator against scipy's DOP853.

The reference integrates the same coupled shaker/beam equations, written out again here from
the docstrings of ``sim.shaker`` and ``sim.motor``, interval by interval with the drive held.
"""

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from sim.motor import paper_motor
from sim.plant import STATE_SIZE, advance, plant_vector
from sim.shaker import ShakerParams

RATE = 4096.0


def reference_final_state(motor, shaker, drive, x0):
    """DOP853 at tight tolerance over each held drive sample.

    The amplifier output relaxes exponentially towards the held input (first order).
    """
    mt = shaker.moving_mass(motor.rigid_mass)
    ks, cs = shaker.suspension(motor.rigid_mass)
    m, p = motor.modal_mass, motor.participation
    c = motor.eta * m * motor.omega0
    ca = motor.eta_a * m / motor.length
    k1 = motor.modal_stiffness * motor.linear_coefficient
    k3 = motor.modal_stiffness * motor.cubic_coefficient / motor.length**2
    mass = np.array([[mt, p], [p, m]])

    tau = 1.0 / (2 * math.pi * shaker.amplifier_bandwidth_hz)

    def f(t, y, u, y_amp0, t0):
        x, v, g, gd = y
        y_amp = u + (y_amp0 - u) * math.exp(-(t - t0) / tau)
        force = shaker.force_per_volt * y_amp - cs * v - ks * x
        n = c * gd + ca * gd * abs(gd) + k1 * g + k3 * g**3
        a, gdd = np.linalg.solve(mass, [force, -n])
        return [v, a, gd, gdd]

    y = list(x0)
    dt = 1.0 / RATE
    y_amp = 0.0
    for k, u in enumerate(drive):
        sol = solve_ivp(f, (k * dt, (k + 1) * dt), y, args=(u, y_amp, k * dt),
                        method="DOP853", rtol=1e-12, atol=1e-15)
        y = sol.y[:, -1]
        y_amp = u + (y_amp - u) * math.exp(-dt / tau)
    return np.array(y)


def kernel_final_state(motor, shaker, drive, x0, substeps):
    p = plant_vector(motor, shaker, RATE, substeps)
    state = np.zeros(STATE_SIZE)
    state[:4] = x0
    out = np.empty((5, drive.size))
    advance(state, drive, p, substeps, out)
    return state[:4]


@pytest.mark.slow
def test_rk4_converges_at_fourth_order():
    motor = paper_motor(kappa=0.0053, preload_ratio=1.10)
    shaker = ShakerParams()
    n = 410  # 0.1 s: several cycles of a large cross-well transient
    k = np.arange(n)
    drive = 0.8 * np.cos(2 * math.pi * 26.0 * k / RATE)
    x0 = (0.0, 0.0, -4e-3, 0.3)
    ref = reference_final_state(motor, shaker, drive, x0)
    scale = np.abs(ref) + np.array([1e-6, 1e-4, 1e-6, 1e-4])
    errs = []
    for substeps in (1, 2, 4, 8):
        got = kernel_final_state(motor, shaker, drive, x0, substeps)
        errs.append(float(np.max(np.abs(got - ref) / scale)))
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(3)]
    print("relative errors", errs, "observed orders", orders)
    assert errs[0] < 1e-4  # the default (1 step per sample) is accurate to better than 1e-4
    assert min(orders[:2]) > 3.5  # classical RK4


def test_suspension_resonance_of_the_unloaded_shaker():
    # with no drive, a displaced armature rings at the suspension frequency (closed form
    # for the light damping chosen here), checking the mass/stiffness bookkeeping
    motor = paper_motor(kappa=0.3, preload_ratio=0.0)
    shaker = replace(ShakerParams(), suspension_damping_ratio=0.0)
    p = plant_vector(motor, shaker, RATE, 2)
    state = np.zeros(STATE_SIZE)
    state[0] = 1e-3
    n = int(RATE * 2)
    out = np.empty((5, n))
    advance(state, np.zeros(n), p, 2, out)
    x = out[2]
    crossings = np.nonzero(np.diff(np.sign(x)) > 0)[0]
    f_meas = (len(crossings) - 1) / ((crossings[-1] - crossings[0]) / RATE)
    # the beam's flexible mode (48 Hz) barely loads a 2 Hz motion of a 2.5 kg armature
    assert f_meas == pytest.approx(shaker.suspension_frequency_hz, rel=0.01)
