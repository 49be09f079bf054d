"""Measured against predicted: the exact stable orbit each steady measurement sits on.

A steady window of a level sweep, a dwell or a frequency of a stepped sine gives the
fundamental velocity amplitude ``v`` and the mean displacement (offset) of the beam at one
excitation and frequency. The exact diagram (:mod:`analysis.exact`) gives there every stable
orbit: where a stable stretch of a branch crosses the window's level (or frequency), the
orbit's amplitude and offset are interpolated along the branch (its points lie far closer
together than the tolerances below). The window is labelled with the nearest of them, and
with its *distance*: the larger of the amplitude's difference over :data:`VELOCITY_TOLERANCE`
(relative, at least :data:`VELOCITY_FLOOR` absolute) and the offset's over
:data:`OFFSET_TOLERANCE`. At a distance up to 1 the window is on the orbit; beyond, it sits on
no predicted orbit: the specimen does not behave like its declared spring and preload, or the
window was not steady.

The tolerances are the measurement's: the sensors' calibration (a few percent), the
control's hold of the level (the orbit is read at the measured level, not the target) and the
lag of a ramped sweep behind its steady state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Relative difference of fundamental velocity amplitude that is still "on the orbit".
VELOCITY_TOLERANCE = 0.05
#: Absolute floor of that difference, m/s (small responses are measured in the sensors' noise).
VELOCITY_FLOOR = 1e-3
#: Difference of offset (mean displacement) that is still "on the orbit", m.
OFFSET_TOLERANCE = 0.1e-3


@dataclass(frozen=True)
class Candidate:
    """A stable exact orbit at one value of the diagram's parameter."""

    branch: int
    family: str
    period: int
    symmetric: bool
    velocity: float  # fundamental velocity amplitude, m/s
    offset: float  # m
    stable: bool = True


def stable_at(d, value: float) -> list[Candidate]:
    """Every stable orbit of diagram ``d`` at ``value`` (N for an excitation diagram, Hz for a
    frequency diagram), interpolated along the branches. Where the stability changes between
    two points of a branch, the diagram's bifurcation there says on which side it is stable."""
    return [c for c in orbits_at(d, value) if c.stable]


def orbits_at(d, value: float) -> list[Candidate]:
    """Every orbit of diagram ``d`` at ``value``, stable or not (see :func:`stable_at`)."""
    exc = d.parameter == "excitation"
    out = []
    for i, b in enumerate(d.branches):
        p = b.excitation if exc else b.frequency_hz
        cross = ((p[:-1] - value) * (p[1:] - value) <= 0) & (p[:-1] != p[1:])
        for j in np.nonzero(cross)[0]:
            stable = bool(_stable_between(d, i, b, p, j, value))
            w = (value - p[j]) / (p[j + 1] - p[j])
            v = (1 - w) * b.velocity_amplitude[j] + w * b.velocity_amplitude[j + 1]
            off = (1 - w) * b.offset[j] + w * b.offset[j + 1]
            out.append(Candidate(i, b.family, int(b.period), bool(b.symmetric), float(v),
                                 float(off), stable))
    return out


def _stable_between(d, i: int, b, p: np.ndarray, j: int, value: float) -> bool:
    a, c = bool(b.stable[j]), bool(b.stable[j + 1])
    if a == c:
        return a
    lo, hi = sorted((p[j], p[j + 1]))
    where = [x.excitation if d.parameter == "excitation" else x.frequency_hz
             for x in d.bifurcations if x.branch == i]
    at = [x for x in where if lo <= x <= hi]
    if not at:  # the change not located: the nearer point's stability
        return a if abs(value - p[j]) <= abs(value - p[j + 1]) else c
    edge = min(at, key=lambda x: abs(x - 0.5 * (lo + hi)))
    # the side of the bifurcation that holds the stable end
    stable_end = p[j] if a else p[j + 1]
    return (value - edge) * (stable_end - edge) > 0


def distance(c: Candidate, velocity: float, offset: float) -> float:
    dv = abs(velocity - c.velocity) / max(VELOCITY_TOLERANCE * c.velocity, VELOCITY_FLOOR)
    return max(dv, abs(offset - c.offset) / OFFSET_TOLERANCE)


def label(candidates: list[Candidate], velocity: float, offset: float) -> dict:
    """The nearest stable orbit to a measurement, as ``rig analyze`` reports it. A measurement
    on no stable orbit but on an unstable one (a ramped sweep lags past the bifurcation where
    its orbit lost stability) says which."""
    stable = [c for c in candidates if c.stable]
    if not stable:
        out = {"on_orbit": False, "orbit": None, "distance": None,
               "note": "no stable orbit of period 1 or 2 predicted here"}
    else:
        c = min(stable, key=lambda c: distance(c, velocity, offset))
        out = _row(c, velocity, offset)
    if not out["on_orbit"]:
        near = [c for c in candidates if not c.stable and distance(c, velocity, offset) <= 1]
        if near:
            out["unstable_orbit"] = _row(min(near, key=lambda c: distance(c, velocity, offset)),
                                         velocity, offset)
    return out


def _row(c: Candidate, velocity: float, offset: float) -> dict:
    dist = distance(c, velocity, offset)
    return {"on_orbit": bool(dist <= 1.0),
            "orbit": {"branch": c.branch, "family": c.family, "period": c.period,
                      "symmetric": c.symmetric, "stable": c.stable,
                      "velocity_amplitude_mm_s": c.velocity * 1e3,
                      "offset_mm": c.offset * 1e3},
            "velocity_difference": (velocity - c.velocity) / c.velocity if c.velocity else None,
            "offset_difference_mm": (offset - c.offset) * 1e3,
            "distance": dist}


def summary(labels: list[dict], values: np.ndarray, unit_scale: float, unit: str) -> dict:
    """How many of the labelled measurements sit on a predicted orbit, the largest distance
    of those that do, and the stretches (in the parameter's people's units) of those that do
    not, with their share."""
    on = [lab for lab in labels if lab["on_orbit"]]
    off = [i for i, lab in enumerate(labels) if not lab["on_orbit"]]
    stretches = []
    for i in off:
        x = float(values[i] * unit_scale)
        if stretches and stretches[-1]["last"] == i - 1:
            stretches[-1].update(last=i, to=x, count=stretches[-1]["count"] + 1)
        else:
            stretches.append({"last": i, "from": x, "to": x, "count": 1, "unstable": 0})
        stretches[-1]["unstable"] += "unstable_orbit" in labels[i]
    n = len(labels)
    return {"labelled": n, "on_predicted_orbit": len(on),
            "on_unstable_orbit": sum("unstable_orbit" in lab for lab in labels),
            "share_on": len(on) / n if n else None,
            "largest_distance_on": max((lab["distance"] for lab in on), default=None),
            "off_orbit": [{f"from_{unit}": s["from"], f"to_{unit}": s["to"],
                           "count": s["count"], "share": s["count"] / n,
                           "on_unstable_orbit": s["unstable"]} for s in stretches],
            "tolerance": {"velocity": VELOCITY_TOLERANCE,
                          "velocity_floor_mm_s": VELOCITY_FLOOR * 1e3,
                          "offset_mm": OFFSET_TOLERANCE * 1e3}}
