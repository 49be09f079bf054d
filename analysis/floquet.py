"""Exact periodic orbits of eq 4.10 by shooting, and their Floquet multipliers.

The one-term harmonic balance approximates the response by one harmonic and judges stability
on its slow flow. For the bistable motor both can mislead: orbits the slow flow calls stable
period-double or break symmetry, and a few it calls unstable are stable. Here the full eq 4.10
is integrated over one drive period together with its variational equations (classical RK4,
fixed step, compiled), and Newton's method finds the initial state that returns to itself. The
eigenvalues of the monodromy matrix (the Floquet multipliers) decide stability: all inside the
unit circle means stable. How an orbit loses stability is read from the multiplier that leaves:
through -1 a period doubling, through +1 a fold or a symmetry breaking, as a complex pair a
torus (quasi-periodic motion).

The forcing is ``z cos(omega tau)`` with the signed z of A8 (negative for a positive base
acceleration), the same convention as the simulator, so an orbit's state can start a run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

#: RK4 steps per drive period. 1024 keeps the orbit's amplitude within 1e-8 of the converged
#: value for the paper's cases (tests/analysis/test_floquet.py checks 1024 against 4096).
STEPS_PER_PERIOD = 1024


@njit(cache=True, inline="always")
def _f(tau, g, gp, m11, m12, m21, m22, eta, eta_a, a, b, z, omega):
    gpp = z * math.cos(omega * tau) - eta * gp - eta_a * gp * abs(gp) - a * g - b * g * g * g
    # variational equations: d/dtau M = J M, J = [[0, 1], [-(a + 3 b g^2), -(eta + 2 eta_a |gp|)]]
    j21 = -(a + 3.0 * b * g * g)
    j22 = -(eta + 2.0 * eta_a * abs(gp))
    return gp, gpp, m21, m22, j21 * m11 + j22 * m21, j21 * m12 + j22 * m22


@njit(cache=True)
def _flow(y0, yp0, eta, eta_a, a, b, z, omega, steps, tau0):
    """Integrate one drive period from tau0; return end state and the monodromy matrix."""
    period = 2.0 * math.pi / omega
    h = period / steps
    g, gp = y0, yp0
    m11, m12, m21, m22 = 1.0, 0.0, 0.0, 1.0
    tau = tau0
    for _ in range(steps):
        k1 = _f(tau, g, gp, m11, m12, m21, m22, eta, eta_a, a, b, z, omega)
        t2 = tau + 0.5 * h
        k2 = _f(t2, g + 0.5 * h * k1[0], gp + 0.5 * h * k1[1], m11 + 0.5 * h * k1[2],
                m12 + 0.5 * h * k1[3], m21 + 0.5 * h * k1[4], m22 + 0.5 * h * k1[5],
                eta, eta_a, a, b, z, omega)
        k3 = _f(t2, g + 0.5 * h * k2[0], gp + 0.5 * h * k2[1], m11 + 0.5 * h * k2[2],
                m12 + 0.5 * h * k2[3], m21 + 0.5 * h * k2[4], m22 + 0.5 * h * k2[5],
                eta, eta_a, a, b, z, omega)
        k4 = _f(tau + h, g + h * k3[0], gp + h * k3[1], m11 + h * k3[2], m12 + h * k3[3],
                m21 + h * k3[4], m22 + h * k3[5], eta, eta_a, a, b, z, omega)
        s = h / 6.0
        g += s * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        gp += s * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        m11 += s * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
        m12 += s * (k1[3] + 2 * k2[3] + 2 * k3[3] + k4[3])
        m21 += s * (k1[4] + 2 * k2[4] + 2 * k3[4] + k4[4])
        m22 += s * (k1[5] + 2 * k2[5] + 2 * k3[5] + k4[5])
        tau += h
    return g, gp, m11, m12, m21, m22


@njit(cache=True)
def _shoot_one(g0, gp0, eta, eta_a, a, b, z, omega, steps, max_iter, tol, out):
    """Newton on x -> flow(x) - x. ``out`` = [g, gp, m11, m12, m21, m22, iterations, ok]."""
    g, gp = g0, gp0
    scale = max(abs(g0), abs(gp0), 1e-9)
    ge, gpe, m11, m12, m21, m22 = _flow(g, gp, eta, eta_a, a, b, z, omega, steps, 0.0)
    r1, r2 = ge - g, gpe - gp
    res = math.hypot(r1, r2)
    for it in range(max_iter):
        if res < tol * scale:
            out[0], out[1], out[2], out[3], out[4], out[5] = g, gp, m11, m12, m21, m22
            out[6], out[7] = it, 1.0
            return
        j11, j12, j21, j22 = m11 - 1.0, m12, m21, m22 - 1.0
        det = j11 * j22 - j12 * j21
        if det == 0.0 or not math.isfinite(det):
            break
        dg = (j22 * r1 - j12 * r2) / det
        dgp = (-j21 * r1 + j11 * r2) / det
        # backtracking: take the largest of 1, 1/2, 1/4 ... of the Newton step that lowers the
        # residual, so Newton stays near its start instead of jumping to another orbit
        lam = 1.0
        accepted = False
        for _ in range(12):
            gn, gpn = g - lam * dg, gp - lam * dgp
            if math.isfinite(gn) and math.isfinite(gpn) and abs(gn) < 10.0:
                ge, gpe, n11, n12, n21, n22 = _flow(gn, gpn, eta, eta_a, a, b, z, omega, steps,
                                                    0.0)
                rn1, rn2 = ge - gn, gpe - gpn
                resn = math.hypot(rn1, rn2)
                if resn < res:
                    g, gp, r1, r2, res = gn, gpn, rn1, rn2, resn
                    m11, m12, m21, m22 = n11, n12, n21, n22
                    accepted = True
                    break
            lam *= 0.5
        if not accepted:
            break
    out[6], out[7] = max_iter, 0.0


@njit(cache=True)
def _shoot_many(starts, eta, eta_a, a, b, z, omega, steps, max_iter, tol, out):
    for i in range(starts.shape[0]):
        _shoot_one(starts[i, 0], starts[i, 1], eta, eta_a, a, b, z[i], omega[i], steps,
                   max_iter, tol, out[i])


@njit(cache=True)
def _sample_orbit(g, gp, eta, eta_a, a, b, z, omega, samples, out_g, out_gp):
    """States at ``samples`` equally spaced instants of one period.

    Integrated with STEPS_PER_PERIOD RK4 steps (rounded up to a multiple of ``samples``), the
    step of the shooting itself, so the sampled orbit is as accurate as the orbit found.
    """
    sub = max(1, -(-STEPS_PER_PERIOD // samples))
    period = 2.0 * math.pi / omega
    h = period / (samples * sub)
    tau = 0.0
    for k in range(samples):
        out_g[k] = g
        out_gp[k] = gp
        for _ in range(sub):
            g, gp = _flow_step(tau, g, gp, h, eta, eta_a, a, b, z, omega)
            tau += h


@njit(cache=True, inline="always")
def _flow_step(tau, g, gp, h, eta, eta_a, a, b, z, omega):
    k1 = _f(tau, g, gp, 1.0, 0.0, 0.0, 1.0, eta, eta_a, a, b, z, omega)
    k2 = _f(tau + 0.5 * h, g + 0.5 * h * k1[0], gp + 0.5 * h * k1[1], 1.0, 0.0, 0.0, 1.0,
            eta, eta_a, a, b, z, omega)
    k3 = _f(tau + 0.5 * h, g + 0.5 * h * k2[0], gp + 0.5 * h * k2[1], 1.0, 0.0, 0.0, 1.0,
            eta, eta_a, a, b, z, omega)
    k4 = _f(tau + h, g + h * k3[0], gp + h * k3[1], 1.0, 0.0, 0.0, 1.0,
            eta, eta_a, a, b, z, omega)
    return (g + h / 6.0 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]),
            gp + h / 6.0 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]))


@dataclass(frozen=True)
class Orbits:
    """Periodic orbits found by shooting, one per start (arrays of equal length).

    Attributes
    ----------
    converged : bool array
        Whether Newton found a periodic orbit from that start.
    g, gp : initial state at tau = 0 (drive phase 0)
    multipliers : (n, 2) complex Floquet multipliers
    stable : bool array, all |multipliers| < 1 (False where not converged)
    g1 : fundamental-harmonic displacement amplitude of the orbit (non-dimensional)
    g0 : mean displacement
    harmonic3 : third-harmonic amplitude of g' over the fundamental's
    mode : how stability is lost: "stable", "period-doubling", "fold/symmetry-breaking",
        "torus" or "none" (not converged)
    """

    converged: np.ndarray
    g: np.ndarray
    gp: np.ndarray
    multipliers: np.ndarray
    stable: np.ndarray
    g1: np.ndarray
    g0: np.ndarray
    harmonic3: np.ndarray
    mode: np.ndarray


def shoot(
    model,
    z,
    omega,
    starts: np.ndarray,
    *,
    steps: int = STEPS_PER_PERIOD,
    max_iter: int = 40,
    tol: float = 1e-10,
) -> Orbits:
    """Periodic orbits of eq 4.10 from each start state ``(g, g')`` at tau = 0.

    ``z`` is the signed excitation of the equation (``-|z|`` for A8's convention); ``z`` and
    ``omega`` broadcast against the starts.
    """
    return _run(_shoot_many, model, z, omega, starts, steps, max_iter, tol)


def _run(kernel, model, z, omega, starts, steps, max_iter, tol) -> Orbits:
    starts = np.atleast_2d(np.asarray(starts, dtype=float))
    n = starts.shape[0]
    z = np.broadcast_to(np.asarray(z, float), (n,)).copy()
    omega = np.broadcast_to(np.asarray(omega, float), (n,)).copy()
    out = np.zeros((n, 8))
    kernel(starts, model.eta, model.eta_a, model.a, model.b, z, omega, steps, max_iter, tol, out)
    return _orbits(model, z, omega, out)


def _mode(converged: bool, mult: np.ndarray) -> str:
    if not converged:
        return "none"
    mag = np.abs(mult)
    if np.all(mag < 1.0):
        return "stable"
    i = int(np.argmax(mag))
    mu = mult[i]
    if abs(mu.imag) > 1e-6 * abs(mu):
        return "torus"
    return "period-doubling" if mu.real < 0 else "fold/symmetry-breaking"


def one_term_start(g0, g1, psi, omega) -> np.ndarray:
    """State at tau = 0 of the one-term solution, for the simulator's (A8) sign of z.

    With ``+z cos`` the response is ``g0 + g1 cos(omega tau + psi)``; with ``-z`` it is shifted
    by half a period, ``g0 - g1 cos(omega tau + psi)``.
    """
    g = np.asarray(g0) - np.asarray(g1) * np.cos(psi)
    gp = np.asarray(g1) * np.asarray(omega) * np.sin(psi)
    return np.column_stack([g, gp])


@njit(cache=True)
def _shoot_branch(hb, eta, eta_a, a, b, z, omega, steps, max_iter, tol, out):
    """Shoot along an ordered branch, predicting each start from the last orbit's correction.

    start_i = one-term_i + (orbit_{i-1} - one-term_{i-1}): the one-term solution's error varies
    slowly along a branch. At a fold of the one-term curve (the excitation turns back) the
    correction is dropped: carried over, it would lead Newton onto the neighbouring branch.
    """
    dg, dgp = 0.0, 0.0
    last_dir = 0.0
    for i in range(hb.shape[0]):
        if i > 0:
            d = z[i] - z[i - 1]
            direction = 1.0 if d > 0 else (-1.0 if d < 0 else last_dir)
            if last_dir != 0.0 and direction != last_dir:
                dg, dgp = 0.0, 0.0
            last_dir = direction
        _shoot_one(hb[i, 0] + dg, hb[i, 1] + dgp, eta, eta_a, a, b, z[i], omega[i], steps,
                   max_iter, tol, out[i])
        if out[i, 7] < 0.5 and (dg != 0.0 or dgp != 0.0):
            _shoot_one(hb[i, 0], hb[i, 1], eta, eta_a, a, b, z[i], omega[i], steps, max_iter,
                       tol, out[i])
        if out[i, 7] > 0.5:
            dg, dgp = out[i, 0] - hb[i, 0], out[i, 1] - hb[i, 1]
        else:
            dg, dgp = 0.0, 0.0


def shoot_branch(model, z, omega, starts, *, steps: int = STEPS_PER_PERIOD, max_iter: int = 40,
                 tol: float = 1e-10) -> Orbits:
    """Like :func:`shoot`, for the ordered points of one branch (continuation predictor)."""
    return _run(_shoot_branch, model, z, omega, starts, steps, max_iter, tol)


def _orbits(model, z, omega, out) -> Orbits:
    n = out.shape[0]
    conv = out[:, 7] > 0.5
    mono = out[:, 2:6].reshape(n, 2, 2)
    mult = np.full((n, 2), np.nan + 0j)
    if conv.any():
        mult[conv] = np.linalg.eigvals(mono[conv])
    stable = conv & np.all(np.abs(mult) < 1.0, axis=1)
    g1 = np.full(n, np.nan)
    g0 = np.full(n, np.nan)
    h3 = np.full(n, np.nan)
    samples = 256
    sg = np.empty(samples)
    sgp = np.empty(samples)
    for i in np.nonzero(conv)[0]:
        _sample_orbit(out[i, 0], out[i, 1], model.eta, model.eta_a, model.a, model.b, z[i],
                      omega[i], samples, sg, sgp)
        spec = np.fft.rfft(sg) / samples
        g0[i] = spec[0].real
        g1[i] = 2 * abs(spec[1])
        vspec = np.fft.rfft(sgp)
        h3[i] = abs(vspec[3]) / max(abs(vspec[1]), 1e-300)
    mode = np.array([_mode(c, m) for c, m in zip(conv, mult, strict=True)], dtype=object)
    return Orbits(conv, out[:, 0], out[:, 1], mult, stable, g1, g0, h3, mode)


@dataclass(frozen=True)
class Verdict:
    """The exact check of a set of one-term solutions, aligned with them.

    matched : a periodic orbit of eq 4.10 was found near the one-term solution (and it is not
        the orbit of another, closer one-term solution)
    stable : the Floquet verdict (False where not matched)
    agrees : the slow flow's verdict equals the Floquet verdict (and matched)
    """

    orbits: Orbits
    matched: np.ndarray
    stable: np.ndarray
    agrees: np.ndarray

    @property
    def reliable(self) -> np.ndarray:
        """Where the one-term solution can be trusted: matched and same stability verdict."""
        return self.agrees


#: An orbit is symmetric when its mean displacement is within this share of its amplitude.
SYMMETRY_TOLERANCE = 0.01


def check(model, solutions, *, relative_tolerance: float = 0.3) -> Verdict:
    """Shoot from every one-term solution (A8's sign of z) and compare the verdicts.

    Asymmetric solutions come in mirror pairs (g -> -g, tau -> tau + T/2): one of each pair is
    shot and the other is its mirror image, so the pair always shares one verdict.
    """
    s = solutions
    starts = one_term_start(s.g0, s.g1, s.psi, s.omega)
    orbits = shoot(model, -s.z, s.omega, starts)
    orbits = _mirror_pairs(model, s, orbits, starts)
    rel = np.abs(orbits.g1 - s.g1) / np.maximum(s.g1, 1e-300)
    near = orbits.converged & (rel < relative_tolerance)
    # a symmetric solution matches only a symmetric orbit (mean displacement ~ 0), an
    # asymmetric one only an orbit offset to its own side
    symmetric_orbit = np.abs(orbits.g0) <= SYMMETRY_TOLERANCE * np.maximum(orbits.g1, 1e-300)
    near &= np.where(s.kind == 0, symmetric_orbit, np.sign(orbits.g0) == np.sign(s.g0))
    matched = near.copy()
    # two one-term solutions that converge onto one orbit: only the closer one keeps it
    for i in np.nonzero(near)[0]:
        same = np.nonzero(near & (s.level == s.level[i]) &
                          (np.abs(orbits.g - orbits.g[i]) < 1e-7) &
                          (np.abs(orbits.gp - orbits.gp[i]) < 1e-7))[0]
        if same.size > 1 and rel[i] > rel[same].min():
            matched[i] = False
    stable = matched & orbits.stable
    agrees = matched & (stable == s.stable)
    return Verdict(orbits, matched, stable, agrees)


def _mirror_pairs(model, s, orbits: Orbits, starts) -> Orbits:
    """Replace the weaker member of each asymmetric pair by the mirror of the other."""
    fields = {f: getattr(orbits, f).copy() for f in Orbits.__dataclass_fields__}
    samples = 256
    sg = np.empty(samples)
    sgp = np.empty(samples)
    for i in range(len(s)):
        if s.kind[i] != 1 or s.g0[i] <= 0:
            continue
        partner = np.nonzero((s.level == s.level[i]) & (s.kind == 1) &
                             (np.abs(s.g1 - s.g1[i]) <= 1e-12 * s.g1[i]) & (s.g0 < 0))[0]
        if partner.size != 1:
            continue
        j = int(partner[0])
        src, dst = (i, j) if orbits.converged[i] else (j, i)
        if not orbits.converged[src]:
            continue
        _sample_orbit(orbits.g[src], orbits.gp[src], model.eta, model.eta_a, model.a,
                      model.b, -s.z[src], s.omega[src], samples, sg, sgp)
        fields["converged"][dst] = True
        fields["g"][dst] = -sg[samples // 2]
        fields["gp"][dst] = -sgp[samples // 2]
        for f in ("multipliers", "stable", "g1", "harmonic3", "mode"):
            fields[f][dst] = fields[f][src]
        fields["g0"][dst] = -fields["g0"][src]
    return Orbits(**fields)
