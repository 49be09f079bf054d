"""Benchmark (issue 11, "Must show"): every orbit ``rig predict`` reports on a grid of 360 cases
(frequencies 10-60 Hz, the four springs, preload ratios 0 to 1.3, levels 1-60 mN) tested by a
long independent integration (scipy's DOP853, ``tests/exact_grid.py``): each stable orbit found
again from a perturbed start (amplitude within 0.5%, offset within 0.01 mm, same symmetry),
each unstable orbit left. Prints the counts and every failure.

Run: ``python tests/bench/bench_exact_grid.py`` (about 10 minutes on 2 cores; not in the suite,
which runs 12 of these cases).
"""

from __future__ import annotations

import itertools
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # for tests.exact_grid

from analysis.exact import excitation_diagram  # noqa: E402
from sim.motor import paper_motor  # noqa: E402
from tests.exact_grid import confirm  # noqa: E402

SPRINGS = (42.1e3, 99.8e3, 337e3, 2370e3)  # the four springs of Table 1
RATIOS = (0.0, 0.5, 0.95, 1.1, 1.3)
FREQUENCIES = (10.0, 20.0, 30.0, 40.0, 50.0, 60.0)
LEVELS = (1e-3, 12e-3, 60e-3)


def one(case):
    spring, ratio, f = case
    motor = paper_motor(spring_stiffness=spring, preload_ratio=ratio)
    d = excitation_diagram(motor, f, 61e-3)
    rows = []
    for force in LEVELS:
        c = confirm(motor, f, force, d)
        chaotic = any(a <= force <= b for a, b in d.no_stable_orbit)
        rows.append((spring, ratio, f, force, c, chaotic))
    return rows


def main() -> int:
    cases = list(itertools.product(SPRINGS, RATIOS, FREQUENCIES))
    t0 = time.perf_counter()
    totals = {"stable_confirmed": 0, "unstable_left": 0, "near_bifurcation": 0, "failed": 0}
    n_cases = no_stable = without = 0
    diffs = []
    with ProcessPoolExecutor(2) as pool:
        for rows in pool.map(one, cases):
            for spring, ratio, f, force, c, chaotic in rows:
                n_cases += 1
                no_stable += chaotic
                for k in ("stable_confirmed", "unstable_left", "near_bifurcation"):
                    totals[k] += c[k]
                totals["failed"] += len(c["failed"])
                diffs += c["one_term_differences"]
                without += c["one_term_without_orbit"]
                for fail in c["failed"]:
                    print(f"FAILED {spring / 1e3:g} kN/m, ratio {ratio}, {f:g} Hz, "
                          f"{force * 1e3:g} mN: {fail}")
            print(f"{n_cases} cases, {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    print(f"cases: {n_cases} ({no_stable} inside a range with no stable orbit of period 1 or 2)")
    print(f"stable orbits confirmed by the long integration: {totals['stable_confirmed']}")
    print(f"unstable orbits left by it: {totals['unstable_left']}")
    print(f"orbits within 3% of the unit circle (not decided): {totals['near_bifurcation']}")
    print(f"failures: {totals['failed']}")
    d = np.array(diffs)
    print(f"one-term amplitude against the {d.size} stable exact orbits it pairs with: median "
          f"{np.median(d):.1%}, 90th percentile {np.percentile(d, 90):.1%}, largest {d.max():.1%}"
          f"; {np.mean(d > 0.05):.0%} of them off by more than 5%")
    print(f"one-term solutions with no exact orbit near them: {without}")
    print(f"wall time: {time.perf_counter() - t0:.0f} s")
    return 0 if totals["failed"] == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
