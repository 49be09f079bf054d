"""Benchmark (issue 24, "Must show"): a completeness census of the exact predictions.

Cases drawn at random (seeded) that no figure of the paper uses: frequencies 8-60 Hz, the four
springs and a fifth (150 kN/m), preload ratios 0-1.3, levels 0.5-80 mN. For each, the level
is asked alone as ``rig predict`` asks it (``excitation_diagram(..., asked=[F])``), and an
independent reference integrates eq 4.10 with scipy's ``solve_ivp`` (DOP853) from 30 random
initial states (displacement and velocity spanning the wells and beyond the largest one-term
amplitude, drawn apart from the census's own grid) over 320 periods: 296 at rtol 1e-4, the
last 24 at rtol 1e-9 with dense output. The last 12 strobes at drive phase 0 tell each end
state's period (1-6, or not periodic). A start not on a period-1 orbit there is tested by
shooting (its own Newton's method, on DOP853's variational equations): strobes closing in on a
stable orbit of period 1, 2 or 3 (the fixed point shot from the last strobe; their distance to
it, in the eigenbasis of its monodromy matrix, shrinking strobe by strobe, or all of them on
it to the period test's tolerance) count as that orbit. Without the test, a start off the
orbit by the transient's 1e-4 error, decaying by a multiplier near -0.9 (or turning by a third
of a turn a period), reads as period 2 (or 3) at the tolerance. Each distinct attractor scipy
reaches must be reported:

The strobes it is tested on come from a further 12 periods at rtol 1e-11.

- of period 1 or 2: a stable exact orbit of that period, fundamental velocity amplitude
  within 0.5% and mean displacement within 0.01 mm;
- of period 3-6, or not periodic: an attractor of that kind among those the census reports
  at the level.

Prints the counts (attractors, found, missed, by kind) and every miss. Also asks each level
as a point of a range (its level among five from 0.2x to 1.2x) and compares the stable sets.

    python tests/bench/bench_completeness.py [CASES]     (default 150; 27 min on 2 slow cores)
    python tests/bench/bench_completeness.py 150 --again OUTPUT   (only the cases OUTPUT flags)
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # for tests.reference

SPRINGS = (42.1e3, 99.8e3, 150e3, 337e3, 2370e3)
STARTS = 30
PERIODS = 320
#: Periods of the transient, integrated at rtol 1e-4 (the last PERIODS - TRANSIENT at 1e-9).
TRANSIENT = 296
STROBES = 12
#: A start still closing in on an orbit of period 1 or 2 after PERIODS is integrated at most
#: this many times PERIODS further (a lightly damped spiral reads as period 3-6 or not
#: periodic first).
EXTEND = 3


def draw_cases(n: int, seed: int = 24) -> list[tuple[float, float, float, float]]:
    rng = np.random.default_rng(seed)
    return [(float(rng.uniform(8, 60)), float(rng.choice(SPRINGS)),
             float(rng.uniform(0.0, 1.3)), float(rng.uniform(0.5e-3, 80e-3)))
            for _ in range(n)]


def _spread(strobes: np.ndarray) -> float:
    """How far the strobes are from repeating every period or every other one."""
    return min(float(np.max(np.abs(strobes[j:] - strobes[:-j]))) for j in (1, 2))


def _period(strobes: np.ndarray) -> int | None:
    size = max(float(np.max(np.abs(strobes))), 1e-12)
    for k in range(1, 7):
        if np.max(np.abs(strobes[k:] - strobes[:-k])) < 1e-5 * size:
            return k
    return None


def _shoot(args, omega, x0, k):
    """(fixed point, monodromy matrix) of the k-period map from x0 by Newton's method, the map
    and its Jacobian by DOP853 on the variational equations; None if it does not converge."""
    from scipy.integrate import solve_ivp

    from tests.reference import _variational

    x = np.array(x0, float)
    size = max(float(np.max(np.abs(x))), 1e-9)
    for _ in range(15):
        sol = solve_ivp(_variational, (0.0, 2 * math.pi * k / omega), [*x, 1.0, 0.0, 0.0, 1.0],
                        args=args, method="DOP853", rtol=1e-11, atol=1e-14)
        y = sol.y[:, -1]
        mono = y[2:].reshape(2, 2)
        step = np.linalg.solve(mono - np.eye(2), y[:2] - x)
        big = float(np.max(np.abs(step)))
        if not np.isfinite(big):
            return None
        if big < 1e-10 * size:
            return x, mono
        x = x - step * min(1.0, 0.3 * size / big)
    return None


def _closing_in(args, omega, strobes):
    """(k, orbit point) if the strobes close in on a stable orbit of period k = 1, 2 or 3 (at
    least 4 strobes of each phase): its fixed point by shooting from the last strobe, of no
    lower period, and their distance to it in the eigenbasis of its monodromy matrix
    shrinking from each strobe to the next of the same phase, from within a tenth of their
    size (or all of them on it to the period test's tolerance)."""
    size = float(np.max(np.abs(strobes)))
    for k in (1, 2, 3):
        shot = _shoot(args, omega, strobes[-1], k)
        if shot is None:
            continue
        x, mono = shot
        mu, vec = np.linalg.eig(mono)
        if np.max(np.abs(mu)) >= 1.0:
            continue
        if k > 1:  # of no lower period (1 divides 2 and 3): P_1(x) is not x
            from scipy.integrate import solve_ivp

            from tests.reference import eq410

            y = solve_ivp(eq410, (0.0, 2 * math.pi / omega), list(x), args=args,
                          method="DOP853", rtol=1e-11, atol=1e-14).y[:, -1]
            if np.max(np.abs(y - x)) < 1e-7 * size:
                continue
        inv = np.linalg.inv(vec)
        phase = strobes[::-1][::k][::-1]
        dist = [float(np.linalg.norm(inv @ (s - x))) for s in phase]
        off = float(np.max(np.abs(phase - x)))
        if off < 1e-5 * size or (off < 0.1 * size and all(np.diff(dist) < 0)):
            return k, x
    return None


def reference_attractors(motor, f, force, seed):
    """What scipy reaches from STARTS random states: [(period, v1 m/s, offset m)]."""
    from scipy.integrate import solve_ivp

    from analysis.theory import Model, solve
    from tests.reference import eq410, integrate_eq410

    model = Model.of(motor)
    omega = motor.omega_from_hz(f)
    wells = math.sqrt(-model.a / model.b) if model.a < 0 else 0.0
    sol = solve(model, motor.z_from_force(force), omega)
    reach = 1.5 * max([wells, math.cbrt(motor.z_from_force(force) / model.b),
                       *(abs(sol.g0[i]) + abs(sol.g1[i]) for i in range(len(sol)))])
    rng = np.random.default_rng(seed)
    period_tau = 2 * math.pi / omega
    c = motor.coefficients()
    z = -motor.z_from_force(force)
    out, shots = [], Counter()
    for _ in range(STARTS):
        g0 = rng.uniform(-reach, reach)
        v0 = rng.uniform(-reach * omega, reach * omega)
        # the transient at rtol 1e-4 (atol to the starts' size: a small orbit is resolved
        # too), then the last periods at 1e-9 with dense output
        first = solve_ivp(eq410, (0.0, TRANSIENT * period_tau), [g0, v0],
                          args=(c.eta, c.eta_a, c.a, c.b, z, omega), method="DOP853",
                          rtol=1e-4, atol=1e-7 * reach)
        if first.status != 0 or not np.all(np.isfinite(first.y[:, -1])):
            continue
        tau_end = (PERIODS - TRANSIENT) * period_tau
        r = integrate_eq410(motor, f, force, tau_end / motor.omega0, tuple(first.y[:, -1]),
                            rtol=1e-9)
        if r.status != 0:
            continue
        taus = tau_end - period_tau * np.arange(STROBES)[::-1]
        strobes = r.sol(taus).T
        k = _period(strobes)
        for _ in range(EXTEND):  # still closing in on a period-1 or -2 orbit: further
            if k in (1, 2):
                break
            more = integrate_eq410(motor, f, force, PERIODS * period_tau / motor.omega0,
                                   tuple(r.sol(tau_end)), rtol=1e-8)
            if more.status != 0:
                break
            later = more.sol(PERIODS * period_tau - period_tau * np.arange(STROBES)[::-1]).T
            if _spread(later) > 0.5 * _spread(strobes):
                break
            r, tau_end, strobes = more, PERIODS * period_tau, later
            k = _period(strobes)
        args = (c.eta, c.eta_a, c.a, c.b, z, omega)
        closing = None
        if k != 1:  # the shooting test on strobes of a finer integration (rtol 1e-11)
            fine = solve_ivp(eq410, (0.0, STROBES * period_tau), list(r.sol(tau_end)),
                             args=args, method="DOP853", rtol=1e-11, atol=1e-14 * reach,
                             dense_output=True)
            closing = _closing_in(args, omega, fine.sol(period_tau * np.arange(STROBES)).T)
        if closing is not None:  # not settled, but closing in on an orbit: measure the orbit
            k, x = closing
            shots[k] += 1
            tau_end = k * period_tau
            r = solve_ivp(eq410, (0.0, tau_end), list(x), args=args, method="DOP853",
                          rtol=1e-11, atol=1e-14, dense_output=True)
        cycles = k if closing else 12 if k is None else k * max(1, 12 // k)
        tau = np.linspace(tau_end - cycles * period_tau, tau_end, cycles * 128, endpoint=False)
        g, gp = r.sol(tau)
        c1 = 2.0 / tau.size * np.sum(gp * np.exp(-1j * omega * tau))
        out.append((k, float(motor.velocity(abs(c1))), float(np.mean(g)) * motor.length))
    return out, shots


def one_case(args):
    i, (f, spring, ratio, force) = args
    from analysis.census_report import census_at
    from analysis.exact import excitation_diagram
    from sim.motor import MotorParams

    motor = MotorParams().with_spring(spring).with_preload_ratio(ratio)
    t0 = time.perf_counter()
    d = excitation_diagram(motor, f, force * 1.02, asked=[force])
    stable = [o for o in d.orbits_at(force) if o.stable]
    others = census_at(d, force).others
    took = time.perf_counter() - t0
    levels = np.append(np.linspace(0.2 * force, 1.2 * force, 5), force)
    ranged = excitation_diagram(motor, f, levels.max() * 1.02, asked=levels)
    ranged_stable = sorted(o.velocity_amplitude for o in ranged.orbits_at(force) if o.stable)
    same = len(ranged_stable) == len(stable) and np.allclose(
        ranged_stable, sorted(o.velocity_amplitude for o in stable), rtol=1e-4)
    seen, rows = [], []
    reached, shots = reference_attractors(motor, f, force, seed=1000 + i)
    for k, v, off in reached:
        key = (k, round(v, 6), round(off, 7))
        if any(s[0] == k and (k is None or abs(s[1] / v - 1) < 1e-3 and abs(s[2] - off) < 1e-6)
               for s in seen):
            continue
        seen.append(key)
        if k in (1, 2):
            ok = any(o.period == k and abs(o.velocity_amplitude / v - 1) < 5e-3
                     and abs(o.offset - off) < 1e-5 for o in stable)
        else:
            ok = any(r.period == k for r in others)
        rows.append((k, v, off, ok))
    return i, (f, spring, ratio, force), rows, same, took, shots


def flagged(cases, path: str) -> list[int]:
    """The indices of the cases an earlier output of this bench lists as MISSED or DIFFERS."""
    import re

    out = set()
    for line in Path(path).read_text().splitlines():
        m = re.search(r"(MISSED|DIFFERS)[^:]*: ([0-9.]+) Hz, ([0-9.]+) kN/m, preload ([0-9.]+), "
                      r"([0-9.]+) mN", line)
        if m:
            f, k, r, lev = (float(m.group(i)) for i in range(2, 6))
            out |= {i for i, (cf, ck, cr, cl) in enumerate(cases)
                    if abs(cf - f) < 0.006 and abs(ck / 1e3 - k) < 0.06
                    and abs(cr - r) < 6e-4 and abs(cl * 1e3 - lev) < 0.006}
    return sorted(out)


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 150
    cases = draw_cases(n)
    todo = list(enumerate(cases))  # each case keeps its index: its starts' seed
    if len(sys.argv) > 2:  # --again OUTPUT: only the cases an earlier run flagged
        keep = flagged(cases, sys.argv[-1])
        print(f"{len(keep)} of {n} cases flagged in {sys.argv[-1]}: run again")
        todo = [todo[i] for i in keep]
        n = len(todo)
    t0 = time.perf_counter()
    counts, found, misses, not_same, times = Counter(), Counter(), [], [], []
    shot = Counter()
    workers = min(2, os.cpu_count() or 1)
    with ProcessPoolExecutor(workers) as pool:
        for done, (_i, case, rows, same, took, shots) in enumerate(
                pool.map(one_case, todo), 1):
            times.append(took)
            shot.update(shots)
            if not same:
                not_same.append(case)
            for k, v, off, ok in rows:
                kind = "not periodic" if k is None else f"period {k}"
                counts[kind] += 1
                found[kind] += ok
                if not ok:
                    misses.append((case, kind, v, off))
            if done % 10 == 0:
                print(f"  {done}/{n} cases, {time.perf_counter() - t0:.0f} s", flush=True)
    total, hit = sum(counts.values()), sum(found.values())
    print(f"{n} cases, {total} attractors reached by scipy from {STARTS} starts each; "
          f"{hit} reported, {total - hit} missed ({time.perf_counter() - t0:.0f} s)")
    print(f"  of the {STARTS * n} starts, {sum(shot.values())} had not settled at the end but "
          "were closing in on a stable orbit (shooting from the last strobe, distance "
          "shrinking in the orbit's eigenbasis): "
          + ", ".join(f"{shot[k]} on period {k}" for k in sorted(shot)))
    for kind in sorted(counts):
        print(f"  {kind:<13} {counts[kind]:4d} reached, {found[kind]:4d} reported, "
              f"{counts[kind] - found[kind]:3d} missed")
    for (f, spring, ratio, force), kind, v, off in misses:
        print(f"  MISSED {kind}: {f:.2f} Hz, {spring / 1e3:g} kN/m, preload {ratio:.3f}, "
              f"{force * 1e3:.2f} mN: {v * 1e3:.2f} mm/s, offset {off * 1e3:+.3f} mm")
    print(f"range independence: {n - len(not_same)} of {n} cases give the same stable set "
          "alone and as a point of a range")
    for f, spring, ratio, force in not_same:
        print(f"  DIFFERS: {f:.2f} Hz, {spring / 1e3:g} kN/m, preload {ratio:.3f}, "
              f"{force * 1e3:.2f} mN")
    t = np.array(times)
    print(f"time of one level asked alone, complete: median {np.median(t):.2f} s, "
          f"max {t.max():.2f} s (target 1 s)")


if __name__ == "__main__":
    main()
