"""The exact bifurcation diagram of eq 4.10 in excitation level or in drive frequency.

Every branch of period-1 orbits in the range, with its Floquet multipliers and its located
bifurcations, and the period-2 branches born at its period doublings:

1. **Starts** (``analysis.diagram_starts``): the equilibria at zero excitation, the one-term
   solutions at a dozen values across the range and at every value asked, and the attractors
   of long integrations from a grid of initial states at the values asked and across the
   range, each shot to an exact orbit: each orbit no branch passes through starts a branch,
   continued both ways (the high branch of a hardening resonance, the cross-well orbit of a
   bistable beam, an isola). Ranges left with no stable orbit are integrated again.
2. **Continuation** (``analysis.continuation``) follows each through its folds, a quarter of
   the range above it (``analysis.branch_clip`` cuts what is shown to the range), and ends
   it after a long unstable stretch.
3. **Branch switching.** At a branch point of a symmetric branch (a symmetry-breaking
   pitchfork) both asymmetric branches are followed, along the null direction of
   ``[M - I | dP/dp]`` that is not the old branch's tangent. At a period doubling the period-2
   branch is followed the same way on the map over two periods. Period doublings of period-2
   orbits are located but not followed further (a cascade); a branch that reaches a known one
   is dropped as a duplicate.
4. **Stability gaps.** Where no branch is stable, the range is reported with what the
   integrations reach there (``analysis.census_report``): higher periods, or not periodic.
Parameters are non-dimensional inside (``|z|`` or ``omega``, see ``analysis.periodic_map``);
``analysis.exact`` turns a diagram into physical units.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from analysis import diagram_starts as starts
from analysis.attractors import Census, census
from analysis.branch import (
    ASYMMETRIC,
    PERIOD_2,
    SYMMETRIC,
    Bifurcation,
    Branch,
    measure,
    multipliers,
)
from analysis.branch_clip import clip
from analysis.branch_ends import close_ends
from analysis.branch_folds import with_folds
from analysis.continuation import Continuation, Point, Trace, joined
from analysis.periodic_map import PeriodMap
from analysis.stability_gaps import no_stable_ranges

#: Two fixed points at one parameter value are the same orbit when this close (scaled).
SAME_ORBIT = 1e-4
#: Scaled distances of the first point of a switched branch from the bifurcation, tried in turn.
SWITCH_STEPS = (0.01, 0.003, 0.03)
#: A period-2 branch is followed for at most this many points (in a period-doubling cascade it
#: can wander for thousands of tiny steps between the cascade's branches: end "max-points").
PERIOD_2_POINTS = 400
#: A branch ends after this many unstable points in a row (period 1, period 2): the starts
#: (analysis.diagram_starts) find any stable part beyond it.
UNSTABLE_RUN = (400, 80)

#: Branches are continued this far beyond the range (``_Builder._reach``: their folds and
#: connections often lie just above it), then clipped to the range (analysis.branch_clip).
BEYOND = 0.25

@dataclass(frozen=True)
class Diagram:
    model: object
    parameter: str  # "level" (|z|) or "omega"
    fixed: float  # the other one
    bounds: tuple[float, float]
    branches: list[Branch]
    bifurcations: list[Bifurcation]
    unstable_ranges: list[tuple[float, float]]  # no stable period-1 or period-2 orbit
    censuses: list[Census] = field(default_factory=list)  # the integrations' attractors

    def orbits_at(self, p: float) -> list[Branch]:
        """Every orbit at parameter value p, each a one-point Branch: where a branch (its
        folds among its points) crosses p, the orbit interpolated there, Newton-corrected."""
        b = _Builder(self.model, self.parameter, self.fixed, self.bounds)
        found: list[tuple[str, np.ndarray, Trace]] = []
        xs = b.cont[SYMMETRIC].scale[0]
        for k, br in enumerate(self.branches):
            cont = b.cont[br.family]
            bp, bx = with_folds(br, [f for f in self.bifurcations if f.branch == k])
            for i in np.nonzero((bp[:-1] - p) * (bp[1:] - p) <= 0)[0]:
                w = 0.0 if bp[i + 1] == bp[i] else (p - bp[i]) / (bp[i + 1] - bp[i])
                pt = cont.correct_at((1 - w) * bx[i] + w * bx[i + 1], p)
                if pt is None:
                    continue
                family = br.family
                if family == ASYMMETRIC and b._is_symmetric(pt):
                    # an asymmetric branch that ran on along the symmetric ones
                    family = SYMMETRIC
                    pt = b.cont[SYMMETRIC].correct_at(pt.x, p) or pt
                images = [pt.x]
                if family == PERIOD_2:  # its other fixed point of P_2 is the same orbit
                    images.append(pt.x + b.maps[ASYMMETRIC].evaluate(pt.x, p)[0])
                if any(f == family and np.linalg.norm(x - im) < SAME_ORBIT * xs
                       for f, x, _ in found for im in images):
                    continue
                found.append((family, pt.x, Trace([pt], [], "point")))
        return [measure(b.maps, t, f) for f, _, t in found]


def compute(model, parameter: str, fixed: float, bounds: tuple[float, float], *,
            switch: bool = True, asked=()) -> Diagram:
    """The diagram of ``model`` in ``parameter`` ("level" or "omega") over ``bounds``; the
    values ``asked`` are starts of their own (their one-term solutions, their attractors)."""
    return _Builder(model, parameter, fixed, bounds).build(switch, asked)


class _Builder:
    def __init__(self, model, parameter, fixed, bounds):
        self.model = model
        self.parameter = parameter
        self.fixed = fixed
        self.bounds = (float(bounds[0]), float(bounds[1]))
        lo, hi = self.bounds
        if not hi > lo:
            raise ValueError(f"empty range {bounds}")
        self.level_max = hi if parameter == "level" else fixed
        self.maps = {SYMMETRIC: PeriodMap(model, parameter, fixed, symmetric=True),
                     ASYMMETRIC: PeriodMap(model, parameter, fixed, 1),
                     PERIOD_2: PeriodMap(model, parameter, fixed, 2)}
        xs = self._state_scale()
        self.cont = {f: Continuation(m, self._reach(), state_scale=xs,
                                     parameter_scale=hi - lo,
                                     max_points=PERIOD_2_POINTS if f == PERIOD_2 else 3000,
                                     unstable_run=UNSTABLE_RUN[f == PERIOD_2])
                     for f, m in self.maps.items()}
        self.traces: list[tuple[str, Trace]] = []
        self.mirrors: set[int] = set()  # indices of traces made as mirror images
        self.censuses: list[Census] = []
        self._switched = 0

    def _reach(self) -> tuple[float, float]:
        """The range branches are continued over: :data:`BEYOND` past the top (of the width of
        a level range; of the top itself for a frequency range), and as much below a level
        range (not below zero). Not below a frequency range: superharmonic resonances crowd
        there (continuing 2% below 5 Hz cost 19% more on a 99.8 kN/m spring)."""
        lo, hi = self.bounds
        margin = 1e-9 * (hi - lo)
        if self.parameter == "omega":
            return lo - margin, hi * (1.0 + BEYOND)
        beyond = BEYOND * (hi - lo)
        return (lo - margin if lo <= 0.0 else max(lo - beyond, 0.0)), hi + beyond

    def _state_scale(self) -> float:
        m = self.model
        wells = np.sqrt(-m.a / m.b) if m.a < 0 else 0.0
        return float(max(wells, np.cbrt(self.level_max / m.b), 1e-6))

    # ---- the starts ----------------------------------------------------------------------

    def known(self, family: str, x: np.ndarray, p: float) -> bool:
        """Whether a computed branch passes through the orbit (x, p): for period-1 orbits a
        branch of either period-1 family, for period-2 orbits one of period 2."""
        period_two = family == PERIOD_2
        xs = self.cont[family].scale[0]
        for fam, trace in self.traces:
            if (fam == PERIOD_2) != period_two:
                continue
            cont = self.cont[fam]
            ps = np.array([q.p for q in trace.points])
            for i in np.nonzero((ps[:-1] - p) * (ps[1:] - p) <= 0)[0]:
                a, b = trace.points[i], trace.points[i + 1]
                w = 0.0 if b.p == a.p else (p - a.p) / (b.p - a.p)
                guess = (1 - w) * a.x + w * b.x
                if np.linalg.norm(guess - x) > 0.2 * xs:
                    continue
                pt = cont.correct_at(guess, p)
                if pt is None:
                    continue
                images = [pt.x]
                if period_two:  # a period-2 orbit has two fixed points of P_2
                    res, _, _ = self.maps[ASYMMETRIC].evaluate(pt.x, p)
                    images.append(pt.x + res)
                if any(np.linalg.norm(im - x) < SAME_ORBIT * xs for im in images):
                    return True
        return False

    # ---- building ----------------------------------------------------------------------

    def build(self, switch: bool, asked=()) -> Diagram:
        lo, _ = self.bounds
        up = np.array([0.0, 0.0, 1.0])
        if self.parameter == "level" and lo <= 0.0:
            m = self.model
            self._start(SYMMETRIC, np.zeros(2), 0.0, up, both=False)
            if m.a < 0:  # one well's equilibrium; the other's branch is its mirror image
                self._start(ASYMMETRIC, np.array([np.sqrt(-m.a / m.b), 0.0]), 0.0, up,
                            both=False)
        for p in starts.seed_values(self.bounds, asked):
            z, omega = self.maps[ASYMMETRIC].z_omega(p)
            for symmetric, x in starts.one_term_states(self.model, z, omega):
                family = SYMMETRIC if symmetric else ASYMMETRIC
                if self._from_state(x, p, family) is None:  # shot from where it settles
                    x = starts.settled(self.model, z, omega, p, x)
                    if x is not None:
                        self._from_state(x, p, ASYMMETRIC)
        top = self._reach()[1]
        for p in starts.census_values(self.bounds, asked, 0.5 * (self.bounds[1] + top)):
            self._census(p)
        d = self._built(switch)
        if any([self._census(0.5 * (a + b)) for a, b in d.unstable_ranges]):
            d = self._built(switch)  # an integration found an attractor where none was stable
        return d

    def _built(self, switch: bool) -> Diagram:
        if switch:
            self._switch_all()
        return self._assemble()

    def _from_state(self, x: np.ndarray, p: float, family: str) -> bool | None:
        """Shoot from state x at p to an orbit of ``family``; start a branch there if no
        branch passes through it. Whether one was started (None: the shooting failed)."""
        pt = self.cont[family].correct_at(x, p)
        if pt is None:
            return None
        if family == ASYMMETRIC and self._is_symmetric(pt):
            family = SYMMETRIC
            pt = self.cont[SYMMETRIC].correct_at(pt.x, p) or pt
        elif family == PERIOD_2 and self._is_period_one(pt):
            return self._from_state(pt.x, p, ASYMMETRIC)
        before = len(self.traces)
        self._start(family, pt.x, pt.p, pt.tangent, both=True)
        return len(self.traces) > before

    def _census(self, p: float) -> bool:
        """Integrate from a grid of starts at p; each periodic attractor of period 1 or 2
        that no branch passes through starts one. Whether a branch was started."""
        z, omega = self.maps[ASYMMETRIC].z_omega(p)
        c = census(self.model, z, omega, p)
        self.censuses.append(c)
        return any([self._from_state(a.sections[0], p, ASYMMETRIC if a.period == 1 else
                                     PERIOD_2) for a in c.attractors if a.period in (1, 2)])

    def _start(self, family: str, x, p, direction, *, both: bool) -> None:
        cont = self.cont[family]
        first = cont.start(x, p, direction)
        if first is None or self.known(family, first.x, first.p):
            return
        gap = {ASYMMETRIC: self._symmetry_gap, PERIOD_2: self._period_one_gap}.get(family)
        fwd = cont.run(first, family_gap=gap)
        if both:
            back_first = cont.start(first.x, first.p, -first.tangent)
            back = cont.run(back_first, family_gap=gap) if back_first else Trace([first])
            fwd = joined(back, fwd)
        if len(fwd.points) > 2:  # a trace that runs along a known branch is a duplicate
            mid = fwd.points[len(fwd.points) // 2]
            if self.known(family, mid.x, mid.p):
                return
        self.traces.append((family, fwd))
        if family != SYMMETRIC:
            mirror = self._mirror(fwd)
            mid = mirror.points[len(mirror.points) // 2]
            if not self.known(family, mid.x, mid.p):
                self.mirrors.add(len(self.traces))
                self.traces.append((family, mirror))

    def _mirror(self, trace: Trace) -> Trace:
        """The mirror image of an asymmetric (or period-2) trace: x -> -x(T/2), the same
        parameter values and multipliers (the monodromy matrices are similar)."""
        def image(q: Point) -> Point:
            x = q.x + self.maps[SYMMETRIC].evaluate(q.x, q.p)[0]
            return Point(x, q.p, q.mono, q.dp, q.tangent)

        pts = [image(q) for q in trace.points]
        crossings = [type(c)(c.kind, image(c.point), c.index) for c in trace.crossings]
        return Trace(pts, crossings, trace.end)

    def _symmetry_gap(self, pt: Point) -> np.ndarray:
        """H(x) - x: zero where the orbit is symmetric."""
        return self.maps[SYMMETRIC].evaluate(pt.x, pt.p)[0]

    def _period_one_gap(self, pt: Point) -> np.ndarray:
        """P_1(x) - x: zero where the orbit is of period 1."""
        return self.maps[ASYMMETRIC].evaluate(pt.x, pt.p)[0]

    def _is_symmetric(self, pt: Point) -> bool:
        return np.linalg.norm(self._symmetry_gap(pt)) < 1e-7 * self.cont[SYMMETRIC].scale[0]

    def _is_period_one(self, pt: Point) -> bool:
        return np.linalg.norm(self._period_one_gap(pt)) < 1e-7 * self.cont[ASYMMETRIC].scale[0]

    def _switch_all(self) -> None:
        done = self._switched  # the traces whose bifurcations were switched at already
        while done < len(self.traces):
            family, trace = self.traces[done]
            done += 1
            if done - 1 in self.mirrors:
                continue  # its bifurcations' branches are the mirrors of the original's
            for c in trace.crossings:
                # on the half-period map, a multiplier -1 is the symmetry-breaking pitchfork
                if family == SYMMETRIC and c.kind == "period-doubling":
                    for sign in (1.0, -1.0):
                        self._switch(trace, c, ASYMMETRIC, sign)
                elif family == ASYMMETRIC and c.kind == "period-doubling":
                    self._switch(trace, c, PERIOD_2, 1.0)
        self._switched = done

    def _switch(self, trace: Trace, c, family: str, sign: float) -> None:
        """Onto the branch of ``family`` through the bifurcation ``c`` of ``trace``: along the
        null direction of the new map's ``[M - I | dP/dp]`` that is not the old tangent."""
        cont = self.cont[family]
        bp = c.point
        _, mono, dp = self.maps[family].evaluate(bp.x, bp.p)
        _, _, vt = np.linalg.svd(cont._jacobian(mono, dp))
        old = trace.points[c.index].tangent
        n = vt[1] - (vt[1] @ old) * old if abs(vt[1] @ old) < abs(vt[2] @ old) else \
            vt[2] - (vt[2] @ old) * old
        n /= np.linalg.norm(n)
        for step in SWITCH_STEPS:  # the first that lands on the new branch
            v = np.array([*bp.x, bp.p]) / cont.scale + sign * step * n
            pt = cont.correct(v, sign * n)
            if pt is not None and not self._fell_back(family, bp, pt, step):
                self._start(family, pt.x, pt.p, sign * n, both=False)
                return

    def _fell_back(self, family: str, bp: Point, pt: Point, step: float) -> bool:
        """The corrector left the new branch: too far from the bifurcation (the old branch
        meets the corrector's plane only far away), or onto an orbit of the old family."""
        scale = self.cont[family].scale
        d = np.linalg.norm((np.array([*pt.x, pt.p]) - np.array([*bp.x, bp.p])) / scale)
        old = self._is_symmetric(pt) if family == ASYMMETRIC else self._is_period_one(pt)
        return d > 10 * step or old

    # ---- assembly ----------------------------------------------------------------------

    def _assemble(self) -> Diagram:
        close_ends(self.traces, {ASYMMETRIC: SYMMETRIC, PERIOD_2: ASYMMETRIC}, self.cont,
                   self.maps)  # (a pitchfork is the half map's "period-doubling")
        branches, bifs, sources = [], [], []
        pitchforks = [c.point.p for f, t in self.traces for c in t.crossings
                      if f == SYMMETRIC and c.kind == "period-doubling"]
        for family, trace in self.traces:
            if family == PERIOD_2 and all(self._is_period_one(q) for q in trace.points):
                continue  # a "period-2" branch that is the period-1 one twice
            br = measure(self.maps, trace, family)
            index = len(branches)
            branches.append(br)
            sources.append((family, trace))
            for c in trace.crossings:
                # lambda = -1 of the half map: mu = +1, the symmetry breaks
                kind = "pitchfork" if (family, c.kind) == (SYMMETRIC, "period-doubling") \
                    else c.kind
                if kind == "branch-point" and family == ASYMMETRIC and any(
                        abs(c.point.p - q) < 1e-7 * abs(self.cont[family].scale[2])
                        for q in pitchforks):
                    continue  # the pitchfork, already reported on the symmetric branch
                mu = multipliers(family, c.point.mono)
                g1 = measure(self.maps, Trace([c.point]), family).g1[0]
                bifs.append(Bifurcation(kind, c.point.p, (float(c.point.x[0]),
                                                          float(c.point.x[1])),
                                        (complex(mu[0]), complex(mu[1])), index, br.period,
                                        float(g1), c.index))
        branches, bifs = clip(branches, bifs, self.bounds,
                              lambda k, i, p, fwd: self._edge(*sources[k], i, p, fwd))
        return Diagram(self.model, self.parameter, self.fixed, self.bounds, branches, bifs,
                       no_stable_ranges(branches, bifs, self.bounds), list(self.censuses))

    def _edge(self, family: str, trace: Trace, i: int, p: float,
              forward: bool) -> Branch | None:
        """The one-point branch of the orbit at p between points i and i + 1 of trace,
        reached from point i (``forward``) or from point i + 1."""
        a, b = trace.points[i], trace.points[i + 1]
        cont = self.cont[family]
        start = a if forward else Point(b.x, b.p, b.mono, b.dp, -b.tangent)
        # as far as the other point, or as a fold between them (beyond the bound: the branch
        # turns back there, and crosses the bound again on its way back)
        ends = [c.point for c in trace.crossings if c.index == i and c.kind == "fold"]
        ends.append(b if forward else a)
        scaled = lambda q: np.array([*q.x, q.p]) / cont.scale  # noqa: E731
        near = min(ends, key=lambda q: np.linalg.norm(scaled(q) - scaled(start)))
        pt = cont.at_parameter(start, p, float(np.linalg.norm(scaled(near) - scaled(start))))
        if pt is None:
            w = 0.0 if b.p == a.p else (p - a.p) / (b.p - a.p)
            pt = cont.correct_at((1 - w) * a.x + w * b.x, p)
        if pt is None:
            return None
        pt = Point(pt.x, float(p), pt.mono, pt.dp, pt.tangent)  # on the bound (to 1e-13)
        return measure(self.maps, Trace([pt]), family)
