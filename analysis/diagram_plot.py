"""The exact bifurcation diagram as a figure: velocity amplitude against excitation or frequency.

Stable stretches solid, unstable dashed; symmetric branches dark blue, asymmetric orange,
period-2 green (its drive-frequency harmonic); each bifurcation marked by its kind (fold: circle,
pitchfork: square, period doubling: diamond, branch point: triangle); the one-term harmonic
balance faint grey behind, for comparison. The legend lists only what is drawn and sits outside
the axes.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from analysis.plots import ASYM_COLOUR, SYM_COLOUR, finish_response_axes, true_runs

P2_COLOUR = "#2e7d32"
MARKERS = {"fold": "o", "pitchfork": "s", "period-doubling": "D", "branch-point": "^",
           "torus": "*"}
FAMILY_LABEL = {"symmetric": "symmetric", "asymmetric": "asymmetric", "period-2": "period 2"}


def diagram_figure(d, *, title: str = "", one_term: bool = True) -> Figure:
    """Figure of an :class:`analysis.exact.ExactDiagram`."""
    fig = Figure(figsize=(7.8, 4.4))
    ax = fig.add_subplot()
    by_level = d.parameter == "excitation"

    def xs(br):
        return br.excitation * 1e3 if by_level else br.frequency_hz

    drawn = set()
    if one_term:
        drawn |= _one_term(ax, d, by_level)
    colours = {"symmetric": SYM_COLOUR, "asymmetric": ASYM_COLOUR, "period-2": P2_COLOUR}
    for br in d.branches:
        x, v, c = xs(br), br.velocity_amplitude * 1e3, colours[br.family]
        for sl in true_runs(br.stable):
            sl = slice(sl.start, min(sl.stop + 1, x.size))  # join the stretches
            ax.plot(x[sl], v[sl], "-", color=c, lw=1.8)
            drawn.add(("stable", br.family))
        for sl in true_runs(~br.stable):
            sl = slice(max(sl.start - 1, 0), min(sl.stop + 1, x.size))
            ax.plot(x[sl], v[sl], "--", color=c, lw=1.0)
            drawn.add(("unstable", br.family))
    for b in d.bifurcations:
        x = b.excitation * 1e3 if by_level else b.frequency_hz
        ax.plot([x], [b.velocity_amplitude * 1e3], MARKERS.get(b.kind, "x"), ms=5,
                mfc="white", mec="black", zorder=5)
        drawn.add(("bif", b.kind))
    for a, b in d.no_stable_orbit:
        s = 1e3 if by_level else 1.0
        ax.axvspan(a * s, b * s, color="crimson", alpha=0.08, lw=0)
        drawn.add(("gap", ""))
    for key in sorted(drawn):
        kind, what = key
        if kind in ("stable", "unstable"):
            ax.plot([], [], "-" if kind == "stable" else "--", color=colours[what],
                    label=f"{FAMILY_LABEL[what]}, {kind}")
        elif kind == "bif":
            ax.plot([], [], MARKERS.get(what, "x"), mfc="white", mec="black", label=what)
        elif kind == "gap":
            ax.plot([], [], "s", color="crimson", alpha=0.25,
                    label="no stable orbit of period 1 or 2")
        elif kind == "one-term":
            ax.plot([], [], "-", color="0.75", lw=3, label="one-term harmonic balance")
    ax.set_xlabel("excitation force F_m (mN)" if by_level else "drive frequency (Hz)")
    ax.set_ylabel("velocity amplitude, fundamental (mm/s)")
    if by_level:
        ax.set_xlim(0, d.motor.force_from_z(d.raw.bounds[1]) * 1e3)
    return finish_response_axes(fig, ax, title)


def _one_term(ax, d, by_level: bool) -> set:
    from analysis.theory import Model, branches_against_excitation, solve

    m = d.motor
    model = Model.of(m)
    if by_level:
        f = d.fixed
        omega = m.omega_from_hz(f)
        for br in branches_against_excitation(model, omega, d.raw.bounds[1], points=300):
            ax.plot(m.force_from_z(br.z) * 1e3, m.velocity_amplitude(br.g1, f) * 1e3, "-",
                    color="0.75", lw=3, alpha=0.6, zorder=0)
        return {("one-term", "")}
    lo, hi = d.raw.bounds
    omegas = np.linspace(lo, hi, 600)
    sol = solve(model, m.z_from_force(d.fixed), omegas)
    hz = sol.omega * m.omega0 / (2 * np.pi)
    ax.plot(hz, m.length * 2 * np.pi * hz * sol.g1 * 1e3, ".", color="0.75", ms=2, zorder=0)
    return {("one-term", "")}
