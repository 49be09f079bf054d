"""Benchmark (issue 3): harmonic-balance curve, Floquet check of a curve, filtering + windows.

Targets: a 1000-level curve with all branches and slow-flow stability in <= 50 ms; the Floquet
check of a whole curve in <= 2 s; filtering and windowed FFT of a 333 s, 3-channel record at
4096 S/s in <= 0.5 s. Run: ``python tests/bench/bench_analysis.py``. Not a timed test.
"""

from __future__ import annotations

import time

import numpy as np

from analysis import floquet
from analysis.filters import zero_phase_lowpass
from analysis.prediction import predict_curve
from analysis.spectral import WindowSpec, windowed_harmonics
from analysis.theory import Model, solve
from sim.motor import paper_motor


def best_of(fn, repeat=5):
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main():
    motor = paper_motor(kappa=0.0053, preload_ratio=1.10)  # bistable: the most branches
    m = Model.of(motor)
    w = motor.omega_from_hz(16.0)
    z = motor.z_from_force(np.linspace(0.04e-3, 40e-3, 1000))
    solve(m, z, w)
    t, sol = best_of(lambda: solve(m, z, w))
    print(f"harmonic balance, 1000 levels, all branches + slow-flow stability: "
          f"{t * 1e3:.1f} ms for {len(sol)} solutions (target <= 50 ms)")

    floquet.check(m, solve(m, z[:10], w))  # compile
    t, v = best_of(lambda: floquet.check(m, sol), repeat=1)
    print(f"Floquet check of every one of those {len(sol)} solutions: {t:.2f} s")
    predict_curve(motor, 16.0, 40e-3, points=50)
    t, branches = best_of(lambda: predict_curve(motor, 16.0, 40e-3, points=400), repeat=3)
    npts = sum(b.excitation.size for b in branches)
    print(f"Floquet-checked curve (all branches, {npts} orbits by continuation): {t:.2f} s "
          f"(target <= 2 s)")

    rate = 4096.0
    n = int(333.3 * rate)
    rng = np.random.default_rng(0)
    tt = np.arange(n) / rate
    x = np.vstack([np.cos(2 * np.pi * 16 * tt), 0.1 * np.sin(2 * np.pi * 16 * tt),
                   1e-3 * np.cos(2 * np.pi * 16 * tt)]) + 1e-3 * rng.standard_normal((3, n))

    def pipeline():
        y = zero_phase_lowpass(x, rate)
        return windowed_harmonics(y, rate, 16.0, WindowSpec("rect", cycles=8, overlap=0.5),
                                  n_harmonics=5)

    t, r = best_of(pipeline, repeat=3)
    print(f"zero-phase 6th-order low-pass + {r.start.size} windows x 5 harmonics of a 333 s, "
          f"3-channel, 4096 S/s record: {t:.3f} s (target <= 0.5 s)")


if __name__ == "__main__":
    main()
