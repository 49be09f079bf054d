"""Supported mass and mass-specific aerodynamic power of a hovering flapper (eqs 5.1-5.2).

Ellington's relations as the paper writes them::

    m = 0.387 Phi^2 n^2 R^4 C_L / Lambda                                  (5.1)
    P = 14.0 n R (Phi C_L / Lambda)^(1/2) + 18.2 Phi n R (C_Dpro / C_L)    (5.2)
    C_Dpro = 7 Re^(-1/2),  Re = 4 Phi n R^2 / (nu Lambda)

with n the wingbeat frequency (Hz), R the wing length (m), m in kg and P in W/kg.

Our reading of Phi: the paper defines ``Phi = |g_hat| / L_b``, "peak-to-peak wingbeat
amplitude in radians". We take |g_hat| as the peak-to-peak excursion of the beam centre, so
for a response of fundamental amplitude g1 (non-dimensional) ``Phi = 2 g1``: the wing, hinged
at the support with lever arm L_b, sweeps an angle of about g_hat / L_b. An asymmetric
response's offset tilts the stroke and does not enlarge it. No single reading of Phi and R
reproduces the masses of Fig. 8 (the paper's own numbers disagree): the equations are
implemented as written and no constant is tuned to match the figure.

Section 5.2's parameters: nu = 15.68e-6 m^2/s, R = 4 L_b, Lambda = 7, C_L = 2.5, and the motor
damping eta = 0.24 instead of the experimental 0.04.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

NU_AIR = 15.68e-6
ASPECT_RATIO = 7.0
LIFT_COEFFICIENT = 2.5
WING_LENGTH_PER_BEAM = 4.0
SECTION_5_2_ETA = 0.24


@dataclass(frozen=True)
class Wing:
    """Wing and air of section 5.2 (wing length given directly, m)."""

    length: float
    aspect_ratio: float = ASPECT_RATIO
    lift_coefficient: float = LIFT_COEFFICIENT
    kinematic_viscosity: float = NU_AIR

    @classmethod
    def of_beam(cls, beam_length: float) -> Wing:
        return cls(length=WING_LENGTH_PER_BEAM * beam_length)


def stroke_angle(g1) -> np.ndarray:
    """Phi (rad, peak-to-peak) from the fundamental non-dimensional amplitude (our reading)."""
    return 2.0 * np.asarray(g1, dtype=float)


def reynolds(phi, n_hz, wing: Wing) -> np.ndarray:
    return 4.0 * phi * n_hz * wing.length**2 / (wing.kinematic_viscosity * wing.aspect_ratio)


def supported_mass(phi, n_hz, wing: Wing) -> np.ndarray:
    """Eq 5.1: mass (kg) a hovering flapper of stroke Phi at n Hz can support."""
    phi = np.asarray(phi, dtype=float)
    return 0.387 * phi**2 * np.asarray(n_hz) ** 2 * wing.length**4 * wing.lift_coefficient / (
        wing.aspect_ratio
    )


def specific_power(phi, n_hz, wing: Wing) -> np.ndarray:
    """Eq 5.2: mass-specific aerodynamic power (W/kg), induced plus profile."""
    phi = np.asarray(phi, dtype=float)
    n_hz = np.asarray(n_hz, dtype=float)
    re = reynolds(phi, n_hz, wing)
    c_dpro = 7.0 / np.sqrt(re)
    induced = 14.0 * n_hz * wing.length * np.sqrt(phi * wing.lift_coefficient / wing.aspect_ratio)
    profile = 18.2 * phi * n_hz * wing.length * c_dpro / wing.lift_coefficient
    return induced + profile


@dataclass(frozen=True)
class AeroCurve:
    """Supported mass and specific power against flapping frequency for one motor."""

    label: str
    frequency_hz: np.ndarray
    mass: np.ndarray  # kg, nan where no stable response
    power: np.ndarray  # W/kg
    symmetric: np.ndarray  # bool


def aero_curves(motors, labels, modal_force: float, frequency_hz: np.ndarray,
                wing: Wing) -> list[AeroCurve]:
    """Fig. 8: for each motor, the largest stable one-term response at each frequency under
    the modal force, as supported mass (eq 5.1) and specific power (eq 5.2)."""
    from analysis.theory import SYMMETRIC, Model, solve

    out = []
    for motor, label in zip(motors, labels, strict=True):
        m = Model.of(motor)
        omega = np.array([motor.omega_from_hz(f) for f in frequency_hz])
        sol = solve(m, np.full(omega.size, motor.z_from_force(modal_force)), omega)
        g1 = np.full(omega.size, np.nan)
        sym = np.zeros(omega.size, bool)
        for lev, amp, kind, st in zip(sol.level, sol.g1, sol.kind, sol.stable, strict=True):
            if st and not amp <= g1[lev]:
                g1[lev] = amp
                sym[lev] = kind == SYMMETRIC
        phi = stroke_angle(g1)
        out.append(AeroCurve(label, np.asarray(frequency_hz), supported_mass(phi, frequency_hz,
                             wing), specific_power(phi, frequency_hz, wing), sym))
    return out
