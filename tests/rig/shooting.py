"""An independent reference for phase-locked points: periodic orbits of eq 4.10 by shooting with
scipy (DOP853 and fsolve), written apart from the product's own continuation and orbits."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

from sim.motor import MotorParams


@dataclass(frozen=True)
class Orbit:
    y0: np.ndarray  # (g, g') at t = 0, the force's phase origin
    phase: float  # rad: the displacement's fundamental against the modal force
    velocity: float  # m/s: the fundamental velocity amplitude
    multiplier: float  # the largest Floquet multiplier's modulus (> 1: unstable)


def shoot(motor: MotorParams, force: float, f_hz: float, guess, *, floquet: bool = True) -> Orbit:
    """The periodic orbit of eq 4.10 at the modal force amplitude ``force`` (N) and ``f_hz``
    nearest ``guess`` (Newton's method does not care whether it is stable); ``floquet=False``
    leaves its multiplier out (nan)."""
    a, b, eta, eta_a = (motor.linear_coefficient, motor.cubic_coefficient, motor.eta,
                        motor.eta_a)
    z = -force / (motor.modal_stiffness * motor.length)
    w = 2 * math.pi * f_hz / motor.omega0
    period = 2 * math.pi / w

    def rhs(t, y):
        g, gp = y
        return [gp, z * math.cos(w * t) - eta * gp - eta_a * gp * abs(gp) - a * g - b * g**3]

    def flow(y0, dense=False):
        return solve_ivp(rhs, (0, period), y0, method="DOP853", rtol=1e-11, atol=1e-14,
                         dense_output=dense)

    y0 = fsolve(lambda y: flow(y).y[:, -1] - y, np.asarray(guess, dtype=float), xtol=1e-12)
    sol = flow(y0, dense=True)
    t = np.linspace(0, period, 512, endpoint=False)
    g1 = 2 * np.mean(sol.sol(t)[0] * np.exp(-1j * w * t)) / np.sign(z)
    mu = math.nan
    if floquet:  # the monodromy matrix by finite differences of the flow
        h = 1e-7 * max(1e-6, float(np.max(np.abs(y0))))
        end = sol.y[:, -1]
        mono = np.column_stack([(flow(y0 + h * e).y[:, -1] - end) / h for e in np.eye(2)])
        mu = float(np.max(np.abs(np.linalg.eigvals(mono))))
    return Orbit(y0, math.atan2(g1.imag, g1.real), motor.length * w * motor.omega0 * abs(g1),
                 mu)


def guess_of(motor: MotorParams, displacement_m: float, phase: float, f_hz: float):
    """The state at t = 0 of a sine of this amplitude and phase against the modal force (the
    force term is ``z cos(w t)`` with ``z < 0``, so the displacement is ``-A cos(w t + phase)``)."""
    amp = displacement_m / motor.length
    w = 2 * math.pi * f_hz / motor.omega0
    return np.array([-amp * math.cos(phase), amp * w * math.sin(phase)])
