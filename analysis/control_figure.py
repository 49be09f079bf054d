"""The control plot of a sine step: what a vibration test engineer reads first.

Top: the measured base acceleration (the controller's tracked amplitude, g) against its target,
with the alarm and abort lines around the target (+-dB bands, a sine profile's piece's own
where it sets them) on a log axis; blocks taken with the drive at its limit, out of tolerance
or distorted are marked; where a limit notched the target, the time is shaded, named after the
limit that did (several limits: each its own colour). Bottom: the drive amplitude (V) with the
drive limit. Time is the run's, from its start.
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
    for key, db, style, label in (("abort_band_db", abort_db, ":", "abort"),
                                  ("alarm_band_db", alarm_db, "--", "alarm")):
        band = np.array([r.get(key, db) for r in rows], float)  # a profile's piece's own
        shown = "/".join(f"{x:g}" for x in dict.fromkeys(band))
        for sign in (1, -1):
            top.plot(t, target * 10 ** (sign * band / 20), style, color="#c62828", lw=0.9,
                     label=f"{label} lines (+-{shown} dB)" if sign > 0 else None)
    _notches(top, t, rows)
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


NOTCH_COLOURS = ("#f9a825", "#8e24aa", "#00897b", "#6d4c41")


def _notches(ax, t: np.ndarray, rows: list[dict]) -> None:
    """Shade where a limit notched the target (deeper than 0.1 dB), by the limit that did."""
    depth = np.array([r.get("notch_db") or 0.0 for r in rows], float)
    who = [r.get("limiting", "notched") or "notched" for r in rows]
    on = depth > 0.1
    names = list(dict.fromkeys(w for w, o in zip(who, on, strict=True) if o))
    for k, name in enumerate(names):
        mask = on & np.array([w == name for w in who])
        edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
        for j, (a, b) in enumerate(zip(edges[::2], edges[1::2], strict=True)):
            ax.axvspan(t[a], t[min(b, len(t) - 1)], color=NOTCH_COLOURS[k % len(NOTCH_COLOURS)],
                       alpha=0.25, lw=0, label=(f"notched by {name}" if name != "notched"
                                                else "notched (response limit)") if j == 0
                       else None)
