"""A branch's points with its located folds put among them (:func:`with_folds`).

Continuation steps past a fold and locates it between two points; the points themselves stay
on one side. An orbit at a parameter value between the fold and the last point before it
(a sliver, as narrow as 1e-5 of the value) is found only when the fold is one of the points.
"""

from __future__ import annotations

import numpy as np


def with_folds(br, folds) -> tuple[np.ndarray, np.ndarray]:
    """The branch's parameter values and states with its located folds put in their places:
    an orbit between a fold and the branch's last point before it is found too."""
    folds = [f for f in folds if f.kind == "fold"]
    if not folds:
        return br.p, br.x
    p, x = list(br.p), list(br.x)
    for f in sorted(folds, key=lambda f: -f.index):  # from the end: the indices hold
        p.insert(f.index + 1, f.parameter)
        x.insert(f.index + 1, np.asarray(f.state, float))
    return np.array(p), np.array(x)
