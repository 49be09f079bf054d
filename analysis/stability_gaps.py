"""Where no orbit of a bifurcation diagram is stable: the ranges reported as such.

Over such a range no stable orbit of period 1 or 2 exists, so the motion there is of a higher
period or chaotic (for a bistable beam, usually cross-well); it is reported, never papered over
by an unstable branch.
"""

from __future__ import annotations

import numpy as np


def no_stable_ranges(branches, bifs, bounds) -> list[tuple[float, float]]:
    """Sub-ranges of ``bounds`` where no branch has a stable orbit. A stretch between two
    points counts as stable up to the located bifurcation where stability changes in it."""
    lo, hi = bounds
    grid = np.linspace(lo, hi, 4001)
    covered = np.zeros(grid.size, bool)
    at = {(b.branch, b.index): b.parameter for b in bifs}
    for k, br in enumerate(branches):
        for i in range(br.p.size - 1):
            a, b = br.p[i], br.p[i + 1]
            if br.stable[i] != br.stable[i + 1]:
                if (k, i) not in at:
                    continue
                a, b = (a, at[k, i]) if br.stable[i] else (at[k, i], b)
            elif not br.stable[i]:
                continue
            a, b = sorted((a, b))
            covered |= (grid >= a) & (grid <= b)
    out = []
    i = 0
    while i < grid.size:
        if covered[i]:
            i += 1
            continue
        j = i
        while j + 1 < grid.size and not covered[j + 1]:
            j += 1
        if j > i:
            out.append((float(grid[i]), float(grid[j])))
        i = j + 1
    return out
