"""Independent references for the tests: eq 4.10 written out again and integrated by scipy.

Nothing here calls the simulator's kernels; coefficients come from ``MotorParams``, whose
Appendix A values are themselves checked against the paper in ``tests/sim/test_motor.py``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp


def eq410(tau, y, eta, eta_a, a, b, z, omega):
    g, gp = y
    return [gp, z * math.cos(omega * tau) - eta * gp - eta_a * gp * abs(gp) - a * g - b * g**3]


def integrate_eq410(motor, frequency_hz, modal_force, t_end_s, y0=(0.0, 0.0), rtol=1e-9):
    """Dense solution of eq 4.10 (non-dimensional) with the sign of A8, from state y0."""
    c = motor.coefficients()
    omega = motor.omega_from_hz(frequency_hz)
    z = -motor.z_from_force(modal_force)
    return solve_ivp(
        eq410, (0.0, t_end_s * motor.omega0), list(y0),
        args=(c.eta, c.eta_a, c.a, c.b, z, omega),
        method="DOP853", rtol=rtol, atol=rtol * 1e-3, dense_output=True,
    )


@dataclass(frozen=True)
class Reference:
    """Steady state of eq 4.10 reached from one start.

    velocity : fundamental-harmonic velocity amplitude, m/s (plain DFT over whole periods of
        the dense solution: a different method from the simulator's least-squares fit)
    offset : mean displacement, m
    strobe_spread : peak-to-peak of g sampled once per drive period (0 for a periodic orbit)
    orbit_displacement, orbit_velocity : a point of the attractor at a whole number of drive
        periods, physical units, so a run started there with the drive at phase 0 is on it
    """

    velocity: float
    offset: float
    strobe_spread: float
    orbit_displacement: float
    orbit_velocity: float
    harmonic3: float = 0.0  # third-harmonic velocity amplitude over the fundamental


@functools.lru_cache(maxsize=64)
def reference(motor, frequency_hz, modal_force, y0=(0.0, 0.0), *, t_end_s=16.0, cycles=32):
    omega = motor.omega_from_hz(frequency_hz)
    period = 2 * math.pi / omega
    n_periods = math.floor(t_end_s * motor.omega0 / period)
    tau_end = n_periods * period
    sol = integrate_eq410(motor, frequency_hz, modal_force, tau_end / motor.omega0, y0)
    tau = np.linspace(tau_end - cycles * period, tau_end, cycles * 64, endpoint=False)
    g, gp = sol.sol(tau)
    c1 = 2.0 / tau.size * np.sum(gp * np.exp(-1j * omega * tau))
    c3 = 2.0 / tau.size * np.sum(gp * np.exp(-3j * omega * tau))
    strobe = sol.sol(tau_end - np.arange(cycles) * period)
    g_end, gp_end = sol.sol(tau_end)
    return Reference(
        velocity=motor.velocity(abs(c1)),
        offset=float(np.mean(g)) * motor.length,
        strobe_spread=float(np.ptp(strobe[0])),
        orbit_displacement=float(motor.displacement(g_end)),
        orbit_velocity=float(motor.velocity(gp_end)),
        harmonic3=float(abs(c3) / max(abs(c1), 1e-300)),
    )


def _variational(tau, y, eta, eta_a, a, b, z, omega):
    g, gp = y[0], y[1]
    j21 = -(a + 3.0 * b * g * g)
    j22 = -(eta + 2.0 * eta_a * abs(gp))
    m = y[2:].reshape(2, 2)
    dm = np.array([[m[1, 0], m[1, 1]], [j21 * m[0, 0] + j22 * m[1, 0],
                                        j21 * m[0, 1] + j22 * m[1, 1]]])
    return [*eq410(tau, y[:2], eta, eta_a, a, b, z, omega), *dm.ravel()]


def period_map_reference(motor, frequency_hz, modal_force, state, periods=1):
    """(end state, monodromy matrix) of eq 4.10 over whole drive periods from a physical
    state (m, m/s) at drive phase 0, with A8's sign: DOP853 on the variational equations."""
    c = motor.coefficients()
    omega = motor.omega_from_hz(frequency_hz)
    z = -motor.z_from_force(modal_force)
    g0, gp0 = motor.nondim_state(*state)
    sol = solve_ivp(_variational, (0.0, 2 * math.pi * periods / omega),
                    [g0, gp0, 1.0, 0.0, 0.0, 1.0], args=(c.eta, c.eta_a, c.a, c.b, z, omega),
                    method="DOP853", rtol=1e-11, atol=1e-14)
    y = sol.y[:, -1]
    return np.array([y[0], y[1]]), y[2:].reshape(2, 2), np.array([g0, gp0])


def settle(motor, frequency_hz, modal_force, state, periods, *, cycles=8, rtol=1e-9):
    """Integrate ``periods`` drive periods from a physical state and measure the last
    ``cycles``: (fundamental velocity amplitude m/s, mean displacement m, distance in g
    between the last two strobes at phase 0)."""
    omega = motor.omega_from_hz(frequency_hz)
    period = 2 * math.pi / omega
    tau_end = periods * period
    sol = integrate_eq410(motor, frequency_hz, modal_force, tau_end / motor.omega0,
                          motor.nondim_state(*state), rtol=rtol)
    tau = np.linspace(tau_end - cycles * period, tau_end, cycles * 128, endpoint=False)
    g, gp = sol.sol(tau)
    c1 = 2.0 / tau.size * np.sum(gp * np.exp(-1j * omega * tau))
    a, b = sol.sol(tau_end), sol.sol(tau_end - period)
    return motor.velocity(abs(c1)), float(np.mean(g)) * motor.length, float(np.hypot(*(a - b)))
