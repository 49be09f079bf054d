"""The swept sine's figure: the response amplitude and phase against frequency, up and down,
over the theory's exact frequency response and the fitted linear mode; the drive-to-acceleration
gain below (matplotlib's object API, no pyplot state)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure
from scipy import constants

from analysis.plots import SYM_COLOUR, finish_stacked, true_runs

DIRECTION_COLOUR = {"up": "#2e7d32", "down": "#c62828"}


def swept_figure(responses: Sequence, fits: Sequence = (), theory=None, *,
                 title: str = "") -> Figure:
    """``responses``: :class:`analysis.swept.SweptResponse` per sweep; ``fits``: (direction,
    :class:`analysis.swept.ModeFit`); ``theory``: an :class:`analysis.exact.ExactDiagram`
    against frequency at the sweep's level (stable branches solid, unstable dashed)."""
    fig = Figure(figsize=(8.0, 7.4))
    a1, a2, a3 = fig.subplots(3, 1, sharex=True)
    if theory is not None:
        labelled = set()
        for br in theory.branches:
            x, v = br.frequency_hz, br.velocity_amplitude * 1e3
            for mask, style in ((br.stable, "-"), (~br.stable, "--")):
                for sl in true_runs(mask):
                    sl = slice(max(sl.start - 1, 0), min(sl.stop + 1, x.size))
                    what = "stable" if style == "-" else "unstable"
                    a1.plot(x[sl], v[sl], style, color=SYM_COLOUR, alpha=0.35,
                            lw=4 if style == "-" else 1.5,
                            label=None if what in labelled else f"theory (exact), {what}")
                    labelled.add(what)
    for r in responses:
        c = DIRECTION_COLOUR.get(r.direction, "k")
        a1.plot(r.frequency_hz, np.abs(r.velocity) * 1e3, "-", color=c, lw=1.1,
                label=f"measured, sweep {r.direction}")
        a2.plot(r.frequency_hz, np.degrees(np.angle(r.mobility)), "-", color=c, lw=1.1)
        a3.plot(r.frequency_hz, np.abs(r.drive_gain) / constants.g, "-", color=c, lw=1.1)
    for direction, fit in fits:
        f = np.concatenate([r.frequency_hz for r in responses])
        grid = np.geomspace(f.min(), f.max(), 400)
        acc = np.median(np.concatenate([np.abs(r.acceleration) for r in responses]))
        a1.plot(grid, np.abs(fit.model(grid)) * acc * 1e3, ":", color="0.3", lw=1,
                label=f"linear fit ({direction}): {fit.natural_frequency_hz:.2f} Hz, "
                      f"eta {fit.eta:.4f}")
    a1.set_ylabel("velocity amplitude (mm/s)\nrelative to supports")
    a2.set_ylabel("phase, velocity to\nbase acceleration (deg)")
    a3.set_ylabel("drive gain (g/V)")
    a3.set_xlabel("drive frequency (Hz)")
    a3.set_xscale("log")
    f_all = np.concatenate([r.frequency_hz for r in responses])
    a3.set_xlim(f_all.min(), f_all.max())
    ticks = [x for x in (1, 2, 5, 10, 20, 50, 100, 200) if f_all.min() <= x <= f_all.max()]
    a3.set_xticks(ticks, [f"{x:g}" for x in ticks])
    a3.set_xticks([], minor=True)
    return finish_stacked(fig, (a1, a2, a3), title)
