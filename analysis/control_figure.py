"""The control plot of a sine step: what a vibration test engineer reads first.

Top: the measured base acceleration (the controller's tracked amplitude, g) against its target,
with the alarm and abort lines around the target (+-dB bands) on a log axis; blocks taken with
the drive at its limit, out of tolerance or distorted are marked. Bottom: the drive amplitude
(V) with the drive limit. Time is the run's, from its start.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure


def control_figure(records: list[dict], *, alarm_db: float, abort_db: float, drive_limit: float,
                   invalid: np.ndarray | None = None, title: str = "") -> Figure | None:
    """``records``: the step's ``/control`` records (``t``, ``target_g``, ``measured_g``,
    ``drive_v``); ``invalid``: per record, not valid (crossed out). None without records."""
    rows = [r for r in records if (r.get("frequency_hz") or 0) > 0]
    if not rows:
        return None
    t = np.array([r["t"] for r in rows])
    target = np.array([r["target_g"] or np.nan for r in rows], float)
    measured = np.array([r["measured_g"] or np.nan for r in rows], float)
    drive = np.array([r["drive_v"] for r in rows], float)
    target[target <= 0] = np.nan
    measured[measured <= 0] = np.nan
    fig = Figure(figsize=(8.4, 5.2))
    top, bottom = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    for db, style, label in ((abort_db, ":", "abort"), (alarm_db, "--", "alarm")):
        for sign in (1, -1):
            top.plot(t, target * 10 ** (sign * db / 20), style, color="#c62828", lw=0.9,
                     label=f"{label} lines (+-{db:g} dB)" if sign > 0 else None)
    top.plot(t, target, "-", color="grey", lw=1.2, label="target")
    top.plot(t, measured, "-", color="#1565c0", lw=1.4, label="measured (control)", zorder=4)
    if invalid is not None and invalid.any():
        top.plot(t[invalid], measured[invalid], "x", color="black", ms=4, zorder=5,
                 label="NOT VALID (drive at its limit, out of tolerance, distorted)")
    top.set_yscale("log")
    top.set_ylabel("base acceleration (g)")
    bottom.plot(t, drive, "-", color="#2e7d32", lw=1.2, label="drive amplitude")
    bottom.axhline(drive_limit, color="#c62828", ls="--", lw=0.9,
                   label=f"drive limit ({drive_limit:g} V)")
    bottom.set_ylabel("drive (V)")
    bottom.set_xlabel("time from the run's start (s)")
    bottom.set_ylim(0, drive_limit * 1.1)
    for ax in (top, bottom):
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig
