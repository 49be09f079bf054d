"""One branch of a bifurcation diagram of eq 4.10 and the bifurcations located on it
(non-dimensional; ``analysis.exact`` turns them into physical units), and how a branch is
measured from its continuation's trace (multipliers, harmonics, symmetry)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Samples per period of an orbit, for its harmonics.
SAMPLES_PER_PERIOD = 256

#: The three families, each continued on its own map: symmetric period-1 orbits on the
#: half-period map, asymmetric period-1 orbits on the period map, period-2 orbits on the map
#: over two periods.
SYMMETRIC, ASYMMETRIC, PERIOD_2 = "symmetric", "asymmetric", "period-2"


@dataclass(frozen=True)
class Bifurcation:
    kind: str  # "fold", "pitchfork", "branch-point", "period-doubling", "torus"
    parameter: float
    state: tuple[float, float]
    multipliers: tuple[complex, complex]  # of the orbit's monodromy matrix
    branch: int
    period: int
    g1: float  # the orbit's drive-frequency harmonic of g there
    index: int  # between the branch's points index and index + 1


@dataclass(frozen=True)
class Branch:
    """One branch, its points in order, non-dimensional."""

    family: str  # SYMMETRIC, ASYMMETRIC or PERIOD_2
    p: np.ndarray
    x: np.ndarray  # (n, 2) state at drive phase 0
    multipliers: np.ndarray  # (n, 2) complex, of the monodromy matrix over the orbit's period
    stable: np.ndarray
    g1: np.ndarray  # drive-frequency harmonic of g (amplitude)
    g0: np.ndarray  # mean of g
    gp_half_range: np.ndarray  # half the peak-to-peak of g'
    subharmonic: np.ndarray  # half-frequency harmonic of g (period 2; 0 for period 1)
    cross_well: np.ndarray  # g changes sign over the orbit (both wells of a bistable beam)
    end: str  # why the continuation stopped

    @property
    def period(self) -> int:
        return 2 if self.family == PERIOD_2 else 1

    @property
    def symmetric(self) -> bool:
        return self.family == SYMMETRIC


def multipliers(family: str, mono: np.ndarray) -> np.ndarray:
    """Floquet multipliers over the orbit's period (for the half map, mu = lambda^2)."""
    mu = np.linalg.eigvals(mono)
    return mu * mu if family == SYMMETRIC else mu


def measure(maps, trace, family: str) -> Branch:
    """The branch of ``trace`` (an ``analysis.continuation.Trace``) on the period maps
    ``maps`` of its family: multipliers, stability, harmonics of g, symmetry."""
    n = len(trace.points)
    k = 2 if family == PERIOD_2 else 1
    pmap = maps[PERIOD_2 if k == 2 else ASYMMETRIC]
    samples = SAMPLES_PER_PERIOD * k
    p = np.array([q.p for q in trace.points])
    x = np.array([q.x for q in trace.points])
    mult = np.array([multipliers(family, q.mono) for q in trace.points])
    g1, g0, vh, sub, cross = (np.empty(n) for _ in range(5))
    for i, q in enumerate(trace.points):
        g, gp = pmap.sample(q.x, q.p, samples)
        spec = np.fft.rfft(g) / samples
        g0[i] = spec[0].real
        g1[i] = 2 * abs(spec[k])
        sub[i] = 2 * abs(spec[1]) if k == 2 else 0.0
        vh[i] = 0.5 * (gp.max() - gp.min())
        cross[i] = g.min() < 0.0 < g.max()
    # a bifurcation point (a multiplier on the unit circle) counts as stable: it bounds a range
    stable = np.all(np.abs(mult) < 1.0 + 1e-6, axis=1)
    return Branch(family, p, x, mult, stable, g1, g0, vh, sub, cross.astype(bool), trace.end)
