"""What the brute-force integrations (:mod:`analysis.attractors`) reached at one level or
frequency, in physical units, each attractor matched to the exact orbit it sits on.

A periodic attractor of period 1 or 2 that matches no orbit of the diagram is a *miss* of the
continuation; one of a higher period, or not periodic, is reported as such (its share of the
starts and the range of its peak velocity), never dropped. A negative statement of
``rig predict`` ("not a response to expect", "no stable periodic orbit of period 1 or 2") is
printed with the census of its level beside it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from analysis.attractors import Census, census
from analysis.exact import ExactDiagram, ExactOrbit
from analysis.theory import Model

#: A section point and an orbit's start are the same state to this, relative to its size.
MATCH = 1e-3
#: Periods integrated further from an attractor that shooting did not converge from.
FURTHER_PERIODS = 600


@dataclass(frozen=True)
class Reached:
    period: int | None  # None: not periodic within the integration
    share: float
    starts: int
    peak_velocity: tuple[float, float]  # m/s, least and largest over its last periods
    orbit: ExactOrbit | None  # the exact orbit it sits on (period 1 or 2)
    #: Periodic to the integration's tolerance, but no periodic orbit is there: shooting from
    #: its section points does not converge on a stable one, also after a further integration
    #: (a trajectory lingering where an orbit was, just past a fold, drifts that slowly)
    drifting: bool = False

    def label(self) -> str:
        lo, hi = (v * 1e3 for v in self.peak_velocity)
        peak = f"peak velocity {lo:.1f} mm/s" if hi - lo < 0.05 * max(hi, 1e-9) else \
            f"peak velocity {lo:.1f}-{hi:.1f} mm/s"
        if self.orbit is not None:
            o = self.orbit
            what = f"the {o.velocity_amplitude * 1e3:.1f} mm/s {o.family} orbit"
            if not o.symmetric:
                what += f" at {o.offset * 1e3:+.2f} mm"
        elif self.drifting:
            what = ("still drifting at the end of the integration, on no periodic orbit "
                    "(shooting does not converge there: past a fold, the ghost of its orbit)")
        elif self.period is None:
            what = ("not periodic within the integration (chaotic, of a period above 6, or "
                    "still settling)")
        elif self.period <= 2:
            what = f"period {self.period}, on no branch of the diagram"
        else:
            what = f"period {self.period}"
        return f"{what} ({peak}): {self.share:.0%} of the starts"


@dataclass(frozen=True)
class CensusReport:
    value: float  # N (a level) or Hz (a frequency)
    starts: int
    reached: list[Reached]

    @property
    def missed(self) -> list[Reached]:
        """Periodic attractors of period 1 or 2 that no branch of the diagram has."""
        return [r for r in self.reached if r.period in (1, 2) and r.orbit is None]

    @property
    def others(self) -> list[Reached]:
        """Attractors of a period above 2, or not periodic."""
        return [r for r in self.reached if r.period is None or r.period > 2]


def report(d: ExactDiagram, c: Census) -> CensusReport:
    m = d.motor
    value = float(m.force_from_z(c.p)) if d.parameter == "excitation" else \
        float(c.p * m.omega0 / (2 * np.pi))
    scale = np.array([m.length, m.length * m.omega0])
    orbits = [o for o in d.orbits_at(value) if o.stable]
    vel = m.length * m.omega0
    out = []
    for a in c.attractors:
        match, drifting = None, False
        if a.period in (1, 2):
            match = _match(a.sections, a.period, orbits, scale)
            if match is None:  # settled slowly? its section points shot to the exact orbit
                exact = _shot(d, a.sections, a.period, c.p)
                if exact is None:  # integrated further, and shot again
                    later = _further(d, a.sections[0], a.period, c.p)
                    exact = None if later is None else _shot(d, later, a.period, c.p)
                drifting = exact is None
                match = None if exact is None else _match(exact, a.period, orbits, scale)
        out.append(Reached(None if drifting else a.period, a.share, a.starts,
                           (a.peak_velocity[0] * vel, a.peak_velocity[1] * vel),
                           None if match is None else match[1], drifting))
    return CensusReport(value, c.starts, out)


def _z_omega(d: ExactDiagram, p: float) -> tuple[float, float]:
    """(signed z, omega) of eq 4.10 at the diagram's parameter value p (A8's sign)."""
    return (-p, d.raw.fixed) if d.parameter == "excitation" else (-d.raw.fixed, p)


def _match(sections: np.ndarray, period: int, orbits, scale) -> tuple | None:
    size = max(float(np.max(np.abs(sections))), 1e-9)
    match = None
    for o in orbits:
        if o.period != period:
            continue
        start = np.array(o.start) / scale
        dist = float(np.min(np.max(np.abs(sections - start), axis=1)))
        if dist < MATCH * size and (match is None or dist < match[0]):
            match = (dist, o)
    return match


def _further(d: ExactDiagram, x: np.ndarray, period: int, p: float) -> np.ndarray | None:
    """The section points of what an integration of :data:`FURTHER_PERIODS` more periods
    from ``x`` settles on, if of ``period``."""
    from analysis.attractors import census

    z, omega = _z_omega(d, p)
    c = census(Model.of(d.motor), z, omega, p, starts=np.reshape(x, (1, 2)),
               periods=FURTHER_PERIODS)
    return next((a.sections for a in c.attractors if a.period == period), None)


def _shot(d: ExactDiagram, sections: np.ndarray, period: int, p: float) -> np.ndarray | None:
    """Each section point refined by Newton's method on ``P_k(x) = x``; None if it does not
    converge (in at most ``analysis.closing_in.NEWTON_STEPS`` steps, to 1e-10 of the orbit's
    size) or
    converges on an unstable orbit (not what an integration settles on)."""
    from analysis.closing_in import newton
    from analysis.periodic_map import PeriodMap

    pmap = PeriodMap(Model.of(d.motor), "level" if d.parameter == "excitation" else "omega",
                     d.raw.fixed, period)
    size = max(float(np.max(np.abs(sections))), 1e-9)
    out = []
    for x0 in sections:
        shot = newton(pmap, x0, p, size, max_step=None)  # undamped, as the sections are near
        if shot is None:
            return None
        if float(np.max(np.abs(np.linalg.eigvals(shot[1])))) >= 1.0:
            return None
        out.append(shot[0])
    return np.array(out)


def census_at(d: ExactDiagram, value: float) -> CensusReport:
    """The census the diagram made at ``value`` (N or Hz), or a new one there."""
    m = d.motor
    p = m.z_from_force(value) if d.parameter == "excitation" else m.omega_from_hz(value)
    for c in d.raw.censuses:
        if abs(c.p - p) <= 1e-9 * max(abs(p), 1e-12):
            return report(d, c)
    z, omega = _z_omega(d, p)
    return report(d, census(Model.of(m), z, omega, p))
