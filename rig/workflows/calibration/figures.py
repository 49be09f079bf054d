"""A calibration's figure (matplotlib's object API): what it measured against frequency."""

from __future__ import annotations

from matplotlib.figure import Figure


def figure(cal) -> Figure | None:
    rows = cal.rows
    if not rows or "frequency_hz" not in rows[0] or len(rows) < 2:
        return None
    f = [r["frequency_hz"] for r in rows]
    fig = Figure(figsize=(7.2, 4.8))
    a1, a2 = fig.subplots(2, 1, sharex=True)
    if cal.workflow == "shaker":
        a1.plot(f, [r["gain_g_per_v"] for r in rows], "o-", ms=3, label="measured")
        a1.plot(f, [r["previous_g_per_v"] for r in rows], "--", label="previous prior (model)")
        a1.set_ylabel("drive gain (g/V)")
        a2.plot(f, [r["phase_deg"] for r in rows], "o-", ms=3)
        a2.set_ylabel("phase (deg)")
    elif cal.workflow == "latency":
        a1.plot(f, [r["delay_samples"] for r in rows], "o", label="per frequency")
        a1.axhline(cal.values["latency_samples"], color="k", lw=0.8, label="fitted delay")
        a1.set_ylabel("AO-to-AI delay (samples)")
        a2.plot(f, [r["phase_deg"] for r in rows], "o", label="measured")
        a2.plot(f, [r["shaker_phase_deg"] for r in rows], "x", label="the shaker's share")
        a2.set_ylabel("phase (deg)")
        a2.legend(fontsize=7)
    else:
        a1.plot(f, [r["ratio"] for r in rows], "o-")
        a1.axhline(1.0, color="k", lw=0.8)
        a1.set_ylabel("vibrometer / accelerometer")
        a2.plot(f, [r["phase_deg"] for r in rows], "o-")
        a2.set_ylabel("phase (deg)")
    a2.set_xlabel("frequency (Hz)")
    for a in (a1, a2):
        a.grid(alpha=0.3)
    if a1.get_legend_handles_labels()[0]:
        a1.legend(fontsize=7)
    fig.suptitle(f"rig calibrate {cal.workflow}: {cal.summary[:90]}", fontsize=8)
    fig.tight_layout()
    return fig
