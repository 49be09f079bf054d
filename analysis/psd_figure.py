"""The random step's figure: the control PSD against its reference with the alarm and abort
lines, and the PSD of each other channel, on log-log axes sharing the frequency."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import FixedLocator, LogLocator, NullFormatter, ScalarFormatter

CONTROL_COLOUR = "#c0392b"
REFERENCE_COLOUR = "#222222"


def psd_figure(psd: dict | None, *, title: str = "") -> Figure:
    """``psd``: the ``psd`` entry of a random step's result (``rig analyze``)."""
    if not psd:
        fig = Figure(figsize=(7.6, 3))
        fig.add_subplot().text(0.5, 0.5, "no PSD estimate", ha="center")
        return fig
    f = np.asarray(psd["frequency_hz"])
    ref = np.asarray(psd["reference_g2_hz"])
    channels = psd["channels"]
    names = list(channels)
    fig = Figure(figsize=(7.6, 2.6 + 2.0 * len(names)))
    axes = fig.subplots(len(names), 1, sharex=True,
                        gridspec_kw={"height_ratios": [2] + [1] * (len(names) - 1)})
    ax = axes[0]
    for db, style, label in ((psd["abort_db"], ":", "abort"), (psd["alarm_db"], "--", "alarm")):
        k = 10 ** (db / 10)
        ax.plot(f, ref * k, style, color="#7f8c8d", lw=1.0, label=f"{label} +-{db:g} dB")
        ax.plot(f, ref / k, style, color="#7f8c8d", lw=1.0)
    ax.plot(f, ref, "-", color=REFERENCE_COLOUR, lw=1.4, label="reference", zorder=3)
    control = channels[names[0]]
    ax.plot(f, control["psd"], "-", color=CONTROL_COLOUR, lw=1.2,
            label=f"control ({names[0]})", zorder=4)
    ax.set_ylabel(f"PSD, {control['unit']}")
    ax.legend(fontsize=7, loc="best")
    for ax, name in zip(axes[1:], names[1:], strict=True):
        ax.plot(f, channels[name]["psd"], "-", color="#1f3b73", lw=1.0)
        ax.set_ylabel(f"{name}\n{channels[name]['unit']}", fontsize=8)
    for ax in axes:
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
        ax.yaxis.set_major_locator(LogLocator(base=10, numticks=8))
    ticks = [t for t in (1, 2, 5, 10, 20, 50, 100, 150, 200) if f[0] <= t <= f[-1]]
    axes[-1].xaxis.set_major_locator(FixedLocator(ticks))
    axes[-1].xaxis.set_major_formatter(ScalarFormatter())
    axes[-1].xaxis.set_minor_formatter(NullFormatter())
    axes[-1].set_xlabel("frequency, Hz")
    axes[-1].set_xlim(f[0], f[-1])
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig
