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
    names = [*order, "non-periodic"]
    colours = [COLOURS[k % len(COLOURS)] for k in range(len(order))] + ["0.8"]
    index = np.array([names.index(lab) for lab in labels])
    xs, vs = np.unique(x0), np.unique(v0)
    if xs.size * vs.size == len(labels):  # a full grid: one cell per state
        from matplotlib.colors import BoundaryNorm, ListedColormap

        cell = np.full((vs.size, xs.size), len(names) - 1)
        cell[np.searchsorted(vs, v0), np.searchsorted(xs, x0)] = index
        ax.pcolormesh(_edges(xs), _edges(vs), cell, cmap=ListedColormap(colours),
                      norm=BoundaryNorm(np.arange(len(names) + 1) - 0.5, len(names)))
    else:
        ax.scatter(x0, v0, c=[colours[i] for i in index], marker="s", s=12)
    for k, lab in enumerate(names):
        share = float(np.mean(index == k))
        if share > 0:
            ax.plot([], [], "s", color=colours[k], label=f"{lab} ({share:.0%})")
    ax.set_xlabel("initial displacement (mm)")
    ax.set_ylabel("initial velocity (mm/s)")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return fig


def _edges(centres: np.ndarray) -> np.ndarray:
    if centres.size == 1:
        return np.array([centres[0] - 0.5, centres[0] + 0.5])
    mid = (centres[1:] + centres[:-1]) / 2
    return np.concatenate([[2 * centres[0] - mid[0]], mid, [2 * centres[-1] - mid[-1]]])
