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


class Shooter:
    """:func:`closing_in` at one (z, omega), remembering the orbits it found: a start closing
    in on one of them is told so by the distance test alone, without shooting again."""

    def __init__(self, model, z: float, omega: float, max_period: int = 6):
        self.model, self.z, self.omega, self.max_period = model, z, omega, max_period
        self.known: list[tuple[np.ndarray, list[np.ndarray]]] = []  # (points, their E^-1)
        #: boxes of sections that close in on nothing: sections whose box overlaps one are
        #: not tried again (the members of one chaotic or higher-period attractor; a start
        #: spiralling onto an orbit inside such a box stays what the integration read)
        self.nothing: list[tuple[np.ndarray, np.ndarray]] = []

    def __call__(self, sections: np.ndarray) -> tuple[int, np.ndarray] | None:
        sections = np.asarray(sections, float)
        size = max(float(np.max(np.abs(sections))), 1e-9)
        for points, invs in self.known:
            k = points.shape[0]
            same_phase = sections[::-1][::k][::-1]
            for j, (q, inv) in enumerate(zip(points, invs, strict=True)):
                if _shrinking(same_phase, q, inv, size):
                    return k, np.roll(points, -(j + 1), axis=0)  # ending on q
        lo, hi = sections.min(axis=0), sections.max(axis=0)
        if any(np.all(lo <= b) and np.all(a <= hi) for a, b in self.nothing):
            return None
        found = closing_in(self.model, self.z, self.omega, sections, self.max_period)
        if found is None:
            self.nothing.append((lo, hi))
        else:
            from analysis.periodic_map import PeriodMap

            k, points = found
            pmap = PeriodMap(self.model, "level", self.omega, k)
            invs = [np.linalg.inv(np.linalg.eig(pmap.evaluate(q, -self.z)[1])[1])
                    for q in points]
            self.known.append((points, invs))
        return found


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
        shot = newton(PeriodMap(model, "level", omega, k), sections[-1], -z, size)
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
        if _shrinking(sections[::-1][::k][::-1], x, np.linalg.inv(vec), size):
            return k, np.array(orbit[1:] + [x])
    return None


def _shrinking(same_phase: np.ndarray, x: np.ndarray, inv: np.ndarray, size: float) -> bool:
    """Sections of one phase (in time order) on the orbit point x to the period test's
    tolerance, or closing in on it from its linear neighbourhood: their distance in the
    eigenbasis (``inv``: the inverse of the eigenvector matrix) shrinking at every period."""
    off = float(np.max(np.abs(same_phase - x)))
    if off < NEAR * size:
        return True
    if off >= LINEAR * size:
        return False
    dist = [float(np.linalg.norm(inv @ (s - x))) for s in same_phase]
    return bool(np.all(np.diff(dist) < 0))


def newton(pmap, x0: np.ndarray, p: float, size: float, max_step: float | None = MAX_STEP):
    """(fixed point, monodromy matrix) of ``pmap`` from x0 by Newton's method (at most
    :data:`NEWTON_STEPS` steps, to :data:`TOLERANCE` of ``size``; a step longer than
    ``max_step`` times ``size`` is shortened, None: never), or None."""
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
        if max_step is not None and big > max_step * size:  # damped: shortened, not whole
            step *= max_step * size / big
        x = x - step
        if big < TOLERANCE * size:
            return x, pmap.evaluate(x, p)[1]
    return None
