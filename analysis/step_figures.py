"""Figures of the steps ``rig analyze --plot`` draws, besides the sweep's response curve
(:func:`analysis.plots.response_figure`): matplotlib's object API, no pyplot state.

- :func:`frequency_response_figure`: a stepped sine's amplitude (log axis) and unwrapped phase
  against frequency, measured points over the theory's curve;
- :func:`dwell_figure`: a dwell's displacement and velocity against time and its phase
  portrait, with the predicted orbits drawn over the measured one;
- :func:`ring_down_figure`: a free decay with the fitted exponential envelope.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure

from analysis.plots import finish_stacked

MEASURED = "#2e7d32"
THEORY = "#1f3b73"


def frequency_response_figure(frequency_hz: Sequence[float], velocity: Sequence[float],
                              phase_deg: Sequence[float], *, theory_hz=None,
                              theory_velocity=None, title: str = "",
                              off_orbit: Sequence[bool] | None = None) -> Figure:
    """Velocity amplitude (mm/s, fundamental) and its phase to the base acceleration
    (degrees) against frequency; ``theory_velocity`` (m/s) along ``theory_hz`` behind: one
    column, or two (the largest and the smallest stable solution, where they coexist).
    ``off_orbit``: per frequency, on no predicted stable orbit (drawn as a red cross)."""
    fig = Figure(figsize=(7.6, 5.2))
    a1, a2 = fig.subplots(2, 1, sharex=True)
    if theory_hz is not None:
        tv = np.asarray(theory_velocity, dtype=float).reshape(len(theory_hz), -1)
        a1.plot(theory_hz, tv[:, 0] * 1e3, "-", color=THEORY, lw=1.4,
                label="theory, largest stable one-term solution")
        if tv.shape[1] > 1 and np.nanmax(np.abs(tv[:, 0] - tv[:, 1]), initial=0.0) > 0:
            a1.plot(theory_hz, tv[:, 1] * 1e3, ":", color=THEORY, lw=1.4,
                    label="theory, smallest stable one-term solution")
    a1.plot(frequency_hz, np.asarray(velocity) * 1e3, "o", color=MEASURED, ms=5,
            label="measured")
    if off_orbit is not None and np.any(off_orbit):
        off = np.asarray(off_orbit, bool)
        a1.plot(np.asarray(frequency_hz)[off], np.asarray(velocity)[off] * 1e3, "X",
                color="#d32f2f", ms=8, zorder=5, label="measured, on no predicted stable orbit")
    order = np.argsort(np.asarray(frequency_hz, float))
    unwrapped = np.full(len(order), np.nan)  # in frequency order, no jumps of 360 degrees
    unwrapped[order] = np.degrees(np.unwrap(np.radians(np.asarray(phase_deg, float)[order])))
    a2.plot(np.asarray(frequency_hz)[order], unwrapped[order], "o-", color=MEASURED, ms=5,
            lw=0.8, label="measured")
    a1.set_ylabel("velocity amplitude (mm/s)")
    a2.set_ylabel("phase to base accel. (deg)\nunwrapped")
    a2.set_xlabel("drive frequency (Hz)")
    fig = finish_stacked(fig, (a1, a2), title)
    log_amplitude(a1)
    return fig


def log_amplitude(ax) -> None:
    """An amplitude axis on a log scale (an FRF's), labelled at 1-2-5 steps: a narrow range
    keeps more than one label."""
    from matplotlib.ticker import LogLocator, ScalarFormatter

    lo, hi = ax.get_ylim()
    ax.set_yscale("log")
    if lo <= 0:
        data = np.concatenate([ln.get_ydata() for ln in ax.lines if len(ln.get_ydata())])
        data = data[np.isfinite(data) & (data > 0)]
        lo = float(data.min()) / 1.5 if data.size else 1e-3
    ax.set_ylim(lo, hi * 1.2)
    ax.yaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    ax.yaxis.set_major_formatter(ScalarFormatter())
    ax.yaxis.set_minor_formatter(ScalarFormatter())
    ax.yaxis.set_minor_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    ax.yaxis.get_minor_formatter().set_scientific(False)


def dwell_figure(t_s: np.ndarray, displacement: np.ndarray, velocity: np.ndarray,
                 orbits: Sequence[tuple[str, np.ndarray, np.ndarray]] = (), *,
                 title: str = "") -> Figure:
    """Displacement (mm) and velocity (mm/s) against time and the phase portrait, with each
    predicted orbit (label, displacement m, velocity m) drawn over the measured one."""
    fig = Figure(figsize=(10.0, 3.4))
    a1, a2, a3 = fig.subplots(1, 3)
    a1.plot(t_s, displacement * 1e3, lw=0.9, color=MEASURED)
    a1.set_xlabel("time (s)")
    a1.set_ylabel("displacement (mm)")
    # the measured orbit thick, the predictions thin and dashed over it, in colours of their
    # own: each stays visible where they coincide
    a2.plot(displacement * 1e3, velocity * 1e3, lw=2.0, color=MEASURED, label="measured",
            zorder=3)
    for (label, x, v), colour in zip(orbits, ("#ef6c00", "#6a1b9a", "#00838f", "#5d4037"),
                                     strict=False):
        a2.plot(np.asarray(x) * 1e3, np.asarray(v) * 1e3, "--", lw=1.0, color=colour,
                label=label, zorder=4)
    a2.set_xlabel("displacement (mm)")
    a2.set_ylabel("velocity (mm/s)")
    a2.legend(fontsize=6, loc="upper right")
    a3.plot(t_s, velocity * 1e3, lw=0.9, color=MEASURED)
    a3.set_xlabel("time (s)")
    a3.set_ylabel("velocity (mm/s)")
    for a in (a1, a2, a3):
        a.grid(alpha=0.3)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig


def ring_down_figure(t_s: np.ndarray, velocity: np.ndarray, *, sigma: float, start: float,
                     title: str = "") -> Figure:
    """A free decay (mm/s) with the fitted envelope +-start exp(-sigma t)."""
    fig = Figure(figsize=(6.4, 3.6))
    ax = fig.add_subplot()
    t = t_s - t_s[0]
    ax.plot(t, velocity * 1e3, lw=0.8, color=MEASURED, label="measured")
    env = start * np.exp(-sigma * t) * 1e3
    ax.plot(t, env, "--", color=THEORY, lw=1.2, label=f"fit: decay rate {sigma:.3g} 1/s")
    ax.plot(t, -env, "--", color=THEORY, lw=1.2)
    ax.set_xlabel("time since the drive went off (s)")
    ax.set_ylabel("velocity, beam relative to supports (mm/s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")
    if title:
        ax.set_title(title, fontsize=9)
    return fig


def specimen_title(motor, frequency: str, what: str) -> str:
    """A plot's title: the specimen (spring, kappa, preload), the frequency, what it shows."""
    return (f"k_d {motor.spring_stiffness / 1e3:.4g} kN/m (kappa {motor.kappa:.4g}), preload "
            f"ratio {motor.preload_ratio:.3g}, {frequency}: {what}")
