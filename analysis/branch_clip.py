"""A diagram's branches clipped to the range asked.

Branches are continued beyond the range (``analysis.diagram.BEYOND``): a branch that leaves
it and turns back at a fold above it comes back as the same branch, and a connection that lies
beyond it is followed instead of being left to a start of its own. What is shown and reported
is the part inside the range: each branch is cut into its runs of points inside, each run
ended by an exact orbit at the bound it crosses (interpolated between the points either side,
corrected there), and the bifurcations outside the range are dropped.
"""

from __future__ import annotations

from dataclasses import fields, replace

import numpy as np

#: A point within this share of the range beyond a bound is inside it.
MARGIN = 1e-9


def clip(branches: list, bifurcations: list, bounds: tuple[float, float], edge) -> tuple:
    """(branches, bifurcations) inside ``bounds``; ``edge(k, i, p, forward)`` is the one-point
    branch of branch k's orbit at bound p between its points i and i + 1, reached from point i
    (``forward``) or from point i + 1 (None if it cannot be had). A branch that goes beyond a
    bound and back between two of its points (a fold just beyond it) is cut there too."""
    lo, hi = bounds
    tol = MARGIN * (hi - lo)
    beyond = {(b.branch, b.index) for b in bifurcations
              if b.kind == "fold" and not lo - tol <= b.parameter <= hi + tol}
    out, where = [], {}  # where[(k, i)] = (new branch, new index of original point i)
    for k, br in enumerate(branches):
        inside = (br.p >= lo - tol) & (br.p <= hi + tol)
        for s, e in _split(_runs(inside), {i for kk, i in beyond if kk == k}):
            head = _edge(edge, k, s - 1, br, lo, hi, False) if s > 0 else None
            tail = _edge(edge, k, e, br, lo, hi, True) if e < br.p.size - 1 else None
            parts = [b for b in (head, _slice(br, s, e + 1), tail) if b is not None]
            shift = s - (head is not None)
            for i in range(s - 1, e + 1):
                where[(k, i)] = (len(out), i - shift)
            out.append(_joined(parts))
    bifs = []
    for b in bifurcations:
        if not lo - tol <= b.parameter <= hi + tol or (b.branch, b.index) not in where:
            continue
        new, index = where[(b.branch, b.index)]
        bifs.append(replace(b, branch=new, index=max(index, 0)))
    return out, bifs


def _runs(inside: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) indices of each run of True."""
    d = np.diff(np.concatenate([[0], inside.astype(int), [0]]))
    return list(zip(np.nonzero(d == 1)[0], np.nonzero(d == -1)[0] - 1, strict=True))


def _split(runs, cuts: set[int]) -> list[tuple[int, int]]:
    """The runs, each cut after every point i in ``cuts`` inside it."""
    out = []
    for s, e in runs:
        for i in sorted(c for c in cuts if s <= c < e):
            out.append((s, i))
            s = i + 1
        out.append((s, e))
    return out


def _edge(edge, k: int, i: int, br, lo: float, hi: float, forward: bool):
    """The orbit where branch k crosses a bound between its points i and i + 1."""
    a, b = br.p[i], br.p[i + 1]
    near_lo = min(a, b) < lo or (lo <= min(a, b) and max(a, b) <= hi and
                                 min(a, b) - lo < hi - max(a, b))
    return edge(k, i, lo if near_lo else hi, forward)


def _slice(br, start: int, stop: int):
    return replace(br, **{f.name: getattr(br, f.name)[start:stop] for f in fields(br)
                          if isinstance(getattr(br, f.name), np.ndarray)})


def _joined(parts: list):
    first = parts[0]
    return replace(first, **{f.name: np.concatenate([getattr(b, f.name) for b in parts])
                             for f in fields(first)
                             if isinstance(getattr(first, f.name), np.ndarray)})
