"""One-term harmonic balance of eq 4.10 (the paper's eqs 4.11-4.12), exact and vectorised.

With ``g = g0 + g1 cos(omega tau + psi)`` the slow flow is (4.12a-c)::

    -eta g0'                  = A g0 + B g0 (g0^2 + 3/2 g1^2)
    -eta g1' + 2 omega g1 psi' = -omega^2 g1 + A g1 + B g1 (3 g0^2 + 3/4 g1^2) - z cos psi
    2 omega g1' + eta g1 psi'  = -eta omega g1 - eta_a (8 / 3 pi) omega^2 g1^2 - z sin psi

(re-derived here: dropping g1'', psi'^2 and g0'' after substitution; 8/(3 pi) is the first sine
harmonic of sin|sin|). At a steady state 4.12a gives g0 = 0 or g0^2 = -A/B - 3 g1^2 / 2 (the
paper's exponent -1/2 on that root is a typo: it is +1/2). The two other equations give
``z cos psi = K_e g1`` and ``z sin psi = -(eta omega g1 + e g1^2)``, e = 8 eta_a omega^2 / (3 pi),
with ``K_e = A - omega^2 + (3/4) B g1^2`` (symmetric, g0 = 0) or
``K_e = -2 A - omega^2 - (15/4) B g1^2`` (asymmetric, after eliminating g0). Squaring and summing::

    z^2 = g1^2 (c + b g1^2)^2 + (d g1 + e g1^2)^2,    d = eta omega,

with (c, b) = (A - omega^2, 3B/4) or (-2A - omega^2, -15B/4). Because of the aerodynamic term
this is a polynomial of degree 6 in g1 with a g1^3 term, not a cubic in g1^2 (the paper's text
says "third-order polynomial in g1^2", true only for eta_a = 0): it is solved as such, by the
eigenvalues of its companion matrix, and the roots are polished by Newton's method. The paper's
"roots with g1^2 < 1 are discarded" means g1^2 < 0.

The sign of z (A8 has a minus sign: the base excitation's inertia) shifts psi by pi and changes
no amplitude; here z is the excitation's magnitude and psi is the phase of the response
relative to ``+z cos(omega tau)``.

Stability is judged by the eigenvalues of the slow flow's Jacobian (the paper's P^-1 G). That
verdict is approximate; ``analysis.floquet`` gives the exact one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.motor import MotorParams

AERO_HARMONIC = 8.0 / (3.0 * math.pi)

SYMMETRIC = 0
ASYMMETRIC = 1


@dataclass(frozen=True)
class Model:
    """The coefficients of eq 4.10 that harmonic balance needs."""

    eta: float
    eta_a: float
    a: float
    b: float

    @classmethod
    def of(cls, motor: MotorParams) -> Model:
        c = motor.coefficients()
        return cls(c.eta, c.eta_a, c.a, c.b)


@dataclass(frozen=True)
class Solutions:
    """Steady one-term solutions, flattened: one entry per solution.

    All arrays have the same length. ``level`` indexes the input excitation (or frequency)
    list; ``g0`` carries its sign (asymmetric solutions come in +- pairs).
    """

    level: np.ndarray
    z: np.ndarray
    omega: np.ndarray
    g0: np.ndarray
    g1: np.ndarray
    psi: np.ndarray
    kind: np.ndarray  # SYMMETRIC or ASYMMETRIC
    stable: np.ndarray  # slow-flow verdict
    eigenvalues: np.ndarray  # (n, 3) complex

    def __len__(self) -> int:
        return self.g1.size

    def take(self, mask: np.ndarray) -> Solutions:
        return Solutions(*(getattr(self, f)[mask] for f in self.__dataclass_fields__))


def _branch_coefficients(m: Model, omega, kind: int):
    """(c, b, d, e) of z^2 = g1^2 (c + b g1^2)^2 + (d g1 + e g1^2)^2."""
    omega = np.asarray(omega, dtype=float)
    if kind == SYMMETRIC:
        c = m.a - omega**2
        b = np.full_like(omega, 0.75 * m.b)
    else:
        c = -2.0 * m.a - omega**2
        b = np.full_like(omega, -3.75 * m.b)
    d = m.eta * omega
    e = AERO_HARMONIC * m.eta_a * omega**2
    return c, b, d, e


def z_of_g1(m: Model, omega, g1, kind: int):
    """Excitation magnitude that holds the steady amplitude g1 (explicit; no root finding)."""
    c, b, d, e = _branch_coefficients(m, omega, kind)
    g1 = np.asarray(g1, dtype=float)
    return np.sqrt(g1**2 * (c + b * g1**2) ** 2 + (d * g1 + e * g1**2) ** 2)


def asymmetric_limit(m: Model) -> float:
    """Largest g1 of an asymmetric solution (g0 -> 0 there); 0 if the motor is monostable."""
    return math.sqrt(-2.0 * m.a / (3.0 * m.b)) if m.a < 0 else 0.0


def _poly(c, b, d, e, z):
    """Coefficients (descending powers of g1, degree 6), shape (n, 7)."""
    n = np.broadcast(c, b, d, e, z).shape
    out = np.zeros((*n, 7))
    out[..., 0] = b**2
    out[..., 2] = 2 * c * b + e**2
    out[..., 3] = 2 * d * e
    out[..., 4] = c**2 + d**2
    out[..., 6] = -(z**2)
    return out


def _real_positive_roots(coeffs: np.ndarray):
    """All real positive roots of a batch of degree-6 polynomials, polished by Newton."""
    lead = coeffs[:, :1]
    monic = coeffs[:, 1:] / lead
    n = coeffs.shape[0]
    comp = np.zeros((n, 6, 6))
    comp[:, 0, :] = -monic
    comp[:, np.arange(1, 6), np.arange(0, 5)] = 1.0
    roots = np.linalg.eigvals(comp)
    scale = np.maximum(np.abs(roots), 1e-300)
    real = np.abs(roots.imag) <= 1e-6 * scale
    rows, cols = np.nonzero(real & (roots.real > 0))
    g1 = roots.real[rows, cols]
    cf = coeffs[rows]
    powers = np.arange(6, -1, -1)
    dpow = np.arange(6, 0, -1)
    for _ in range(4):
        p = np.sum(cf * g1[:, None] ** powers, axis=1)
        dp = np.sum(cf[:, :-1] * dpow * g1[:, None] ** (dpow - 1), axis=1)
        step = np.where(dp != 0, p / np.where(dp != 0, dp, 1.0), 0.0)
        g1 = g1 - step
    keep = g1 > 0
    rows, g1 = rows[keep], g1[keep]
    # the same real root can appear twice (a double root at a fold): keep one of each
    if g1.size:
        order = np.lexsort((g1, rows))
        rows, g1 = rows[order], g1[order]
        dup = np.zeros(g1.size, dtype=bool)
        dup[1:] = (rows[1:] == rows[:-1]) & (np.abs(g1[1:] - g1[:-1]) <= 1e-9 * g1[1:])
        rows, g1 = rows[~dup], g1[~dup]
    return rows, g1


def slow_flow_jacobian(m: Model, z, omega, g0, g1, psi):
    """Jacobian of (g0', g1', psi') at steady states, shape (n, 3, 3)."""
    z, omega, g0, g1, psi = np.broadcast_arrays(
        *(np.asarray(x, dtype=float) for x in (z, omega, g0, g1, psi))
    )
    n = g1.size
    eta, b_, a_ = m.eta, m.b, m.a
    e = AERO_HARMONIC * m.eta_a * omega**2
    s = eta**2 + 4 * omega**2
    # gradients (d/dg0, d/dg1, d/dpsi) of the in-phase (rb) and quadrature (rc) residuals;
    # 2.25 = 3 x 3/4: the derivative of the cubic's (3/4) B g1^3 harmonic
    d_rb = np.stack([6 * b_ * g1 * g0, a_ - omega**2 + 3 * b_ * g0**2 + 2.25 * b_ * g1**2,
                     z * np.sin(psi)], axis=-1)
    d_rc = np.stack([np.zeros_like(g1), -eta * omega - 2 * e * g1, -z * np.cos(psi)], axis=-1)
    jac = np.empty((n, 3, 3))
    # g0 is first order in slow time (eta g0' = -residual); g1 and g1 psi' come from inverting
    # the 2x2 slow-time matrix [[eta, -2 omega], [2 omega, eta]] (determinant s) on (-rb, rc)
    jac[:, 0, 0] = -(a_ + 3 * b_ * g0**2 + 1.5 * b_ * g1**2) / eta
    jac[:, 0, 1] = -3 * b_ * g0 * g1 / eta
    jac[:, 0, 2] = 0.0
    jac[:, 1, :] = -(eta * d_rb.reshape(n, 3) - 2 * omega.reshape(n, 1) * d_rc.reshape(n, 3)) / (
        s.reshape(n, 1)
    )
    jac[:, 2, :] = (eta * d_rc.reshape(n, 3) + 2 * omega.reshape(n, 1) * d_rb.reshape(n, 3)) / (
        (g1 * s).reshape(n, 1)
    )
    return jac


def _phase(m: Model, z, omega, g0, g1):
    k_e = m.a - omega**2 + m.b * (3 * g0**2 + 0.75 * g1**2)
    return np.arctan2(-(m.eta * omega * g1 + AERO_HARMONIC * m.eta_a * omega**2 * g1**2),
                      k_e * g1)


def solve(m: Model, z, omega) -> Solutions:
    """All steady one-term solutions for each (z, omega) pair (broadcast), with stability."""
    z, omega = np.broadcast_arrays(np.atleast_1d(np.asarray(z, float)),
                                   np.atleast_1d(np.asarray(omega, float)))
    z, omega = z.ravel(), omega.ravel()
    if np.any(z < 0) or np.any(omega <= 0):
        raise ValueError("z must be >= 0 and omega > 0")
    parts = []
    idx = np.arange(z.size)
    zz = np.maximum(z, 1e-300)  # z = 0: the only solution is rest, g1 = 0
    for kind in (SYMMETRIC, ASYMMETRIC):
        if kind == ASYMMETRIC and m.a >= 0:
            continue
        c, b, d, e = _branch_coefficients(m, omega, kind)
        rows, g1 = _real_positive_roots(_poly(c, b, d, e, zz))
        if kind == SYMMETRIC:
            g0 = np.zeros_like(g1)
            lev = idx[rows]
        else:
            g0sq = -m.a / m.b - 1.5 * g1**2
            ok = g0sq > 0
            rows, g1, g0sq = rows[ok], g1[ok], g0sq[ok]
            g0 = np.sqrt(g0sq)
            rows = np.concatenate([rows, rows])
            g1 = np.concatenate([g1, g1])
            g0 = np.concatenate([g0, -g0])
            lev = idx[rows]
        parts.append((lev, g0, g1, np.full(g1.size, kind)))
    lev = np.concatenate([p[0] for p in parts]) if parts else np.zeros(0, int)
    g0 = np.concatenate([p[1] for p in parts]) if parts else np.zeros(0)
    g1 = np.concatenate([p[2] for p in parts]) if parts else np.zeros(0)
    kind = np.concatenate([p[3] for p in parts]) if parts else np.zeros(0, int)
    zl, wl = z[lev], omega[lev]
    psi = _phase(m, zl, wl, g0, g1)
    if g1.size:
        eig = np.linalg.eigvals(slow_flow_jacobian(m, zl, wl, g0, g1, psi))
        stable = np.all(eig.real < 0, axis=1)
    else:
        eig = np.zeros((0, 3), complex)
        stable = np.zeros(0, bool)
    order = np.lexsort((g0, g1, lev))
    sol = Solutions(lev, zl, wl, g0, g1, psi, kind, stable, eig)
    return sol.take(order)


@dataclass(frozen=True)
class Fold:
    """A fold (saddle-node) of a branch against excitation: dz/dg1 = 0."""

    kind: int
    z: float
    g1: float


def folds_against_excitation(m: Model, omega: float) -> list[Fold]:
    """Folds of both branch types at fixed frequency: roots of d(z^2)/dg1 = 0, exactly."""
    out = []
    for kind in (SYMMETRIC, ASYMMETRIC):
        if kind == ASYMMETRIC and m.a >= 0:
            continue
        c, b, d, e = (float(x) for x in _branch_coefficients(m, omega, kind))
        # d/dg1 [b^2 g^6 + (2cb + e^2) g^4 + 2de g^3 + (c^2 + d^2) g^2] / (2 g)
        r = np.roots([3 * b * b, 0.0, 2 * (2 * c * b + e * e), 3 * d * e, c * c + d * d])
        for g in r[(np.abs(r.imag) < 1e-9 * np.maximum(1, np.abs(r))) & (r.real > 0)].real:
            if kind == ASYMMETRIC and g >= asymmetric_limit(m):
                continue
            out.append(Fold(kind, float(z_of_g1(m, omega, g, kind)), float(g)))
    return sorted(out, key=lambda f: (f.kind, f.g1))


@dataclass(frozen=True)
class Branch:
    """A branch traced against excitation, parametrised by g1 (so its order is natural)."""

    kind: int
    sign: int  # sign of g0 (0 for symmetric)
    g1: np.ndarray
    z: np.ndarray
    g0: np.ndarray
    psi: np.ndarray
    stable: np.ndarray


def branches_against_excitation(
    m: Model, omega: float, z_max: float, *, points: int = 400
) -> list[Branch]:
    """Every branch of steady solutions with z <= z_max at one frequency, as ordered curves."""
    out = []
    for kind in (SYMMETRIC, ASYMMETRIC):
        if kind == ASYMMETRIC and m.a >= 0:
            continue
        if kind == SYMMETRIC:
            top = _g1_reaching(m, omega, z_max, kind)
        else:
            top = asymmetric_limit(m) * (1 - 1e-9)
        g1 = np.concatenate([np.geomspace(top * 1e-4, top, points // 2),
                             np.linspace(top * 1e-4, top, points - points // 2)])
        g1 = np.unique(g1)
        z = z_of_g1(m, omega, g1, kind)
        # refine where consecutive points are far apart in excitation or amplitude, so that
        # curves are smooth and no stretch near a fold is left with few points
        for _ in range(12):
            far = (np.abs(np.diff(np.minimum(z, z_max))) > z_max / 200) | \
                  (np.diff(g1) > top / 200)
            if not far.any():
                break
            mids = 0.5 * (g1[:-1] + g1[1:])[far]
            g1 = np.sort(np.concatenate([g1, mids]))
            z = z_of_g1(m, omega, g1, kind)
        keep = z <= z_max * (1 + 1e-12)
        g1, z = g1[keep], z[keep]
        signs = (0,) if kind == SYMMETRIC else (1, -1)
        for sgn in signs:
            if kind == SYMMETRIC:
                g0 = np.zeros_like(g1)
            else:
                g0 = sgn * np.sqrt(np.maximum(-m.a / m.b - 1.5 * g1**2, 0.0))
            om = np.full_like(g1, omega)
            psi = _phase(m, z, om, g0, g1)
            eig = np.linalg.eigvals(slow_flow_jacobian(m, z, om, g0, g1, psi))
            out.append(Branch(kind, sgn, g1, z, g0, psi, np.all(eig.real < 0, axis=1)))
    return out


def _g1_reaching(m: Model, omega: float, z_max: float, kind: int) -> float:
    """A g1 beyond which z(g1) > z_max for good.

    Past the backbone (c + b g1^2 = 0, where z dips) z only grows, like g1^3.
    """
    c, b, _, _ = (float(x) for x in _branch_coefficients(m, omega, kind))
    hi = max(1e-6, 2.0 * math.sqrt(max(0.0, -c / b)))
    while z_of_g1(m, omega, hi, kind) < z_max and hi < 10:
        hi *= 1.5
    return hi
