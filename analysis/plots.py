"""Figures in the manner of the paper, built on matplotlib's object API (no pyplot state).

- :func:`response_figure`: velocity amplitude against excitation force (Figs 5 and 7): theory
  branches (stable solid, unstable dashed, symmetric black/blue, asymmetric orange; one-term
  solutions the exact check disagrees with are marked with crosses) and measured windows
  (up sweep: upward triangles, down sweep: downward triangles).
- the steps' other figures (dwell, stepped sine, ring-down): :mod:`analysis.step_figures`.
- :func:`aero_figure`: supported mass and mass-specific power against frequency (Fig. 8).

Every function returns a ``matplotlib.figure.Figure``; ``save(fig, path)`` writes it.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

SYM_COLOUR = "#1f3b73"
ASYM_COLOUR = "#d9771e"


def save(fig: Figure, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=130, bbox_inches="tight")
    return path


def true_runs(mask: np.ndarray):
    """Runs of consecutive True in a boolean array, as (start, stop) slices."""
    idx = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
    return [slice(a, b) for a, b in zip(idx[::2], idx[1::2], strict=True)]


def response_figure(
    branches: Sequence | None = None,
    curve=None,
    *,
    title: str = "",
    show_unstable: bool = True,
    off_orbit: np.ndarray | None = None,
    invalid: np.ndarray | None = None,
) -> Figure:
    """Velocity amplitude (mm/s) against excitation force (mN). ``off_orbit``: per window of
    ``curve``, steady but on no predicted stable orbit (drawn filled, in red); ``invalid``:
    per window, taken while the record was not valid (crossed out in black)."""
    fig = Figure(figsize=(7.6, 4.4))
    ax = fig.add_subplot()
    kinds = set()
    for br in branches or ():
        colour = SYM_COLOUR if br.symmetric else ASYM_COLOUR
        f = br.excitation * 1e3
        v = br.velocity_amplitude * 1e3
        for sl in true_runs(br.stable):
            ax.plot(f[sl], v[sl], "-", color=colour, lw=1.8)
            kinds.add("symmetric" if br.symmetric else "asymmetric")
        if show_unstable:
            for sl in true_runs(~br.stable):
                ax.plot(f[sl], v[sl], "--", color=colour, lw=1.0)
                kinds.add("unstable")
        bad = br.unreliable & np.isfinite(v)
        if bad.any():
            ax.plot(f[bad][::8], v[bad][::8], "x", color="crimson", ms=4)
            kinds.add("unreliable")
    if curve is not None and len(curve):
        f = curve.excitation * 1e3
        v = curve.velocity_amplitude * 1e3
        steady = curve.periodic
        for direction, marker, colour in (("up", "^", "#2e7d32"), ("down", "v", "#8e24aa")):
            sel = (curve.direction == direction) & steady
            if sel.any():
                ax.plot(f[sel], v[sel], marker, ms=3.5, mfc="none", color=colour,
                        label=f"measured, {direction} sweep")
        if (~steady).any():
            ax.plot(f[~steady], v[~steady], ".", ms=3, color="grey",
                    label="measured, not periodic (no steady amplitude)")
        if off_orbit is not None and off_orbit.any():
            ax.plot(f[off_orbit], v[off_orbit], "o", ms=4, color="#d32f2f", zorder=5,
                    label="measured, steady, on no predicted stable orbit")
        if invalid is not None and invalid.any():
            ax.plot(f[invalid], v[invalid], "x", ms=5, color="black", zorder=6,
                    label="NOT VALID: drive at its limit, out of tolerance or distorted")
    legend = {"symmetric": ("-", SYM_COLOUR, "theory, symmetric (stable)"),
              "asymmetric": ("-", ASYM_COLOUR, "theory, asymmetric (stable)"),
              "unstable": ("--", "grey", "theory, unstable"),
              "unreliable": ("x", "crimson", "one-term solution unreliable")}
    for key, (style, colour, label) in legend.items():
        if key in kinds:  # only what is drawn
            ax.plot([], [], style, color=colour, label=label)
    ax.set_xlabel("excitation force F_m (mN)")
    ax.set_ylabel("velocity amplitude, fundamental (mm/s)")
    ax.set_xlim(left=0)
    return finish_response_axes(fig, ax, title)


def finish_stacked(fig: Figure, axes, title: str) -> Figure:
    """The end of a figure of stacked axes sharing x: a grid on each, the first from 0 with the
    legend outside on the right, the title over all."""
    for a in axes:
        a.grid(alpha=0.3, which="both")
    axes[0].set_ylim(bottom=0)
    axes[0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig


def finish_response_axes(fig: Figure, ax, title: str) -> Figure:
    """The response plots' common end: amplitude from 0, a grid, the legend (only if anything
    is labelled) outside the data on the right, the title."""
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return fig


def aero_figure(frequency_hz: np.ndarray, series: Sequence[tuple[str, np.ndarray, np.ndarray]],
                *, title: str = "") -> Figure:
    """Supported mass (mg) and specific power (W/kg) against frequency, one line per series.

    ``series`` holds (label, mass in kg, power in W/kg) per curve, each along ``frequency_hz``.
    """
    fig = Figure(figsize=(9.0, 3.6))
    a1, a2 = fig.subplots(1, 2)
    shades = np.linspace(0.0, 0.75, max(len(series), 1))
    for (label, mass, power), s in zip(series, shades, strict=False):
        c = (s, s, s)
        a1.plot(frequency_hz, mass * 1e6, color=c, label=label)
        a2.plot(frequency_hz, power, color=c, label=label)
    a1.set_xlabel("flapping frequency (Hz)")
    a1.set_ylabel("supported mass (mg)")
    a2.set_xlabel("flapping frequency (Hz)")
    a2.set_ylabel("specific aerodynamic power (W/kg)")
    for a in (a1, a2):
        a.grid(alpha=0.3)
    a1.legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig
