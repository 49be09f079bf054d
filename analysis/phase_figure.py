"""Figures of the phase-locked steps (:mod:`rig.planning.steps.phase_points`).

- :func:`points_figure`: a backbone's or a phase sweep's points, velocity amplitude against
  frequency, over the exact frequency response of eq 4.10 at the level where the step computed
  one (stable branches solid, branches unstable under a fixed frequency dashed); each point
  drawn filled where a fixed frequency could hold it and open in red where it could not (it
  lies on a branch only phase control can hold), with its own exact orbit as a cross.
- :func:`track_figure`: a resonance dwell's drive frequency, phase and level against time.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from analysis.plots import ASYM_COLOUR, SYM_COLOUR, finish_response_axes, finish_stacked, true_runs


def points_figure(result, data, what: str) -> Figure | None:
    rows = [r for r in result.results if "frequency_hz" in r]
    if not rows:
        return None
    fig = Figure(figsize=(7.6, 4.6))
    ax = fig.add_subplot()
    theory = result.theory
    drawn = set()
    if theory is not None:
        for br in theory.branches:
            colour = SYM_COLOUR if br.symmetric else ASYM_COLOUR
            f, v = br.frequency_hz, br.velocity_amplitude * 1e3
            for sl in true_runs(br.stable):
                ax.plot(f[sl], v[sl], "-", color=colour, lw=1.4)
                drawn.add("stable")
            for sl in true_runs(~br.stable):
                ax.plot(f[sl], v[sl], "--", color=colour, lw=1.0)
                drawn.add("unstable")
    f = np.array([r["frequency_hz"] for r in rows])
    v = np.array([r["velocity_mm_s"] for r in rows])
    held = np.array([r.get("stable_at_fixed_frequency", True) for r in rows], bool)
    if held.any():
        ax.plot(f[held], v[held], "o", ms=5, color="#2e7d32", zorder=5,
                label="measured, phase locked")
    if (~held).any():
        ax.plot(f[~held], v[~held], "o", ms=6, mfc="none", mew=1.6, color="#d32f2f", zorder=5,
                label="measured, on a branch unstable at a fixed frequency")
    ex = [(r["exact_frequency_hz"], r["exact_velocity_mm_s"]) for r in rows
          if "exact_frequency_hz" in r]
    if ex:
        e = np.array(ex)
        ax.plot(e[:, 0], e[:, 1], "x", ms=5, color="black", zorder=6,
                label="exact orbit at the point's level and phase")
    if len(rows) > 1 and result.kind == "backbone":
        ax.plot(f, v, "-", color="#2e7d32", lw=0.8, alpha=0.6)
    for key, style, label in (("stable", "-", "exact, stable at a fixed frequency"),
                              ("unstable", "--", "exact, unstable at a fixed frequency")):
        if key in drawn:
            ax.plot([], [], style, color="grey", label=label)
    ax.set_xlabel("drive frequency (Hz)")
    ax.set_ylabel("velocity amplitude, fundamental (mm/s)")
    title = f"step {result.index + 1}: {what}"
    if theory is not None:
        title += f" (exact response at {theory.fixed * 1e3:.3g} mN)"
    return finish_response_axes(fig, ax, title)


def track_figure(result, data) -> Figure | None:
    s = result.series
    if not s or not len(s["t"]):
        return None
    fig = Figure(figsize=(7.6, 6.0))
    axes = fig.subplots(3, 1, sharex=True)
    t = s["t"]
    axes[0].plot(t, s["measured_g"] * 1e3, color=SYM_COLOUR, lw=1.0, label="base acceleration")
    axes[0].set_ylabel("base acceleration (mg)")
    axes[1].plot(t, s["frequency_hz"], color="#2e7d32", lw=1.0, label="drive frequency")
    axes[1].set_ylabel("frequency (Hz)")
    axes[2].plot(t, s["phase_deg"], color="#d9771e", lw=1.0, label="phase, measured")
    axes[2].plot(t, s["target_deg"], "--", color="black", lw=0.8, label="phase target")
    axes[2].set_ylabel("phase (deg)")
    axes[2].set_xlabel("time from the run's start (s)")
    for ax in axes[1:]:
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    finish_stacked(fig, axes, f"step {result.index + 1}: resonance dwell: the frequency follows "
                              "the phase target")
    axes[1].set_ylim(auto=True)
    return fig
