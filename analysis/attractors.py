"""The attractors of eq 4.10 at one excitation and frequency, by brute force: long integrations
from a grid of initial states, the second method that every continuation answer is checked by.

Each start state (``g, g'`` at drive phase 0, non-dimensional as in
:mod:`analysis.periodic_map`) is integrated over ``periods`` drive periods by a compiled
classical RK4 (:data:`STEPS` steps per period, with A8's sign of the drive). The states at the
start of the last :data:`SECTIONS` periods (a Poincare section) tell what it reached: period
``k`` (1 to :data:`MAX_PERIOD`) when every section agrees with the one ``k`` periods before,
else *not periodic* (chaotic, of a higher period, or not settled within ``periods``). A start
not yet on a period-1 orbit is tested by shooting (:mod:`analysis.closing_in`): sections that
close in on a stable orbit (of period 1 to 6) are put on it, before and after a start still
closing in is integrated further (:data:`EXTEND`). Starts
that reach the same attractor (the same set of section points) are counted together: each
attractor carries the share of the starts that reach it, its section points (which shooting
refines to an exact orbit) and the range of its velocity's fundamental amplitude over its
sections.

The grid spans the wells and beyond the largest amplitude the one-term balance gives there:
displacements and velocities of :data:`GRID` values each, plus the rest state.
"""

from __future__ import annotations

import math
import os
import threading
from dataclasses import dataclass

import numpy as np
from numba import njit

#: RK4 steps per drive period of the brute-force integration (the shooting that refines an
#: attractor uses analysis.periodic_map's 1024).
STEPS = 256
#: Periods integrated from each start, and the periods at the end whose sections classify it.
PERIODS = 300
SECTIONS = 12
#: The highest period told apart from "not periodic".
MAX_PERIOD = 6
#: Sections equal to this, relative to the attractor's size (non-dimensional state).
TOLERANCE = 1e-5
#: Values of displacement and of velocity in the grid of starts (GRID**2 + 1 starts).
GRID = 6
#: A start whose sections still close in after ``periods`` is integrated at most this many
#: times ``periods`` further.
EXTEND = 3


@njit(cache=True, nogil=True)
def _settle(starts, eta, eta_a, a, b, z, omega, periods, steps, keep, out, peaks):
    h = 2.0 * math.pi / omega / steps
    # The drive at each step's start and middle, the same every period (the phase restarts at
    # 0 each period and advances by the same additions): made once, not 3 cosines a step. A
    # step's end is the next step's start (tau + h is the next tau, the same float), so the
    # values are bit for bit those computed in the loop.
    drive = np.empty(steps + 1)
    drive_half = np.empty(steps)
    tau = 0.0
    for k in range(steps):
        drive[k] = z * math.cos(omega * tau)
        drive_half[k] = z * math.cos(omega * (tau + 0.5 * h))
        drive[k + 1] = z * math.cos(omega * (tau + h))
        tau += h
    for i in range(starts.shape[0]):
        g, gp = starts[i, 0], starts[i, 1]
        for n in range(periods):
            last = n >= periods - keep
            if last:
                out[i, n - periods + keep, 0] = g
                out[i, n - periods + keep, 1] = gp
                peaks[i, n - periods + keep] = abs(gp)
            for k in range(steps):
                # classical RK4 of g'' + eta g' + eta_a g'|g'| + a g + b g^3 = z cos(omega tau)
                c0, ch, c1 = drive[k], drive_half[k], drive[k + 1]
                k1g, k1v = gp, c0 - eta * gp - eta_a * gp * abs(gp) - a * g - b * g * g * g
                g2, v2 = g + 0.5 * h * k1g, gp + 0.5 * h * k1v
                k2g, k2v = v2, ch - eta * v2 - eta_a * v2 * abs(v2) - a * g2 - b * g2 * g2 * g2
                g3, v3 = g + 0.5 * h * k2g, gp + 0.5 * h * k2v
                k3g, k3v = v3, ch - eta * v3 - eta_a * v3 * abs(v3) - a * g3 - b * g3 * g3 * g3
                g4, v4 = g + h * k3g, gp + h * k3v
                k4g, k4v = v4, c1 - eta * v4 - eta_a * v4 * abs(v4) - a * g4 - b * g4 * g4 * g4
                g += h / 6.0 * (k1g + 2.0 * k2g + 2.0 * k3g + k4g)
                gp += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
                if last and abs(gp) > peaks[i, n - periods + keep]:
                    peaks[i, n - periods + keep] = abs(gp)
            if not (abs(g) < 1e6 and abs(gp) < 1e6):  # escaped: not an attractor of the beam
                for j in range(keep):
                    out[i, j, 0] = math.nan
                    out[i, j, 1] = math.nan
                break


@dataclass(frozen=True)
class Attractor:
    """What a share of the starts reached (non-dimensional states)."""

    period: int | None  # 1..MAX_PERIOD, or None: not periodic within the integration
    share: float  # of the starts
    starts: int
    sections: np.ndarray  # (k, 2): the section points of a periodic attractor (k = period);
    # (SECTIONS, 2) of one start for a non-periodic one
    peak_velocity: tuple[float, float]  # least and largest of the peak |g'| of each of its
    # last SECTIONS periods, over the starts that reach it

    @property
    def periodic(self) -> bool:
        return self.period is not None


@dataclass(frozen=True)
class Census:
    """The attractors reached at one parameter value from :func:`start_grid`'s starts."""

    p: float  # the diagram's parameter value (|z| or omega)
    attractors: list[Attractor]
    starts: int


def well_bottom(model) -> float:
    """|g| at the bottom of a well of a bistable beam (0 for a monostable one)."""
    return math.sqrt(-model.a / model.b) if model.a < 0 else 0.0


def start_reach(model, z: float, omega: float) -> float:
    """How far the starts reach in displacement: beyond the wells and the largest one-term
    amplitude at (z, omega)."""
    from analysis.theory import solve

    wells = well_bottom(model)
    sol = solve(model, abs(z), omega)
    reach = max([wells, *(abs(sol.g0[i]) + abs(sol.g1[i]) for i in range(len(sol)))],
                default=wells)
    return 1.3 * max(reach, wells, math.cbrt(abs(z) / model.b), 1e-6)


def start_grid(model, z: float, omega: float) -> np.ndarray:
    """Starts spanning the wells and beyond the largest one-term amplitude at (z, omega)."""
    wells = well_bottom(model)
    reach = start_reach(model, z, omega)
    speed = reach * max(omega, 1e-3)
    g = np.linspace(-reach, reach, GRID)
    v = np.linspace(-speed, speed, GRID)
    return np.array([(x, y) for x in g for y in v] + [(wells, 0.0)])


def census(model, z: float, omega: float, p: float, starts: np.ndarray | None = None, *,
           periods: int = PERIODS) -> Census:
    """Integrate from each start and group what they reach (z signed, A8's convention)."""
    s = start_grid(model, z, omega) if starts is None else np.asarray(starts, float)
    sec = np.empty((s.shape[0], SECTIONS, 2))
    peaks = np.zeros((s.shape[0], SECTIONS))
    _settle_on_cores(s, (model.eta, model.eta_a, model.a, model.b, z, omega, int(periods),
                         STEPS, SECTIONS), sec, peaks)
    _on_orbits(model, z, omega, sec, peaks)
    _settle_slow(model, z, omega, int(periods), sec, peaks)
    _on_orbits(model, z, omega, sec, peaks)
    groups: list[tuple[int | None, np.ndarray, list[int]]] = []
    for i, one in enumerate(sec):
        if not np.all(np.isfinite(one)):
            continue
        size = max(float(np.max(np.abs(one))), 1e-9)
        period = _period(one, size)
        points = one[-period:] if period else one
        for kind, pts, members in groups:
            if kind == period and (_same_set(pts, points, size) if period else
                                   _overlap(pts, points)):
                members.append(i)
                break
        else:
            groups.append((period, points, [i]))
    n = s.shape[0]
    out = []
    for period, pts, members in groups:
        pk = peaks[members]
        out.append(Attractor(period, len(members) / n, len(members), pts,
                             (float(pk.min()), float(pk.max()))))
    out.sort(key=lambda a: -a.share)
    return Census(p, out, n)


def _step_spread(one: np.ndarray) -> float:
    """How far a start's sections are from repeating every period or every other one (0 on
    an orbit of period 1 or 2)."""
    return min(float(np.max(np.abs(one[j:] - one[:-j]))) for j in (1, 2))


#: Fewer starts than this are integrated on one core.
SPLIT_STARTS = 8


def _settle_on_cores(starts, args, sec, peaks) -> None:
    """:func:`_settle` of every start, half of them in a second thread: the compiled loop
    runs without the GIL, and each start's integration is its own, so the two halves run on
    two cores and give what one call gives (a census took 0.1 s of ``rig analyze``'s and
    ``rig predict``'s 0.7-1.2 s of censuses)."""
    k = starts.shape[0] // 2
    if k < SPLIT_STARTS // 2 or len(os.sched_getaffinity(0)) < 2:
        _settle(starts, *args, sec, peaks)
        return
    failed = []

    def second() -> None:
        try:
            _settle(starts[k:], *args, sec[k:], peaks[k:])
        except BaseException as exc:  # noqa: BLE001 - raised again in the caller
            failed.append(exc)

    t = threading.Thread(target=second, name="census-half", daemon=True)
    t.start()
    try:
        _settle(starts[:k], *args, sec[:k], peaks[:k])
    finally:
        t.join()
    if failed:
        raise failed[0]


def _settle_slow(model, z, omega, periods, sec, peaks) -> None:
    """Starts not yet on an orbit of period 1 or 2, integrated further (at most
    :data:`EXTEND` times ``periods`` more) while their sections still close in: a lightly
    damped spiral onto such an orbit, whose sections turn by about 1/k of a turn a period,
    reads as period k (or not periodic) before it has settled."""
    for i in range(sec.shape[0]):
        one = sec[i]
        if not np.all(np.isfinite(one)):
            continue
        size = max(float(np.max(np.abs(one))), 1e-9)
        for _ in range(EXTEND):
            if _period(one, size) in (1, 2):
                break
            more, pk = np.empty((1, SECTIONS, 2)), np.zeros((1, SECTIONS))
            _settle(one[-1:].copy(), model.eta, model.eta_a, model.a, model.b, z, omega,
                    periods, STEPS, SECTIONS, more, pk)
            if not np.all(np.isfinite(more[0])) or \
                    _step_spread(more[0]) > 0.5 * _step_spread(one):
                break  # not closing in: what it reached (or it escaped)
            sec[i], peaks[i] = more[0], pk[0]
            one = sec[i]


def _on_orbits(model, z, omega, sec, peaks) -> None:
    """Starts not yet on an orbit of period 1 whose sections close in on a stable one
    (:func:`analysis.closing_in.closing_in`, by shooting) are put on it: their sections and
    peaks become the orbit's. (A spiral whose multiplier is near -1 alternates:
    it repeats every other period to the tolerance before it repeats every period.)"""
    from analysis.closing_in import Shooter
    from analysis.periodic_map import PeriodMap

    shooter = Shooter(model, z, omega)
    for i in range(sec.shape[0]):
        one = sec[i]
        if not np.all(np.isfinite(one)):
            continue
        size = max(float(np.max(np.abs(one))), 1e-9)
        period = _period(one, size)
        if period == 1 or (period == 2 and np.max(np.abs(one[-1] - one[-2])) > 0.02 * size):
            continue  # settled; a period-2 orbit this far from a period-1 one is no spiral
        found = shooter(one)
        if found is None:
            continue
        k, points = found  # points[-1] is the last section's orbit point
        phase = (np.arange(SECTIONS) - SECTIONS) % k  # sections[j] is points[phase[j]]
        sec[i] = points[phase]
        _, gp = PeriodMap(model, "level", omega, k).sample(points[0], -z, STEPS * k)
        peaks[i] = np.abs(gp).reshape(k, STEPS).max(axis=1)[phase]


def _period(sec: np.ndarray, size: float) -> int | None:
    for k in range(1, MAX_PERIOD + 1):
        if np.max(np.abs(sec[k:] - sec[:-k])) < TOLERANCE * size:
            return k
    return None


def _same_set(a: np.ndarray, b: np.ndarray, size: float) -> bool:
    """The same periodic attractor: every point of one is a point of the other."""
    return a.shape == b.shape and all(
        np.min(np.max(np.abs(b - q), axis=1)) < 1e-3 * size for q in a)


def _overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Two non-periodic sections on the same attractor, roughly: their boxes overlap."""
    lo_a, hi_a, lo_b, hi_b = a.min(axis=0), a.max(axis=0), b.min(axis=0), b.max(axis=0)
    return bool(np.all(lo_a <= hi_b) and np.all(lo_b <= hi_a))
