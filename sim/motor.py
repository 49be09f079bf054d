"""The compressed-beam wing motor of Harne & Wang (2015): Table 1, Appendix A and eq 4.10.

Eq 4.10, non-dimensional (g = g_hat / L_b, tau = omega_0 t, ()' = d/dtau)::

    g'' + eta g' + eta_a g'|g'| + A g + B g^3 = z cos(omega tau)
    A = 1 - (k_d Delta / P_cr) / (1 + kappa)        B = beta + gamma kappa / (1 + kappa)

and the same equation in SI, the form the simulated rig integrates together with the shaker::

    M g_hat_tt + C g_hat_t + C_a g_hat_t |g_hat_t| + K A g_hat + (K B / L_b^2) g_hat^3 = -P a(t)

with modal mass M = rho A_b L_b / 2 + m_a r_a^2 (pi / L_b)^2 (both supports' rotational inertia),
modal stiffness K (A4), C = eta M omega_0, C_a = eta_a M / L_b, and the base-excitation
participation P = 2 rho A_b L_b / pi, so that the modal force is F_m = P A_a and
|z| = F_m / (K L_b), which is A8. The minus sign of A8 (the inertia of the base excitation) is
kept in the SI form: it shifts the response by half a cycle and changes no amplitude.

beta (A6) is pi^2 / 2; gamma (A7) is 3 L_b^2 / t_b^2. eta (A3) is twice the damping ratio.
The beam-centre velocity amplitude of a harmonic response g1 cos(omega tau) is L_b Omega g1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

#: The four axial springs of Table 1, in N/m.
TABLE1_SPRINGS_N_PER_M = (42.1e3, 99.8e3, 337e3, 2370e3)


@dataclass(frozen=True)
class MotorParams:
    """Beam, axial spring and support inertia of the wing motor, in SI units.

    Defaults are Table 1 of the paper with the softest spring and no compression.

    Attributes
    ----------
    youngs_modulus : float
        E_b, Pa.
    density : float
        rho_b, kg/m^3.
    length, width, thickness : float
        L_b, h_b, t_b, m.
    spring_stiffness : float
        k_d, N/m.
    compression : float
        Delta, m (static compression of the axial spring).
    support_mass, support_radius : float
        m_a (kg) and r_a (m) of the cylindrical masses at each simple support.
    eta : float
        Viscous loss (non-dimensional, twice the damping ratio of the linear mode).
    eta_a : float
        Aerodynamic (quadratic) drag factor, non-dimensional.
    """

    youngs_modulus: float = 180e9
    density: float = 8000.0
    length: float = 0.147
    width: float = 12.7e-3
    thickness: float = 0.508e-3
    spring_stiffness: float = 42.1e3
    compression: float = 0.0
    support_mass: float = 32.5e-3
    support_radius: float = 5.0e-3
    eta: float = 0.04
    eta_a: float = 1.0

    def __post_init__(self) -> None:
        positive = (
            "youngs_modulus", "density", "length", "width", "thickness", "spring_stiffness",
        )
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"MotorParams.{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("compression", "support_mass", "support_radius", "eta", "eta_a"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"MotorParams.{name} must be >= 0, got {getattr(self, name)!r}")

    # ---- alternative constructors -----------------------------------------------------------

    def with_kappa(self, kappa: float) -> MotorParams:
        """Same beam with the spring stiffness set from kappa = k_d L_b / (E_b A_b)."""
        if not kappa > 0:
            raise ValueError(f"kappa must be > 0, got {kappa!r}")
        return replace(self, spring_stiffness=kappa * self.youngs_modulus * self.area / self.length)

    def with_spring(self, spring_stiffness: float) -> MotorParams:
        return replace(self, spring_stiffness=spring_stiffness)

    def with_preload_ratio(self, ratio: float) -> MotorParams:
        """Same beam and spring, compressed so that k_d Delta / P_cr = ratio."""
        if not ratio >= 0:
            raise ValueError(f"preload ratio must be >= 0, got {ratio!r}")
        return replace(self, compression=ratio * self.critical_load / self.spring_stiffness)

    def with_compression(self, compression: float) -> MotorParams:
        return replace(self, compression=compression)

    # ---- Appendix A ---------------------------------------------------------------------

    @property
    def area(self) -> float:
        """A_b = h_b t_b, m^2."""
        return self.width * self.thickness

    @property
    def second_moment(self) -> float:
        """I_b = h_b t_b^3 / 12, m^4."""
        return self.width * self.thickness**3 / 12.0

    @property
    def wavenumber(self) -> float:
        """pi / L_b, 1/m."""
        return math.pi / self.length

    @property
    def modal_mass(self) -> float:
        """M = rho A_b L_b / 2 + m_a r_a^2 (pi/L_b)^2, kg (denominator of A1)."""
        return (
            0.5 * self.density * self.area * self.length
            + self.support_mass * self.support_radius**2 * self.wavenumber**2
        )

    @property
    def modal_stiffness(self) -> float:
        """K = E_b I_b L_b (pi/L_b)^4 / 2, N/m (A4)."""
        return 0.5 * self.youngs_modulus * self.second_moment * self.length * self.wavenumber**4

    @property
    def omega0(self) -> float:
        """Uncompressed fundamental natural frequency omega_0, rad/s (A1)."""
        return math.sqrt(self.modal_stiffness / self.modal_mass)

    @property
    def natural_frequency_hz(self) -> float:
        return self.omega0 / (2.0 * math.pi)

    @property
    def critical_load(self) -> float:
        """Euler buckling load P_cr = E_b I_b (pi/L_b)^2, N (A5)."""
        return self.youngs_modulus * self.second_moment * self.wavenumber**2

    @property
    def beta(self) -> float:
        """A6: L_b^2 (pi/L_b)^2 / 2 = pi^2 / 2."""
        return 0.5 * self.length**2 * self.wavenumber**2

    @property
    def gamma(self) -> float:
        """A7: 3 L_b^2 / t_b^2."""
        return 3.0 * self.length**2 / self.thickness**2

    @property
    def kappa(self) -> float:
        """Axial stiffness ratio k_d L_b / (E_b A_b)."""
        return self.spring_stiffness * self.length / (self.youngs_modulus * self.area)

    @property
    def preload_ratio(self) -> float:
        """k_d Delta / P_cr."""
        return self.spring_stiffness * self.compression / self.critical_load

    @property
    def linear_coefficient(self) -> float:
        """A = 1 - (k_d Delta / P_cr) / (1 + kappa); negative means bistable."""
        return 1.0 - self.preload_ratio / (1.0 + self.kappa)

    @property
    def cubic_coefficient(self) -> float:
        """B = beta + gamma kappa / (1 + kappa)."""
        return self.beta + self.gamma * self.kappa / (1.0 + self.kappa)

    @property
    def damping_per_length(self) -> float:
        """c_b from A3, N s/m^2: eta = (c_b L_b / 2) / (M omega_0)."""
        return 2.0 * self.eta * self.modal_mass * self.omega0 / self.length

    @property
    def participation(self) -> float:
        """P = 2 rho A_b L_b / pi, kg: modal force per unit base acceleration."""
        return 2.0 * self.density * self.area * self.length / math.pi

    @property
    def beam_mass(self) -> float:
        return self.density * self.area * self.length

    # ---- classification -------------------------------------------------------------------

    @property
    def rigid_mass(self) -> float:
        """Mass of the specimen that translates with the base: the beam and both support
        axles, kg (what the shaker carries besides its armature and the fixture)."""
        return self.beam_mass + 2.0 * self.support_mass

    @property
    def is_bistable(self) -> bool:
        return self.linear_coefficient < 0.0

    @property
    def stability_class(self) -> str:
        """``"linear"`` (no compression), ``"monostable"``, ``"bistable"`` or ``"critical"``."""
        a = self.linear_coefficient
        if self.compression == 0.0:
            return "linear"
        if abs(a) < 1e-12:
            return "critical"
        return "bistable" if a < 0 else "monostable"

    @property
    def static_offsets(self) -> tuple[float, ...]:
        """Non-dimensional static equilibria g with g (A + B g^2) = 0, stable ones first."""
        a, b = self.linear_coefficient, self.cubic_coefficient
        if a < 0:
            g = math.sqrt(-a / b)
            return (g, -g, 0.0)
        return (0.0,)

    # ---- unit conversions -----------------------------------------------------------------

    def modal_force(self, base_acceleration: float | np.ndarray) -> float | np.ndarray:
        """F_m = 2 rho A_b L_b A_a / pi, N, from the base acceleration amplitude in m/s^2."""
        return self.participation * base_acceleration

    def base_acceleration(self, modal_force: float | np.ndarray) -> float | np.ndarray:
        """Base acceleration amplitude (m/s^2) that gives the modal force F_m (N)."""
        return modal_force / self.participation

    def z_from_force(self, modal_force: float | np.ndarray) -> float | np.ndarray:
        """|z| = F_m / (K L_b), the non-dimensional excitation level of eq 4.10."""
        return modal_force / (self.modal_stiffness * self.length)

    def force_from_z(self, z: float | np.ndarray) -> float | np.ndarray:
        return z * self.modal_stiffness * self.length

    def omega_from_hz(self, frequency_hz: float) -> float:
        """Non-dimensional frequency omega = Omega / omega_0 (A2)."""
        return 2.0 * math.pi * frequency_hz / self.omega0

    def displacement(self, g: float | np.ndarray) -> float | np.ndarray:
        """Physical beam-centre displacement (m) from the non-dimensional g."""
        return g * self.length

    def velocity(self, g_prime: float | np.ndarray) -> float | np.ndarray:
        """Physical beam-centre velocity (m/s) from g' = dg/dtau."""
        return g_prime * self.length * self.omega0

    def velocity_amplitude(self, g1: float | np.ndarray, frequency_hz: float) -> float | np.ndarray:
        """Velocity amplitude (m/s) of the harmonic g1 cos(omega tau): L_b Omega g1."""
        return g1 * self.length * 2.0 * math.pi * frequency_hz

    def nondim_state(self, displacement: float, velocity: float) -> tuple[float, float]:
        """(g, g') from beam-centre displacement (m) and velocity (m/s) relative to the base."""
        return displacement / self.length, velocity / (self.length * self.omega0)

    # ---- the model ------------------------------------------------------------------------

    def coefficients(self) -> EquationCoefficients:
        return EquationCoefficients(
            eta=self.eta,
            eta_a=self.eta_a,
            a=self.linear_coefficient,
            b=self.cubic_coefficient,
        )


@dataclass(frozen=True)
class EquationCoefficients:
    """The four coefficients of eq 4.10."""

    eta: float
    eta_a: float
    a: float
    b: float


def rhs(tau: float, state: np.ndarray, coeffs: EquationCoefficients, z: float, omega: float):
    """Right-hand side of eq 4.10 as a first-order system, ``state = [g, g']``.

    The excitation is ``z cos(omega tau)``; pass ``-z_from_force(F)`` to carry A8's sign.
    """
    g, gp = state[0], state[1]
    c = coeffs
    gpp = z * math.cos(omega * tau) - c.eta * gp - c.eta_a * gp * abs(gp) - c.a * g - c.b * g**3
    return np.array([gp, gpp])


def specimen_motor(
    base: MotorParams | None = None, *, spring_stiffness: float | None = None,
    kappa: float | None = None, preload_ratio: float | None = None,
    compression: float | None = None,
) -> MotorParams:
    """The motor of a specimen: ``base``'s beam (Table 1's by default) with its axial spring, by
    stiffness (N/m) or kappa, compressed by a preload ratio k_d Delta / P_cr or a compression
    Delta (m). Neither of a pair: the base's spring, no compression. The one place a specimen
    becomes a motor (rig files, protocols, the command line, the simulator's tests)."""
    if spring_stiffness is not None and kappa is not None:
        raise ValueError("give the spring stiffness or kappa, not both")
    if preload_ratio is not None and compression is not None:
        raise ValueError("give the preload ratio or the compression, not both")
    m = MotorParams() if base is None else base
    if kappa is not None:
        m = m.with_kappa(kappa)
    elif spring_stiffness is not None:
        if not spring_stiffness > 0:
            raise ValueError(f"spring stiffness must be > 0, got {spring_stiffness!r}")
        m = m.with_spring(spring_stiffness)
    if compression is not None:
        if not compression >= 0:
            raise ValueError(f"compression must be >= 0, got {compression!r}")
        return m.with_compression(compression)
    return m.with_preload_ratio(0.0 if preload_ratio is None else preload_ratio)


def paper_motor(
    *, spring_stiffness: float | None = None, kappa: float | None = None, preload_ratio: float = 0.0
) -> MotorParams:
    """Table 1's motor with one spring (by stiffness or kappa) and a preload ratio."""
    return specimen_motor(spring_stiffness=spring_stiffness, kappa=kappa,
                          preload_ratio=preload_ratio)
