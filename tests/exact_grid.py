"""Each orbit that ``rig predict`` reports, tested by a long independent integration.

A stable orbit is started 0.1% off and must be found again (fundamental velocity amplitude within
0.5%, mean displacement within 0.01 mm, the same symmetry); an unstable one is started 1e-6 off
and must be left. Orbits with a multiplier within 3% of the unit circle are counted apart: the
integration would need thousands of periods to decide.
"""

from __future__ import annotations

import math

import numpy as np

from analysis.exact import excitation_diagram, pair_with_one_term
from tests.reference import settle

NEAR = 0.03
MAX_PERIODS = 1500


def confirm(motor, f, force, diagram=None) -> dict:
    d = diagram or excitation_diagram(motor, f, force * 1.02)
    out = {"stable_confirmed": 0, "unstable_left": 0, "near_bifurcation": 0, "failed": [],
           "one_term_differences": [], "one_term_without_orbit": 0}
    orbits = d.orbits_at(force)
    for p in pair_with_one_term(motor, f, force, orbits):
        if p.orbit is None:
            out["one_term_without_orbit"] += 1
        elif p.orbit.stable and math.isfinite(p.difference):
            out["one_term_differences"].append(abs(p.difference))
    for o in orbits:
        mu = max(abs(m) for m in o.multipliers)
        if abs(mu - 1.0) < NEAR:
            out["near_bifurcation"] += 1
            continue
        scale = max(abs(o.start[0]), abs(o.start[1]) / (2 * math.pi * f), 1e-9)
        if o.stable:
            periods = min(MAX_PERIODS, math.ceil(math.log(1e-6) / math.log(mu)) + 8)
            periods += periods % 2  # whole periods of a period-2 orbit too
            start = (o.start[0] + 1e-3 * scale, o.start[1])
            v, offset, _ = settle(motor, f, force, start, periods)
            ok = (abs(v / o.velocity_amplitude - 1) < 5e-3 and abs(offset - o.offset) < 1e-5
                  and (abs(offset) < 1e-5) == o.symmetric or (o.symmetric and abs(offset) < 1e-5))
            if ok:
                out["stable_confirmed"] += 1
            else:
                out["failed"].append(("stable", o.family, o.velocity_amplitude, v, o.offset,
                                      offset))
        else:
            periods = min(MAX_PERIODS, math.ceil(math.log(1e4) / math.log(mu)) + 10)
            start = (o.start[0] + 1e-6 * scale, o.start[1])
            end = _strobe_distance(motor, f, force, start, o, periods)
            if end > 1e-3 * scale:
                out["unstable_left"] += 1
            else:
                out["failed"].append(("unstable", o.family, o.velocity_amplitude, end / scale))
    return out


def _strobe_distance(motor, f, force, start, o, periods) -> float:
    """Distance (m) of the state after ``periods`` periods from the orbit's own start."""
    from tests.reference import integrate_eq410

    tau_end = periods * 2 * math.pi / motor.omega_from_hz(f)
    sol = integrate_eq410(motor, f, force, tau_end / motor.omega0, motor.nondim_state(*start),
                          rtol=1e-9)
    g, gp = sol.sol(tau_end)
    d = motor.displacement(g) - o.start[0]
    return float(np.hypot(d, (motor.velocity(gp) - o.start[1]) / (2 * math.pi * f)))
