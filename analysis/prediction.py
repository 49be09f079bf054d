"""Theory curves in physical units: harmonic balance, checked orbit by orbit by shooting.

Each one-term solution carries two verdicts: the slow flow's and the exact Floquet verdict of
the periodic orbit of eq 4.10 found near it. Where they differ, or where no orbit is found
near the one-term solution, the one-term solution is marked unreliable and the Floquet
verdict is the one shown. Amplitudes are fundamental-harmonic velocity amplitudes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from analysis.theory import ASYMMETRIC, Model, branches_against_excitation, solve
from sim.motor import MotorParams


@dataclass(frozen=True)
class Prediction:
    """One steady solution at one excitation level, physical units."""

    excitation: float  # N, modal force
    velocity_amplitude: float  # m/s, one-term (harmonic balance)
    offset: float  # m
    symmetric: bool
    stable_slow_flow: bool
    orbit_found: bool
    stable: bool  # the Floquet verdict where an orbit was found; with the exact check but no
    # orbit near the one-term solution, False (never called stable); without the check, the
    # slow flow's
    exact_velocity_amplitude: float  # m/s, fundamental of the exact orbit (nan if none)
    loss_of_stability: str  # "stable", "period-doubling", ... or "none"
    reliable: bool  # orbit found and both verdicts agree

    def as_dict(self) -> dict:
        return {
            "excitation_mN": self.excitation * 1e3,
            "velocity_amplitude_mm_s": self.velocity_amplitude * 1e3,
            "offset_mm": self.offset * 1e3,
            "symmetric": self.symmetric,
            "stable": self.stable,
            "stable_one_term": self.stable_slow_flow,
            "orbit_found": self.orbit_found,
            "exact_velocity_amplitude_mm_s": (
                None if np.isnan(self.exact_velocity_amplitude)
                else self.exact_velocity_amplitude * 1e3
            ),
            "loss_of_stability": self.loss_of_stability,
            "one_term_reliable": self.reliable,
        }


def predict_levels(
    motor: MotorParams, frequency_hz: float, forces: np.ndarray, *, exact: bool = True
) -> list[Prediction]:
    """All steady solutions at each modal force (N), sorted by level then amplitude."""
    m = Model.of(motor)
    omega = motor.omega_from_hz(frequency_hz)
    forces = np.atleast_1d(np.asarray(forces, dtype=float))
    sol = solve(m, motor.z_from_force(forces), omega)
    if exact and len(sol):
        from analysis import floquet  # compiled shooting: only for the exact check

        verdict = floquet.check(m, sol)
        found, fstable, mode = verdict.matched, verdict.stable, verdict.orbits.mode
        exact_g1 = np.where(found, verdict.orbits.g1, np.nan)
    else:
        n = len(sol)
        found = np.zeros(n, bool)
        fstable = sol.stable
        mode = np.array(["none"] * n, dtype=object)
        exact_g1 = np.full(n, np.nan)
    out = []
    for i in range(len(sol)):
        # checked and no exact orbit nearby: not a response anyone should expect
        stable = bool(fstable[i]) if found[i] else bool(sol.stable[i]) and not exact
        out.append(Prediction(
            excitation=float(forces[sol.level[i]]),
            velocity_amplitude=float(motor.velocity_amplitude(sol.g1[i], frequency_hz)),
            offset=float(motor.displacement(sol.g0[i])),
            symmetric=bool(sol.kind[i] != ASYMMETRIC),
            stable_slow_flow=bool(sol.stable[i]),
            orbit_found=bool(found[i]),
            stable=stable,
            exact_velocity_amplitude=float(motor.velocity_amplitude(exact_g1[i], frequency_hz)),
            loss_of_stability=str(mode[i]),
            reliable=bool(found[i] and fstable[i] == sol.stable[i]),
        ))
    return out


@dataclass(frozen=True)
class CurveBranch:
    """A branch against excitation, ordered along the branch, physical units."""

    symmetric: bool
    sign: int
    excitation: np.ndarray  # N
    velocity_amplitude: np.ndarray  # m/s (one-term)
    offset: np.ndarray  # m
    stable_slow_flow: np.ndarray
    orbit_found: np.ndarray
    stable: np.ndarray  # Floquet where found, else slow flow
    exact_velocity_amplitude: np.ndarray  # m/s

    @property
    def unreliable(self) -> np.ndarray:
        return ~self.orbit_found | (self.stable != self.stable_slow_flow)


def predict_curve(
    motor: MotorParams, frequency_hz: float, force_max: float, *, points: int = 400,
    exact: bool = True,
) -> list[CurveBranch]:
    """Every branch with F_m <= force_max, for plotting response against excitation."""
    m = Model.of(motor)
    omega = motor.omega_from_hz(frequency_hz)
    out = []
    for br in branches_against_excitation(m, omega, motor.z_from_force(force_max),
                                          points=points):
        n = br.g1.size
        if exact and n:
            from analysis import floquet

            starts = floquet.one_term_start(br.g0, br.g1, br.psi, omega)
            orb = floquet.shoot_branch(m, -br.z, omega, starts)
            rel = np.abs(orb.g1 - br.g1) / br.g1
            found = orb.converged & (rel < 0.3)
            if br.kind == ASYMMETRIC:
                found &= np.sign(orb.g0) == br.sign
            stable = np.where(found, orb.stable, br.stable)
            exact_v = np.where(found, orb.g1, np.nan)
        else:
            found = np.zeros(n, bool)
            stable = br.stable
            exact_v = np.full(n, np.nan)
        out.append(CurveBranch(
            symmetric=br.kind != ASYMMETRIC,
            sign=br.sign,
            excitation=motor.force_from_z(br.z),
            velocity_amplitude=motor.velocity_amplitude(br.g1, frequency_hz),
            offset=motor.displacement(br.g0),
            stable_slow_flow=br.stable,
            orbit_found=found,
            stable=stable,
            exact_velocity_amplitude=motor.velocity_amplitude(exact_v, frequency_hz),
        ))
    return out
