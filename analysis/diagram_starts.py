"""Where the branches of an exact diagram start, and the second method that checks them.

A branch is found only if some start reaches it. The starts, in order:

1. the equilibria at zero excitation (in level, from 0);
2. the one-term solutions at :data:`SEED_VALUES` values across the range and at every value
   asked, each shot to an exact orbit; a solution the shooting does not converge from is
   integrated long and shot from where it settles;
3. the attractors of long integrations from a grid of initial states
   (:mod:`analysis.attractors`) at every value asked (at most :data:`CENSUS_ASKED`, spread
   over them), at :data:`CENSUS_ACROSS` values across the range and at one above it, halfway
   into the stretch the branches are continued over: each periodic attractor of
   period 1 or 2 that no branch passes through is shot to an exact orbit and starts a branch
   (an isola is found this way: it is continued until it closes on itself);
4. after the branches are built, every range where none is stable is integrated again at its
   middle: an attractor found there starts a branch, and the diagram is built again.

The integrations' attractors of period 3 and more, and those not periodic, are kept with the
share of the starts that reach them: they are reported at their values, never dropped.
"""

from __future__ import annotations

import numpy as np

from analysis.attractors import Census, census
from analysis.theory import solve

#: Values across the range at which one-term solutions seed branches.
SEED_VALUES = 12
#: Values across the range integrated from a grid of starts, besides the values asked.
CENSUS_ACROSS = 6
#: At most this many of the values asked are integrated (spread over them).
CENSUS_ASKED = 8
#: Periods integrated from a one-term state the shooting did not converge from.
SETTLE_PERIODS = 200


def seed_values(bounds: tuple[float, float], asked) -> np.ndarray:
    lo, hi = bounds
    inside = [float(p) for p in asked if lo <= p <= hi]
    return np.unique(np.concatenate([np.linspace(lo, hi, SEED_VALUES + 2)[1:-1], inside]))


def census_values(bounds: tuple[float, float], asked, beyond: float | None = None) -> list[float]:
    """The values asked (at most :data:`CENSUS_ASKED`), :data:`CENSUS_ACROSS` across the
    range and, if given, ``beyond`` (above the range, where the branches are continued: an
    attractor whose basin is small at the top of the range can be larger there)."""
    lo, hi = bounds
    inside = sorted({float(p) for p in asked if lo <= p <= hi})
    if len(inside) > CENSUS_ASKED:
        inside = [inside[i] for i in np.linspace(0, len(inside) - 1, CENSUS_ASKED).round()
                  .astype(int)]
    across = list(np.linspace(lo, hi, CENSUS_ACROSS + 2)[1:-1])
    return inside + [p for p in across if all(abs(p - q) > 1e-3 * (hi - lo) for q in inside)] \
        + ([float(beyond)] if beyond is not None else [])


def one_term_states(model, z: float, omega: float):
    """(is symmetric, state at drive phase 0) of each one-term solution at (z, omega)."""
    sol = solve(model, abs(z), omega)
    for i in range(len(sol)):
        # A8's sign of z shifts the one-term phase by half a period
        g = sol.g0[i] - sol.g1[i] * np.cos(sol.psi[i])
        gp = sol.g1[i] * omega * np.sin(sol.psi[i])
        yield sol.kind[i] == 0, np.array([g, gp])


def settled(model, z: float, omega: float, p: float, x: np.ndarray) -> np.ndarray | None:
    """Where a long integration from ``x`` settles, if on an orbit of period 1 or 2."""
    c: Census = census(model, z, omega, p, starts=x.reshape(1, 2), periods=SETTLE_PERIODS)
    for a in c.attractors:
        if a.period in (1, 2):
            return a.sections[0]
    return None
