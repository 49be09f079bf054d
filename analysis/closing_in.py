"""Whether an integration that has not settled is closing in on a stable orbit, by shooting.

A start of :mod:`analysis.attractors` whose last sections do not repeat every period or every
other one is not yet classified: it may be on an attractor of a higher period, on none, or on
a lightly damped spiral onto a stable orbit (onto one of period 1, a multiplier near -1 makes
the sections alternate, one near ``exp(2 pi i / k)`` makes them turn by 1/k of a turn a period:
it reads as period 2 or k long before it has settled; onto one of period 3, a multiplier of
``P_3`` near -1 makes it read as period 6).

The test: Newton's method on ``P_k(x) = x`` (k = 1, 2, 3 for 12 sections) from the last
section. If it
converges on a *stable* orbit ``x*`` and the sections' distance to it, measured in the
eigenbasis of the orbit's monodromy matrix ``M``, shrinks from each section of the same phase
to the next (or is already below the period test's tolerance), the start is closing in on
``x*``. In that basis every component of a deviation
is multiplied by the modulus of its multiplier each period, so in the linear neighbourhood of
a stable orbit the distance can only shrink; sections on an attractor of their own (a period-5
orbit around ``x*``, a chaotic band) come back to where they were and fail the test.
"""

from __future__ import annotations

import numpy as np

#: Newton steps on P_k from the last section, and the largest step (share of the state size).
NEWTON_STEPS = 12
MAX_STEP = 0.3
TOLERANCE = 1e-10
#: Sections this close to the orbit (share of their size) are on it, shrinking or not: the
#: period test's own tolerance (analysis.attractors.TOLERANCE), met here by the exact orbit.
NEAR = 1e-5
#: Closer than this share of their size, sections are in the orbit's linear neighbourhood.
LINEAR = 0.1
#: At least this many sections of the same phase are compared (3 steps that all shrink): the
#: highest period tested is the sections' number over it (3 for 12 sections).
SAME_PHASE = 4


def closing_in(model, z: float, omega: float, sections: np.ndarray,
               max_period: int = 6) -> tuple[int, np.ndarray] | None:
    """(k, the orbit's k section points in the order the sections end on) if ``sections``
    (consecutive states at drive phase 0, non-dimensional, A8's signed ``z``) close in on a
    stable orbit of period k (the lowest, up to ``max_period`` and to a quarter of the
    sections), else None."""
    from analysis.periodic_map import PeriodMap

    sections = np.asarray(sections, float)
    size = max(float(np.max(np.abs(sections))), 1e-9)
    one = PeriodMap(model, "level", omega, 1)
    for k in range(1, min(max_period, sections.shape[0] // SAME_PHASE) + 1):
        shot = _newton(PeriodMap(model, "level", omega, k), sections[-1], -z, size)
        if shot is None:
            continue
        x, mono = shot
        mu, vec = np.linalg.eig(mono)
        if np.max(np.abs(mu)) >= 1.0:
            continue
        orbit = [x]  # x, P(x), ..., P^(k-1)(x)
        for _ in range(k - 1):
            orbit.append(orbit[-1] + one.evaluate(orbit[-1], -z)[0])
        if any(np.max(np.abs(q - x)) < 1e-7 * size for q in orbit[1:]):
            continue  # an orbit of a lower period again (not converged on from here)
        inv = np.linalg.inv(vec)
        same_phase = sections[::-1][::k][::-1]  # ..., k periods before the last, the last
        dist = [float(np.linalg.norm(inv @ (s - x))) for s in same_phase]
        off = float(np.max(np.abs(same_phase - x)))
        if off < NEAR * size or (off < LINEAR * size and all(np.diff(dist) < 0)):
            return k, np.array(orbit[1:] + [x])
    return None


def _newton(pmap, x0: np.ndarray, p: float, size: float):
    """(fixed point, monodromy matrix) of ``pmap`` from x0, or None."""
    x = np.array(x0, float)
    for _ in range(NEWTON_STEPS):
        residual, mono, _ = pmap.evaluate(x, p)
        try:
            step = np.linalg.solve(mono - np.eye(2), residual)
        except np.linalg.LinAlgError:
            return None
        big = float(np.max(np.abs(step)))
        if not np.isfinite(big):
            return None
        if big > MAX_STEP * size:  # damped: a long step is shortened, not taken whole
            step *= MAX_STEP * size / big
        x = x - step
        if big < TOLERANCE * size:
            return x, pmap.evaluate(x, p)[1]
    return None
