"""Benchmark (issues 11 and 24): the exact bifurcation diagram, completeness checks included
(the attractors of long integrations as starts), against the one-term harmonic balance.

1. The full exact diagram in level (0-60 mN, all branches, bifurcations located) at one
   frequency, for six specimens: wall time (target: at most 3 s each).
2. An exact frequency response 5-80 Hz with all branches at 10 mN: wall time (target: at
   most 6 s each).
3. Against the one-term harmonic balance on the same grid: its time, and the largest
   difference of amplitude between a stable exact orbit and its one-term partner.
4. One level asked alone, complete (the three cases of issue 24): what ``rig predict`` computes
   for it (target: at most 1 s each).

Run: ``python tests/bench/bench_exact.py``. Not a timed test. The first call compiles the
kernels (cached afterwards); it is made before timing.
"""

from __future__ import annotations

import time

import numpy as np

from analysis.exact import excitation_diagram, frequency_diagram, pair_with_one_term
from analysis.theory import Model, branches_against_excitation, solve
from sim.motor import paper_motor

CASES = [(42.1e3, 0.95, 16.0), (337e3, 1.10, 16.0), (42.1e3, 1.10, 26.0),
         (337e3, 1.10, 10.0), (99.8e3, 1.10, 26.0), (2370e3, 0.0, 40.0)]


def worst_difference(d, motor, f_of, force_of, points):
    worst = 0.0
    for x in points:
        orbits = d.orbits_at(x)
        for p in pair_with_one_term(motor, f_of(x), force_of(x), orbits):
            if p.orbit is not None and p.orbit.stable and np.isfinite(p.difference):
                worst = max(worst, abs(p.difference))
    return worst


def main() -> None:
    excitation_diagram(paper_motor(), 16.0, 10e-3)  # compile
    print("level diagrams 0-60 mN (target <= 3 s each)")
    print(f"{'spring kN/m':>11} {'ratio':>5} {'Hz':>4} {'exact s':>8} {'branches':>8} "
          f"{'bifs':>5} {'one-term s':>10} {'ratio':>6} {'max |diff|':>10}")
    for spring, ratio, f in CASES:
        motor = paper_motor(spring_stiffness=spring, preload_ratio=ratio)
        t0 = time.perf_counter()
        d = excitation_diagram(motor, f, 60e-3)
        te = time.perf_counter() - t0
        m = Model.of(motor)
        t0 = time.perf_counter()
        branches_against_excitation(m, motor.omega_from_hz(f), motor.z_from_force(60e-3))
        to = time.perf_counter() - t0
        diff = worst_difference(d, motor, lambda x, f=f: f, lambda x: x,
                                np.linspace(1e-3, 60e-3, 60))
        print(f"{spring / 1e3:11g} {ratio:5.2f} {f:4g} {te:8.2f} {len(d.branches):8d} "
              f"{len(d.bifurcations):5d} {to:10.4f} {te / to:6.0f}x {diff:10.1%}")
    print("\nfrequency responses 5-80 Hz at 10 mN (target <= 6 s each)")
    print(f"{'spring kN/m':>11} {'ratio':>5} {'exact s':>8} {'branches':>8} {'bifs':>5} "
          f"{'one-term s':>10} {'max |diff|':>10}")
    for spring, ratio, _ in CASES:
        motor = paper_motor(spring_stiffness=spring, preload_ratio=ratio)
        t0 = time.perf_counter()
        d = frequency_diagram(motor, 10e-3, 5.0, 80.0)
        te = time.perf_counter() - t0
        t0 = time.perf_counter()
        solve(Model.of(motor), motor.z_from_force(10e-3),
              np.linspace(motor.omega_from_hz(5.0), motor.omega_from_hz(80.0), 600))
        to = time.perf_counter() - t0
        diff = worst_difference(d, motor, lambda x: x, lambda x: 10e-3,
                                np.linspace(5.5, 79.5, 75))
        print(f"{spring / 1e3:11g} {ratio:5.2f} {te:8.2f} {len(d.branches):8d} "
              f"{len(d.bifurcations):5d} {to:10.4f} {diff:10.1%}")

    print("\none level asked alone, complete (target <= 1 s each)")
    for name, f, spring, ratio, force in (("Fig 6", 16.0, 42.1e3, 0.95, 5.82e-3),
                                          ("Fig 7d", 26.0, 42.1e3, 1.10, 30.4e-3),
                                          ("30 Hz", 30.0, 99.8e3, 1.10, 25e-3)):
        motor = paper_motor().with_spring(spring).with_preload_ratio(ratio)
        t0 = time.perf_counter()
        d = excitation_diagram(motor, f, force * 1.02, asked=[force])
        stable = [o.velocity_amplitude * 1e3 for o in d.orbits_at(force) if o.stable]
        te = time.perf_counter() - t0
        print(f"{name:>7} {force * 1e3:6.2f} mN {te:6.2f} s; stable orbits (mm/s): "
              + ", ".join(f"{v:.1f}" for v in stable))


if __name__ == "__main__":
    main()
