"""``rig check --plot``: a sine profile before any I/O (:mod:`rig.control.sine_profile`).

Top, log-log: the base acceleration the profile asks for against frequency, with the alarm and
abort bands about it (each piece's own where it sets them), the crossovers marked and the
protocol's acceleration limit. Bottom: the drive amplitude that the controller's prior (the
rig's shaker model, or its measured transfer function) expects for it, against the drive
limit.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from scipy import constants

from analysis.plots import SYM_COLOUR

G = constants.g


def profile_figure(profile, f_lo: float, f_hi: float, prior_gain, *, alarm_db: float,
                   abort_db: float, accel_limit: float, drive_limit: float,
                   title: str) -> Figure:
    """``prior_gain(f)``: m/s^2 per V; levels and limits in SI."""
    f = np.geomspace(f_lo, f_hi, 400)
    f = np.union1d(f, [c for c in profile.crossovers if f_lo < c < f_hi])
    a = np.array([profile.acceleration(x) for x in f])
    drive = a / np.array([prior_gain(x) for x in f])
    bands = np.array([profile.piece(x).bands(alarm_db, abort_db) for x in f])  # per piece
    fig = Figure(figsize=(7.6, 5.4))
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=(3, 2))
    top.loglog(f, a / G, color=SYM_COLOUR, lw=1.6, label="profile (target)")
    for col, style, name in ((0, "--", "alarm"), (1, ":", "abort")):
        k = 10 ** (bands[:, col] / 20)
        shown = "/".join(f"{x:g}" for x in dict.fromkeys(bands[:, col]))
        top.loglog(f, a * k / G, style, color="#c62828", lw=0.9,
                   label=f"{name} band (+-{shown} dB)")
        top.loglog(f, a / k / G, style, color="#c62828", lw=0.9)
    top.axhline(accel_limit / G, color="black", lw=0.8, label="acceleration limit")
    for c in profile.crossovers:
        if f_lo < c < f_hi:
            top.axvline(c, color="grey", lw=0.7, ls="-.")
            top.annotate(f"{c:.3g} Hz", (c, top.get_ylim()[0]), xytext=(3, 3),
                         textcoords="offset points", fontsize=7, color="grey")
    top.set_ylabel("base acceleration (g)")
    bottom.loglog(f, drive, color="#2e7d32", lw=1.4, label="expected drive (prior)")
    bottom.axhline(drive_limit, color="#c62828", ls="--", lw=0.9, label="drive limit")
    bottom.set_ylabel("drive amplitude (V)")
    bottom.set_xlabel("frequency (Hz)")
    for ax in (top, bottom):
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig
