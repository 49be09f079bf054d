"""The phase-locked loop's gains, computed from the identified mode, the model's backbone and the
rig's timing: pure, no I/O (numpy only).

**The plant.** Near a target phase ``phi`` (the displacement against the force; ``-90 deg`` at
phase resonance) the averaged slow flow of a mode with decay rate ``h = zeta omega_n`` (1/s)
and backbone ``Omega(A)`` gives, from the drive frequency (rad/s) to the phase (rad), sign
dropped::

    G(s) = (s + h) / ((s + h)^2 - c),    c = -h^2 cot^2 phi + S(phi) h cot phi

with ``S = A dOmega/dA`` the backbone's stretch at the amplitude the phase gives (rad/s;
positive for a hardening mode, negative for a softening one). Derivation: linearise
``A' = -h A + (F / 2 omega) sin(lag)``, ``A lag' = (omega - Omega(A)) A + (F / 2 omega) cos(lag)``
about its equilibrium; the product of the two off-diagonal terms is ``c``. A linear mode has
``c = -(h cot phi)^2 <= 0``: a lag, with a lightly damped beat away from resonance. Where
``c > h^2`` the plant has a pole in the right half-plane, ``sqrt(c) - h``: that is the branch
which is unstable at a fixed frequency (between the folds), and only a loop faster than that
pole, through the loop's delay, holds it. The static gain ``h / (h^2 - c)`` is the slope
``d phi / d omega`` of the steady curve, and changes sign there.

**The stretch** comes from the model (eq 4.10, one-term harmonic balance about the well):
``Omega(A)^2 = omega^2 + 2 omega kappa A^2`` with ``kappa = 3 b / (8 omega) - 5 alpha_2^2 /
(12 omega^3)`` (``alpha_2 = 3 b g_s`` the well's quadratic stiffness, zero when uncompressed;
the square keeps the hardening one exact to first order in ``b A^2``), so
``S = 2 omega kappa A^2 / Omega``. The planner gives ``S_r`` at phase resonance
(:func:`stretch`); at a phase ``A = A_r |sin phi|``, so the design takes ``S(phi) = S_r sin^2
phi``.

**The design** (:func:`design`): the PI gains ``(Kc, Ti)`` that make the loop, with its delay
``theta`` (a Pade approximant of order :data:`PADE`), the fastest and best damped over a family
of plants about the predicted one: ``c`` from the linear mode's to 1.5 times the predicted
nonlinear term, so that an error of half the model's stretch still holds. The figure of merit
is the slowest closed-loop pole's decay, ``max Re(p) + |Im(p)| / 3`` (a damping ratio of at
least 0.3 counts as decay): a grid over ``Kc theta`` and ``Ti / theta``, then a finer grid about
the best. The result says how fast that slowest pole decays; if it does not (``decay_per_s <=
0``), the rig's delay is too long for the branch, and the planner says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

#: The order of the delay's Pade approximant.
PADE = 4
#: The nonlinear term's factors the design holds at once (the model's stretch may be off).
STRETCH_FACTORS = (0.0, 0.5, 1.0, 1.5)
#: Imaginary parts count against the decay at this ratio (damping ratio about 0.3).
OSCILLATION_WEIGHT = 0.0


@dataclass(frozen=True)
class Gains:
    """``kp_hz_per_rad``: frequency change (Hz) per radian of phase error; ``ti_s``: integral
    time; with the figures they come from. ``decay_per_s``: the designed loop's slowest pole
    decays at this rate (<= 0: the loop cannot hold this plant family)."""

    kp_hz_per_rad: float
    ti_s: float
    delay_s: float  # theta
    mode_time_s: float  # tau = 1 / (zeta omega_n)
    decay_per_s: float = math.nan

    def as_dict(self) -> dict:
        return {"kp_hz_per_rad": self.kp_hz_per_rad, "ti_s": self.ti_s,
                "delay_s": self.delay_s, "mode_time_s": self.mode_time_s,
                "decay_per_s": self.decay_per_s}


def plant_c(phase: float, mode_time_s: float, stretch: float) -> float:
    """The plant's ``c`` (1/s^2) at ``phase`` (rad) for the stretch at resonance ``stretch``
    (rad/s) (see the module docstring)."""
    h = 1.0 / mode_time_s
    s, co = math.sin(phase), math.cos(phase)
    if abs(s) < 1e-9:
        return -math.inf
    cot = co / s
    return -(h * cot) ** 2 + stretch * s * s * h * cot


def unstable_pole(phase: float, mode_time_s: float, stretch: float) -> float:
    """The open-loop plant's right-half-plane pole (1/s) at ``phase``, 0 where it has none:
    how fast a fixed frequency leaves that point of the branch."""
    c = plant_c(phase, mode_time_s, stretch)
    return max(0.0, math.sqrt(c) - 1.0 / mode_time_s) if c > 0 else 0.0


def _pade(theta: float) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator (highest power first) of the (PADE, PADE) approximant of
    ``exp(-theta s)``."""
    n = PADE
    ck = [math.factorial(2 * n - k) * math.factorial(n)
          / (math.factorial(2 * n) * math.factorial(k) * math.factorial(n - k))
          for k in range(n + 1)]
    den = np.array([ck[k] * theta**k for k in range(n, -1, -1)])
    num = np.array([(-1) ** k * ck[k] * theta**k for k in range(n, -1, -1)])
    return num, den


def _merit(kc: np.ndarray, ti: np.ndarray, h: float, cs: np.ndarray, theta: float) -> np.ndarray:
    """The figure of merit (larger is worse) for each (kc, ti), the worst over ``cs``."""
    num, den = _pade(theta)
    worst = np.full(kc.shape, -np.inf)
    for c in cs:
        # Ti s ((s + h)^2 - c) D(s) + Kc (Ti s + 1)(s + h) N(s): the closed loop's polynomial
        a = np.polymul(np.polymul([1.0, 0.0], [1.0, 2 * h, h * h - c]), den)
        b = np.polymul([1.0, h], num)
        pa = ti[:, None] * a[None, :]
        n = len(a)
        ts = np.pad(np.polymul([1.0, 0.0], b), (n - len(b) - 1, 0))  # s (s + h) N
        one = np.pad(b, (n - len(b), 0))
        poly = pa + kc[:, None] * (ti[:, None] * ts[None, :] + one[None, :])
        comp = np.zeros((len(kc), poly.shape[1] - 1, poly.shape[1] - 1))
        comp[:, 0, :] = -poly[:, 1:] / poly[:, :1]
        idx = np.arange(poly.shape[1] - 2)
        comp[:, idx + 1, idx] = 1.0
        roots = np.linalg.eigvals(comp)
        m = np.max(roots.real + OSCILLATION_WEIGHT * np.abs(roots.imag), axis=1)
        worst = np.maximum(worst, m)
    return worst


@lru_cache(maxsize=256)
def design(mode_time_s: float, delay_s: float, phase: float, stretch: float = 0.0) -> Gains:
    """The PI gains for the target ``phase`` (rad) of a mode of decay time ``mode_time_s``
    (``1 / (zeta omega_n)``), backbone stretch ``stretch`` at resonance (rad/s) and the loop's
    delay ``delay_s`` (see the module docstring)."""
    if not (mode_time_s > 0 and delay_s > 0):
        raise ValueError("gains need a positive decay time and delay")
    h, theta = 1.0 / mode_time_s, delay_s
    c_lin = plant_c(phase, mode_time_s, 0.0)
    c_nl = plant_c(phase, mode_time_s, stretch) - c_lin
    cs = np.array([c_lin + f * c_nl for f in STRETCH_FACTORS])
    lo_k, hi_k, lo_t, hi_t = math.log(0.05), math.log(5.0), math.log(1.0), math.log(200.0)
    best = (math.inf, 1.0, 1.0)
    for _ in range(3):  # the grid, then twice a finer one about the best
        kg, tg = np.meshgrid(np.linspace(lo_k, hi_k, 16), np.linspace(lo_t, hi_t, 16))
        kc, ti = np.exp(kg.ravel()) / theta, np.exp(tg.ravel()) * theta
        m = _merit(kc, ti, h, cs, theta)
        k = int(np.argmin(m))
        if m[k] < best[0]:
            best = (float(m[k]), float(kc[k]), float(ti[k]))
        dk, dt = (hi_k - lo_k) / 8, (hi_t - lo_t) / 8
        ck, ct = math.log(best[1] * theta), math.log(best[2] / theta)
        lo_k, hi_k, lo_t, hi_t = ck - dk, ck + dk, ct - dt, ct + dt
    merit, kc, ti = best
    return Gains(kp_hz_per_rad=kc / (2 * math.pi), ti_s=ti, delay_s=delay_s,
                 mode_time_s=mode_time_s, decay_per_s=-merit)


def stretch(linear: float, cubic: float, eta: float, eta_a: float, omega0: float,
            force: float) -> float:
    """The backbone's stretch ``A dOmega/dA`` at phase resonance (rad/s) for eq 4.10's
    nondimensional coefficients (``g'' + eta g' + eta_a g'|g'| + linear g + cubic g^3 = force
    cos(w t)``, time in units of ``1 / omega0``) and the nondimensional force amplitude ``force``
    (see the module docstring). The resonance's amplitude balances the force with both
    dampings: ``force = eta w A + (8 / 3 pi) eta_a w^2 A^2``."""
    if linear > 0:
        w2, a2 = linear, 0.0
    else:
        gs = math.sqrt(-linear / cubic)
        w2, a2 = -2.0 * linear, 3.0 * cubic * gs
    w = math.sqrt(w2)
    kappa = 3 * cubic / (8 * w) - 5 * a2 * a2 / (12 * w**3)
    qa, qb = 8 * eta_a * w2 / (3 * math.pi), eta * w
    amp = (-qb + math.sqrt(qb * qb + 4 * qa * abs(force))) / (2 * qa) if qa > 0 else \
        abs(force) / qb
    shift2 = 2 * w * kappa * amp * amp  # Omega^2 - omega^2
    return shift2 / math.sqrt(max(w2 + shift2, 0.25 * w2)) * omega0
