"""One branch of a bifurcation diagram of eq 4.10 and the bifurcations located on it
(non-dimensional; ``analysis.exact`` turns them into physical units)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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
