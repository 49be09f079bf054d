"""The picture of a basin map: each initial state coloured by the attractor it reaches."""

from __future__ import annotations

from collections import Counter

import numpy as np
from matplotlib.figure import Figure

COLOURS = ("#1f3b73", "#d9771e", "#2e7d32", "#c62828", "#6a1b9a", "#00838f", "#8d6e63",
           "#f9a825")


def basin_figure(x0_mm, v0_mm_s, labels, *, title: str = "") -> Figure:
    """``labels``: the attractor of each state; the largest basins get the first colours,
    non-periodic states grey."""
    x0, v0 = np.asarray(x0_mm, float), np.asarray(v0_mm_s, float)
    counts = Counter(labels)
    order = [lab for lab, _ in counts.most_common() if lab != "non-periodic"]
    fig = Figure(figsize=(7.6, 5.0))
    ax = fig.add_subplot()
    dx = np.min(np.diff(np.unique(x0))) if np.unique(x0).size > 1 else 1.0
    dv = np.min(np.diff(np.unique(v0))) if np.unique(v0).size > 1 else 1.0
    for k, lab in enumerate([*order, "non-periodic"]):
        sel = np.array([s == lab for s in labels])
        if not sel.any():
            continue
        colour = "0.75" if lab == "non-periodic" else COLOURS[k % len(COLOURS)]
        ax.scatter(x0[sel], v0[sel], marker="s", s=max(4.0, 3000.0 / len(labels)),
                   color=colour, label=f"{lab} ({sel.sum() / len(labels):.0%})")
    ax.set_xlim(x0.min() - dx / 2, x0.max() + dx / 2)
    ax.set_ylim(v0.min() - dv / 2, v0.max() + dv / 2)
    ax.set_xlabel("initial displacement (mm)")
    ax.set_ylabel("initial velocity (mm/s)")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return fig
