"""The k-period map of eq 4.10 and its derivatives, for continuation and bifurcation analysis.

For a start state ``x0 = (g, g')`` at drive phase 0, ``P_k(x0; z, omega)`` is the state after
``k`` drive periods ``T_k = 2 pi k / omega`` of::

    g'' + eta g' + eta_a g' |g'| + a g + b g^3 = z cos(omega tau)

A period-k orbit is a fixed point of ``P_k``. Continuation needs, besides ``P_k`` itself, its
derivatives: with respect to the start (the monodromy matrix ``M``, ``M' = J M``), to the
excitation (``s_z' = J s_z + (0, cos omega tau)``) and to the drive frequency, which moves both
the forcing and the end time (``s_w' = J s_w + (0, -z tau sin omega tau)``, then
``dP/domega = s_w(T_k) - f(x(T_k), T_k) T_k / omega``). All ten states are integrated together
by classical RK4 with a fixed step (1024 per period, the step of ``analysis.floquet``), compiled
with numba. The same kernel, with fewer outputs, samples the orbit for its harmonics.

The sign convention is the simulator's: pass ``z = -|z|`` for A8's base excitation.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from analysis.floquet import STEPS_PER_PERIOD

#: Layout of the kernel's output vector.
OUT_G, OUT_GP = 0, 1
OUT_M = slice(2, 6)  # m11, m12, m21, m22
OUT_DZ = slice(6, 8)
OUT_DW = slice(8, 10)
OUT_SIZE = 10


@njit(cache=True, inline="always")
def _rhs(tau, y, out, eta, eta_a, a, b, z, omega):
    g, gp = y[0], y[1]
    c, s = math.cos(omega * tau), math.sin(omega * tau)
    out[0] = gp
    out[1] = z * c - eta * gp - eta_a * gp * abs(gp) - a * g - b * g * g * g
    j21 = -(a + 3.0 * b * g * g)
    j22 = -(eta + 2.0 * eta_a * abs(gp))
    # monodromy columns (y[2], y[4]) and (y[3], y[5])
    out[2] = y[4]
    out[3] = y[5]
    out[4] = j21 * y[2] + j22 * y[4]
    out[5] = j21 * y[3] + j22 * y[5]
    # sensitivity to z
    out[6] = y[7]
    out[7] = j21 * y[6] + j22 * y[7] + c
    # sensitivity to omega at fixed tau
    out[8] = y[9]
    out[9] = j21 * y[8] + j22 * y[9] - z * tau * s


@njit(cache=True, inline="always")
def _rk4_step(tau, y, h, n, k1, k2, k3, k4, tmp, eta, eta_a, a, b, z, omega):
    """One classical RK4 step of the first ``n`` states of ``y`` (2: the state alone; 10: with
    the monodromy matrix and the parameter derivatives), in place."""
    _rhs(tau, y, k1, eta, eta_a, a, b, z, omega)
    for i in range(n):
        tmp[i] = y[i] + 0.5 * h * k1[i]
    _rhs(tau + 0.5 * h, tmp, k2, eta, eta_a, a, b, z, omega)
    for i in range(n):
        tmp[i] = y[i] + 0.5 * h * k2[i]
    _rhs(tau + 0.5 * h, tmp, k3, eta, eta_a, a, b, z, omega)
    for i in range(n):
        tmp[i] = y[i] + h * k3[i]
    _rhs(tau + h, tmp, k4, eta, eta_a, a, b, z, omega)
    for i in range(n):
        y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True)
def period_map(g, gp, eta, eta_a, a, b, z, omega, halves, out):
    """Fill ``out`` (OUT_SIZE) with the flow over ``halves`` half periods, its monodromy
    matrix and its two parameter derivatives, from the state (g, gp) at tau = 0."""
    steps = STEPS_PER_PERIOD * halves // 2
    t_end = math.pi * halves / omega
    h = t_end / steps
    y = np.zeros(10)
    y[0], y[1], y[2], y[5] = g, gp, 1.0, 1.0
    k1, k2, k3, k4, tmp = np.empty(10), np.empty(10), np.empty(10), np.empty(10), np.zeros(10)
    tau = 0.0
    for _ in range(steps):
        _rk4_step(tau, y, h, 10, k1, k2, k3, k4, tmp, eta, eta_a, a, b, z, omega)
        tau += h
    _rhs(t_end, y, k1, eta, eta_a, a, b, z, omega)
    for i in range(10):
        out[i] = y[i]
    # the end time moves with omega: dT_k/domega = -T_k / omega
    out[8] -= k1[0] * t_end / omega
    out[9] -= k1[1] * t_end / omega


@njit(cache=True)
def sample_orbit(g, gp, eta, eta_a, a, b, z, omega, k, samples, out_g, out_gp):
    """States at ``samples`` equally spaced instants of k periods, by the map's own step."""
    sub = max(1, -(-STEPS_PER_PERIOD * k // samples))
    h = 2.0 * math.pi * k / omega / (samples * sub)
    y = np.zeros(10)
    y[0], y[1] = g, gp
    k1, k2, k3, k4, tmp = np.empty(10), np.empty(10), np.empty(10), np.empty(10), np.zeros(10)
    tau = 0.0
    for j in range(samples):
        out_g[j] = y[0]
        out_gp[j] = y[1]
        for _ in range(sub):
            _rk4_step(tau, y, h, 2, k1, k2, k3, k4, tmp, eta, eta_a, a, b, z, omega)
            tau += h


class PeriodMap:
    """``P_k`` of one model at a fixed excitation or frequency, with the other as parameter.

    ``parameter`` is ``"level"`` (the excitation magnitude ``|z|``; the equation gets ``-|z|``,
    A8's sign) or ``"omega"``; ``fixed`` is the value of the other one.

    With ``symmetric=True`` the map is the half-period map followed by the mirror,
    ``H(x) = -P_{1/2}(x)``. Eq 4.10 is unchanged by ``g -> -g, tau -> tau + T/2``, so a
    symmetric orbit (its own mirror image) is a fixed point of H, and its monodromy matrix is
    ``M = (DH)^2``: a multiplier ``lambda`` of DH gives ``mu = lambda^2``. Continued on H, a
    symmetric branch meets its symmetry-breaking pitchfork (``lambda = -1``, so ``mu = +1``) as
    a regular point, not as a branch point where the continuation could turn off the branch.
    """

    def __init__(self, model, parameter: str, fixed: float, k: int = 1, *,
                 symmetric: bool = False):
        if parameter not in ("level", "omega"):
            raise ValueError(f"parameter must be 'level' or 'omega', got {parameter!r}")
        if symmetric and k != 1:
            raise ValueError("the symmetric (half-period) map is of period-1 orbits")
        self.model = model
        self.parameter = parameter
        self.fixed = float(fixed)
        self.k = int(k)
        self.symmetric = symmetric
        self._halves = 1 if symmetric else 2 * self.k
        self._out = np.empty(OUT_SIZE)

    def with_period(self, k: int) -> PeriodMap:
        return PeriodMap(self.model, self.parameter, self.fixed, k)

    def z_omega(self, p: float) -> tuple[float, float]:
        """(signed z, omega) of the equation at parameter value p."""
        return (-p, self.fixed) if self.parameter == "level" else (-self.fixed, p)

    def evaluate(self, x: np.ndarray, p: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(P_k(x) - x, monodromy M, dP_k/dp) at state x and parameter p."""
        m = self.model
        z, omega = self.z_omega(p)
        out = self._out
        period_map(float(x[0]), float(x[1]), m.eta, m.eta_a, m.a, m.b, z, omega, self._halves,
                   out)
        if self.symmetric:
            out = -out
        residual = np.array([out[OUT_G] - x[0], out[OUT_GP] - x[1]])
        mono = out[OUT_M].reshape(2, 2).copy()
        dp = -out[OUT_DZ] if self.parameter == "level" else out[OUT_DW].copy()
        return residual, mono, np.asarray(dp, dtype=float)

    def sample(self, x: np.ndarray, p: float, samples: int) -> tuple[np.ndarray, np.ndarray]:
        """``samples`` states over the orbit's whole period (k drive periods)."""
        m = self.model
        z, omega = self.z_omega(p)
        g, gp = np.empty(samples), np.empty(samples)
        sample_orbit(float(x[0]), float(x[1]), m.eta, m.eta_a, m.a, m.b, z, omega, self.k,
                     samples, g, gp)
        return g, gp
