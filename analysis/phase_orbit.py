"""The exact periodic orbit of eq 4.10 at a given excitation and phase: the frequency is the
unknown (what a phase-locked test measures; at -90 deg, the backbone's phase resonance).

Unknowns: the start ``(g, g')`` at drive phase 0 and the frequency ``omega``. Equations: the
orbit closes after one period (``P(x) - x = 0``, :class:`analysis.periodic_map.PeriodMap`) and
the displacement's fundamental lags the modal force by the target:
``Im(G1 e^(-j (phi + pi))) = 0`` with ``Re(...) > 0``, where ``G1`` is the first Fourier
coefficient of ``g`` over the period and the force is ``-|z| cos(omega tau)`` (A8's sign).
Newton's method from a start near the orbit (a measured point); the phase row's derivatives by
central differences, the orbit's from the map's variational equations. The orbit's Floquet
multipliers say whether a fixed-frequency test could hold it.
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass

import numpy as np

from analysis.periodic_map import PeriodMap
from analysis.theory import Model
from sim.motor import MotorParams

#: Samples per period for the fundamental's phase.
SAMPLES = 256
#: Newton stops when every residual is below this (non-dimensional).
TOLERANCE = 1e-10


@dataclass(frozen=True)
class PhaseOrbit:
    frequency_hz: float
    velocity_amplitude: float  # m/s, fundamental, beam relative to its supports
    displacement_amplitude: float  # m, fundamental
    phase: float  # rad, the displacement's against the modal force (the target, met)
    stable: bool  # under a fixed frequency (Floquet multipliers inside the unit circle)
    converged: bool


def _fundamental(pm: PeriodMap, x: np.ndarray, omega: float) -> complex:
    g, _ = pm.sample(x, omega, SAMPLES)
    k = np.arange(SAMPLES)
    return complex(2.0 / SAMPLES * np.sum(g * np.exp(-2j * math.pi * k / SAMPLES)))


def phase_orbit(motor: MotorParams, force: float, phase: float, frequency_hz: float,
                displacement: complex) -> PhaseOrbit:
    """The orbit at modal force ``force`` (N) whose displacement lags the force by ``-phase``
    (rad), from a start near it: the frequency ``frequency_hz`` and the displacement phasor
    ``displacement`` (m, relative to the force's phase) measured there."""
    model = Model.of(motor)
    z = motor.z_from_force(force)
    pm = PeriodMap(model, "omega", z)
    omega = motor.omega_from_hz(frequency_hz)
    gph = -displacement / motor.length  # the equation's force is -|z|: G = -X / L in its phase
    x = np.array([gph.real, (1j * omega * gph).real])
    turn = cmath.exp(-1j * (phase + math.pi))
    converged = False
    for _ in range(40):
        res, mono, dw = pm.evaluate(x, omega)
        g1 = _fundamental(pm, x, omega)
        c = (g1 * turn).imag
        r = np.array([res[0], res[1], c])
        if np.max(np.abs(r)) < TOLERANCE:
            converged = True
            break
        jac = np.zeros((3, 3))
        jac[:2, :2] = mono - np.eye(2)
        jac[:2, 2] = dw
        for j in range(3):
            h = 1e-7 * max(1.0, abs(x[j]) if j < 2 else omega)
            xp, xm, wp, wm = x.copy(), x.copy(), omega, omega
            if j < 2:
                xp[j] += h
                xm[j] -= h
            else:
                wp, wm = omega + h, omega - h
            jac[2, j] = ((_fundamental(pm, xp, wp) * turn).imag -
                         (_fundamental(pm, xm, wm) * turn).imag) / (2 * h)
        try:
            step = np.linalg.solve(jac, -r)
        except np.linalg.LinAlgError:
            break
        scale = min(1.0, 0.2 * omega / max(abs(step[2]), 1e-300))  # at most 20% in frequency
        x = x + scale * step[:2]
        omega = omega + scale * step[2]
        if not omega > 0:
            break
    _, mono, _ = pm.evaluate(x, omega)
    g1 = _fundamental(pm, x, omega)
    converged = converged and (g1 * turn).real > 0
    mu = np.abs(np.linalg.eigvals(mono))
    f = omega * motor.omega0 / (2 * math.pi)
    return PhaseOrbit(frequency_hz=f,
                      velocity_amplitude=motor.length * omega * motor.omega0 * abs(g1),
                      displacement_amplitude=motor.length * abs(g1),
                      phase=cmath.phase(-g1), stable=bool(np.all(mu < 1.0)),
                      converged=converged)
