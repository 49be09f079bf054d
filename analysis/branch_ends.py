"""The ends of the branches of an exact diagram that stop where they meet another family."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from analysis.continuation import Point


def close_ends(traces, meets: dict, cont: dict, maps: dict) -> None:
    """End each branch that stopped at another family exactly at the located bifurcation it
    meets there (an asymmetric branch at its pitchfork, a period-2 one at its period
    doubling), instead of a fraction of a step before it. ``meets`` maps a family to the one
    whose "period-doubling" crossings it ends at; ``traces`` are (family, Trace), changed in
    place."""
    for n, (family, trace) in enumerate(traces):
        if family not in meets or "bifurcation" not in trace.end:
            continue
        cands = [c.point for f, t in traces if f == meets[family]
                 for c in t.crossings if c.kind == "period-doubling"]
        scale = cont[family].scale
        for end in (0, -1):
            q = trace.points[end]
            v = np.array([*q.x, q.p]) / scale
            best = min(cands, default=None, key=lambda c: np.linalg.norm(
                np.array([*c.x, c.p]) / scale - v))
            dist = None if best is None else np.linalg.norm(np.array([*best.x, best.p]) / scale
                                                            - v)
            if dist is None or dist > 0.1 or dist == 0.0:  # none near, or closed already
                continue
            _, mono, dp = maps[family].evaluate(best.x, best.p)
            pt = Point(best.x, best.p, mono, dp, q.tangent)
            if end == 0:
                trace.points.insert(0, pt)
                trace.crossings = [replace(c, index=c.index + 1) for c in trace.crossings]
            else:
                trace.points.append(pt)
        traces[n] = (family, trace)
