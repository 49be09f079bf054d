"""Pseudo-arclength continuation of the fixed points of a period map, with bifurcation tests.

A branch is the curve of solutions ``u = (g, g', p)`` of ``P_k(x; p) - x = 0``. From a point
and its tangent (the null vector of ``[M - I | dP/dp]``), the predictor steps a length ``ds``
along the tangent and Newton's method corrects on the plane normal to it (Keller's
pseudo-arclength), so a branch is followed through its folds, where ``p`` turns back. The
variables are scaled (the state by ``state_scale``, ``p`` by ``parameter_scale``) so that a
step weighs the orbit and the parameter alike. The step grows after easy corrections, shrinks
after hard or failed ones and is refused when the tangent turns by more than ``MAX_TURN``: that
keeps the predictor from jumping to a neighbouring branch.

At every point the multipliers of ``M`` are computed with three test functions:

* ``det(M - I)`` vanishes where a multiplier is +1: at a fold (the tangent's ``p``-component
  changes sign as well) or at a branch point (it does not; on a symmetric branch of this motor,
  a symmetry-breaking pitchfork);
* ``det(M + I)`` vanishes where a multiplier is -1: a period doubling;
* ``det(M) - 1`` between complex multipliers: a torus (Neimark-Sacker). For eq 4.10
  ``det M = exp(-integral of (eta + 2 eta_a |g'|))`` is below 1 on every orbit, so this test
  never fires; it is kept so that the statement is checked, not assumed.

A sign change between two points is located by Brent's method on the arclength of the
predictor from the first point, each trial point corrected onto the branch, to a parameter
tolerance far below 0.01 mN (or 0.01 Hz).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

#: The largest turn of the tangent between two accepted points (cosine of the angle).
MAX_TURN = 0.95
MAX_NEWTON = 8
#: The corrector may move a point at most this share of the step from its prediction (a
#: larger move is a jump towards another branch): the step is then halved.
MAX_CORRECTION = 0.5
#: A branch ends when its gap to another family falls below this share of the state scale.
GAP_END = 1e-4
#: Newton's tolerance on the scaled residual and step.
TOLERANCE = 1e-10


@dataclass(frozen=True)
class Point:
    """One corrected point of a branch."""

    x: np.ndarray  # (g, g') at drive phase 0
    p: float
    mono: np.ndarray  # (2, 2) monodromy matrix of P_k
    dp: np.ndarray  # dP_k/dp
    tangent: np.ndarray  # unit tangent in scaled variables (g, g', p)

    @property
    def multipliers(self) -> np.ndarray:
        return np.linalg.eigvals(self.mono)

    def tests(self) -> tuple[float, float, float, float]:
        """(det(M - I), det(M + I), torus test, tangent's p-component)."""
        m = self.mono
        det = m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0]
        tr = m[0, 0] + m[1, 1]
        complex_pair = tr * tr < 4.0 * det
        torus = det - 1.0 if complex_pair else np.nan
        return 1.0 - tr + det, 1.0 + tr + det, torus, float(self.tangent[2])


@dataclass(frozen=True)
class Crossing:
    """A located bifurcation on a branch, between points ``index`` and ``index + 1``."""

    kind: str  # "fold", "branch-point", "period-doubling" or "torus"
    point: Point
    index: int


@dataclass
class Trace:
    """The points of one branch in order, the bifurcations on it, and why it ended."""

    points: list[Point] = field(default_factory=list)
    crossings: list[Crossing] = field(default_factory=list)
    end: str = ""


class Continuation:
    """Continue branches of one period map between parameter bounds."""

    def __init__(self, pmap, bounds: tuple[float, float], *, state_scale: float,
                 parameter_scale: float, ds: float = 0.01, ds_min: float = 1e-7,
                 ds_max: float = 0.04, max_points: int = 3000, max_state: float = 5.0,
                 unstable_run: int | None = None):
        self.pmap = pmap
        #: a branch ends after this many unstable points in a row (its budget is not spent
        #: on a long unstable stretch; a stable part beyond it is found from its own start)
        self.unstable_run = unstable_run
        self.bounds = bounds
        self.scale = np.array([state_scale, state_scale, parameter_scale])
        self.ds0, self.ds_min, self.ds_max = ds, ds_min, ds_max
        self.max_points = max_points
        self.max_state = max_state

    # ---- one point ---------------------------------------------------------------------

    def _jacobian(self, mono, dp):
        # d(residual / state scale) / d(scaled variables)
        s = self.scale
        return np.column_stack([mono - np.eye(2), dp * (s[2] / s[0])])

    def tangent(self, mono, dp, previous: np.ndarray | None) -> np.ndarray:
        """The unit tangent: the solution of ``[J; previous] t = (0, 0, 1)`` (so it keeps the
        previous tangent's orientation and passes a branch point along the same branch), or
        without a previous one the null vector of ``J``."""
        a = self._jacobian(mono, dp)
        t = None
        if previous is not None:
            try:
                t = np.linalg.solve(np.vstack([a, previous]), np.array([0.0, 0.0, 1.0]))
            except np.linalg.LinAlgError:
                t = None
        if t is None or not np.all(np.isfinite(t)):
            t = np.cross(a[0], a[1])
            if previous is not None and t @ previous < 0:
                t = -t
        return t / np.linalg.norm(t)

    def correct(self, v_pred: np.ndarray, normal: np.ndarray) -> Point | None:
        """Newton on ``F = 0`` and ``normal . (v - v_pred) = 0`` (scaled variables)."""
        v = v_pred.copy()
        s = self.scale
        for _ in range(MAX_NEWTON):
            u = v * s
            if not np.all(np.isfinite(u)) or np.abs(u[:2]).max() > self.max_state:
                return None
            res, mono, dp = self.pmap.evaluate(u[:2], u[2])
            if not np.all(np.isfinite(mono)):
                return None
            jac = np.vstack([self._jacobian(mono, dp), normal])
            rhs = np.array([res[0] / s[0], res[1] / s[0], normal @ (v - v_pred)])
            try:
                step = np.linalg.solve(jac, -rhs)
            except np.linalg.LinAlgError:
                return None
            v = v + step
            if np.abs(step).max() < TOLERANCE and np.abs(rhs[:2]).max() < 1e3 * TOLERANCE:
                u = v * s
                res, mono, dp = self.pmap.evaluate(u[:2], u[2])
                return Point(u[:2].copy(), float(u[2]), mono, dp, self.tangent(mono, dp, normal))
        return None

    def correct_at(self, x: np.ndarray, p: float) -> Point | None:
        """Newton at a fixed parameter value p (the orbit of a given level or frequency)."""
        normal = np.array([0.0, 0.0, 1.0])
        return self.correct(np.array([x[0], x[1], p]) / self.scale, normal)

    def start(self, x: np.ndarray, p: float, direction: np.ndarray) -> Point | None:
        """A first point near (x, p), its tangent oriented along ``direction`` (scaled)."""
        pt = self.correct(np.array([x[0], x[1], p]) / self.scale, direction)
        if pt is None:
            return None
        t = self.tangent(pt.mono, pt.dp, direction)
        return Point(pt.x, pt.p, pt.mono, pt.dp, t)

    def at_parameter(self, a: Point, p: float, s_max: float) -> Point | None:
        """The point of the branch through ``a`` (along its tangent) where the parameter is
        ``p``, within the arclength ``s_max`` (scaled), by Brent's method on the arclength,
        each trial corrected on the plane normal to the tangent: well posed through a fold,
        where Newton at fixed ``p`` is not."""
        v0 = np.array([*a.x, a.p]) / self.scale

        def at(s: float) -> Point:
            pt = a if s == 0 else self.correct(v0 + s * a.tangent, a.tangent)
            if pt is None:
                raise _NoPointError
            return pt

        try:
            s = brentq(lambda s: at(s).p - p, 0.0, s_max, xtol=1e-13, rtol=1e-12, maxiter=100)
            return at(s)
        except (_NoPointError, ValueError):
            return None

    # ---- a branch ----------------------------------------------------------------------

    def run(self, first: Point, *, end_at: tuple[str, ...] = (), family_gap=None) -> Trace:
        """Continue from ``first`` along its tangent until the bounds, a closed loop, the
        step limit or a bifurcation of a kind in ``end_at``.

        ``family_gap(point)`` is a vector that vanishes on the orbits of another family the
        branch can meet (the symmetric orbits, for an asymmetric branch; the period-1 orbits,
        for a period-2 one): the branch ends where the gap passes through zero, at the
        bifurcation it came from or goes to, instead of running on along the other family.
        """
        trace = Trace([first])
        ds = self.ds0
        lo, hi = self.bounds
        last = first
        start_v = np.array([*first.x, first.p]) / self.scale
        travelled = 0.0
        gap = family_gap(first) if family_gap is not None else None
        unstable = 0
        while len(trace.points) < self.max_points:
            v0 = np.array([*last.x, last.p]) / self.scale
            v_pred = v0 + ds * last.tangent
            pt = self.correct(v_pred, last.tangent)
            if pt is None or pt.tangent @ last.tangent < MAX_TURN or np.linalg.norm(
                    np.array([*pt.x, pt.p]) / self.scale - v_pred) > MAX_CORRECTION * ds:
                ds *= 0.5
                if ds < self.ds_min:
                    trace.end = "step-size"
                    return trace
                continue
            self._detect(trace, last, pt, ds)
            trace.points.append(pt)
            travelled += ds
            last = pt
            ds = min(ds * 1.4, self.ds_max)
            if not lo <= pt.p <= hi:
                trace.end = "range"
                return trace
            if self.unstable_run is not None:
                unstable = unstable + 1 if np.max(np.abs(np.linalg.eigvals(pt.mono))) > 1 else 0
                if unstable >= self.unstable_run:
                    trace.end = "unstable-run"
                    return trace
            v = np.array([*pt.x, pt.p]) / self.scale
            if travelled > 4 * self.ds_max and np.linalg.norm(v - start_v) < 0.5 * ds:
                trace.end = "closed"
                return trace
            if gap is not None:
                new_gap = family_gap(pt)
                if new_gap @ gap <= 0 or np.linalg.norm(new_gap) < GAP_END * self.scale[0]:
                    trace.end = "bifurcation"
                    return trace
                gap = new_gap
            if any(c.kind in end_at and c.index == len(trace.points) - 2
                   for c in trace.crossings):
                trace.end = "bifurcation"
                return trace
        trace.end = "max-points"
        return trace

    # ---- bifurcations ------------------------------------------------------------------

    def _detect(self, trace: Trace, a: Point, b: Point, ds: float) -> None:
        ta, tb = a.tests(), b.tests()
        index = len(trace.points) - 1
        found = []
        fold = np.sign(ta[3]) != np.sign(tb[3]) and ta[3] != 0
        if np.sign(ta[0]) != np.sign(tb[0]):
            found.append(("fold" if fold else "branch-point", 0 if not fold else 3))
        elif fold:
            found.append(("fold", 3))
        if np.sign(ta[1]) != np.sign(tb[1]):
            found.append(("period-doubling", 1))
        if np.isfinite(ta[2]) and np.isfinite(tb[2]) and np.sign(ta[2]) != np.sign(tb[2]):
            found.append(("torus", 2))
        for kind, test in found:
            pt = self._locate(a, ds, test)
            if pt is not None:
                trace.crossings.append(Crossing(kind, pt, index))

    def _locate(self, a: Point, ds: float, test: int) -> Point | None:
        v0 = np.array([*a.x, a.p]) / self.scale
        cache: dict[float, Point | None] = {}

        def at(s: float) -> Point | None:
            if s not in cache:
                cache[s] = a if s == 0 else self.correct(v0 + s * a.tangent, a.tangent)
            return cache[s]

        def f(s: float) -> float:
            pt = at(s)
            if pt is None:
                raise _NoPointError
            if test == 3:  # the tangent's p-component, oriented like a's
                return float(self.tangent(pt.mono, pt.dp, a.tangent)[2])
            return pt.tests()[test]

        try:
            fa, fb = f(0.0), f(ds)
            if np.sign(fa) == np.sign(fb):
                return None
            s = brentq(f, 0.0, ds, xtol=1e-12, rtol=1e-12, maxiter=100)
        except (_NoPointError, ValueError):
            return None
        return at(s)


class _NoPointError(Exception):
    """The corrector failed at a trial point while locating a bifurcation."""


def joined(back: Trace, fwd: Trace) -> Trace:
    """One trace from the backward trace (reversed) and the forward one, sharing the seed."""
    n = len(back.points)
    pts = back.points[::-1] + fwd.points[1:]
    # tangents of the reversed part point backwards: flip them so the trace has one direction
    pts = [Point(q.x, q.p, q.mono, q.dp, -q.tangent) if i < n else q for i, q in enumerate(pts)]
    crossings = [type(c)(c.kind, c.point, n - 2 - c.index) for c in back.crossings]
    crossings += [type(c)(c.kind, c.point, c.index + n - 1) for c in fwd.crossings]
    return Trace(pts, crossings, f"{back.end}/{fwd.end}")
