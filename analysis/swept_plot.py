"""The swept sine's figure: the response amplitude and phase against frequency, up and down,
over the theory's exact frequency response and the fitted linear mode; the transmissibility
(the beam's absolute motion over the base's, dB) and the drive-to-acceleration gain below
(matplotlib's object API, no pyplot state)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure
from scipy import constants

from analysis.plots import SYM_COLOUR, finish_stacked, true_runs
from analysis.step_figures import log_amplitude

DIRECTION_COLOUR = {"up": "#2e7d32", "down": "#c62828"}


def swept_figure(responses: Sequence, fits: Sequence = (), theory=None, *,
                 title: str = "", response_limit: float | None = None,
                 notched: Sequence[tuple[float, float]] = ()) -> Figure:
    """``responses``: :class:`analysis.swept.SweptResponse` per sweep; ``fits``: (direction,
    :class:`analysis.swept.ModeFit`); ``theory``: an :class:`analysis.exact.ExactDiagram`
    against frequency at the sweep's level (stable branches solid, unstable dashed);
    ``response_limit`` (m/s) and the ``notched`` frequency ranges (Hz) where the limiter
    lowered the level: drawn, and the theory then labelled as the unnotched level's. The
    amplitude is on a log axis, the phase unwrapped along each sweep."""
    fig = Figure(figsize=(8.0, 9.4))
    a1, a2, at, a3 = fig.subplots(4, 1, sharex=True, height_ratios=(1.3, 1, 0.9, 0.8))
    if theory is not None:
        labelled = set()
        for br in theory.branches:
            x, v = br.frequency_hz, br.velocity_amplitude * 1e3
            for mask, style in ((br.stable, "-"), (~br.stable, "--")):
                for sl in true_runs(mask):
                    sl = slice(max(sl.start - 1, 0), min(sl.stop + 1, x.size))
                    what = "stable" if style == "-" else "unstable"
                    level = ", at the unnotched level" if notched else ""
                    a1.plot(x[sl], v[sl], style, color=SYM_COLOUR, alpha=0.35,
                            lw=4 if style == "-" else 1.5,
                            label=None if what in labelled else
                            f"theory (exact), {what}{level}")
                    labelled.add(what)
    for r in responses:
        c = DIRECTION_COLOUR.get(r.direction, "k")
        a1.plot(r.frequency_hz, np.abs(r.velocity) * 1e3, "-", color=c, lw=1.1,
                label=f"measured, sweep {r.direction}")
        a2.plot(r.frequency_hz, _unwrapped_deg(r.frequency_hz, r.mobility), "-", color=c,
                lw=1.1)
        at.plot(r.frequency_hz, 20 * np.log10(np.abs(r.transmissibility)), "-", color=c,
                lw=1.1)
        a3.plot(r.frequency_hz, np.abs(r.drive_gain) / constants.g, "-", color=c, lw=1.1)
    for direction, fit in fits:
        f = np.concatenate([r.frequency_hz for r in responses])
        grid = np.geomspace(f.min(), f.max(), 400)
        # at the level measured at each frequency (a profile's changes with it)
        order = np.argsort(f)
        acc = np.interp(grid, f[order], np.concatenate(
            [np.abs(r.acceleration) for r in responses])[order])
        a1.plot(grid, np.abs(fit.model(grid)) * acc * 1e3, ":", color="0.3", lw=1,
                label=f"linear fit ({direction}): {fit.natural_frequency_hz:.2f} Hz, "
                      f"eta {fit.eta:.4f}")
    if response_limit is not None:
        a1.axhline(response_limit * 1e3, color="#c62828", ls="--", lw=1.0,
                   label=f"response limit ({response_limit * 1e3:g} mm/s)")
    for k, (f0, f1) in enumerate(notched):
        a1.axvspan(f0, f1, color="#ffcc80", alpha=0.35, lw=0,
                   label="notched: the level lowered to hold the limit" if k == 0 else None)
    a1.set_ylabel("velocity amplitude (mm/s)\nrelative to supports")
    a2.set_ylabel("phase, velocity to\nbase acceleration\n(deg, unwrapped)")
    at.axhline(0.0, color="0.5", lw=0.8)
    at.set_ylabel("transmissibility,\nbeam to base (dB)")
    a3.set_ylabel("drive gain (g/V)")
    a3.set_xlabel("drive frequency (Hz)")
    a3.set_xscale("log")
    f_all = np.concatenate([r.frequency_hz for r in responses])
    a3.set_xlim(f_all.min(), f_all.max())
    ticks = _ticks(f_all.min(), f_all.max())
    a3.set_xticks(ticks, [f"{x:g}" for x in ticks])
    a3.set_xticks([], minor=True)
    fig = finish_stacked(fig, (a1, a2, at, a3), title)
    log_amplitude(a1)
    return fig


def _unwrapped_deg(frequency_hz: np.ndarray, mobility: np.ndarray) -> np.ndarray:
    """The phase (degrees) unwrapped along the sweep, then shifted by whole turns so that it
    lies within +-180 degrees at the sweep's lowest frequency: an up and a down sweep of the
    same response draw on one another."""
    ph = np.degrees(np.unwrap(np.angle(mobility)))
    ref = ph[int(np.argmin(frequency_hz))]
    return ph - 360.0 * np.round((ref - ((ref + 180.0) % 360.0 - 180.0)) / 360.0)


def _ticks(lo: float, hi: float) -> list[float]:
    """Labels for a log frequency axis: 1-2-5 steps, or every 1-9 step when the range is too
    narrow for three of those."""
    decades = range(int(np.floor(np.log10(lo))), int(np.ceil(np.log10(hi))) + 1)
    for subs in ((1, 2, 5), (1, 2, 3, 4, 5, 6, 7, 8, 9)):
        ticks = [m * 10.0**d for d in decades for m in subs if lo <= m * 10.0**d <= hi]
        if len(ticks) >= 3:
            return ticks
    return ticks
