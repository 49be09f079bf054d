"""The report's sections built from the simulated rig's runs: Figs 3, 4, 5 and 7.

Each :class:`Section` has the paper's statement (its words), a table (what, the paper, the
theory, the simulated rig, the difference) and figures. The theory is the exact continuation
of eq 4.10 (:mod:`analysis.exact`); the simulated rig is the model too, so where the paper's
number is a hardware measurement the difference says how far the model is from the paper's
rig, not a fault of either.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from rig.workflows.reproduce.runs import SPRINGS

COLOURS = {0.75: "#222222", 0.95: "#2e7d32", 1.10: "#c62828"}


@dataclass
class Section:
    figure: str
    title: str
    statement: str
    rows: list[dict] = field(default_factory=list)
    images: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


#: Fig. 5's amplification at 30 mN, preload 0.95: from kappa 0.0426 to 0.0053 (the sweeps
#: whose exact orbits at that level the report compares), and the level, N.
AMPLIFICATION = (0.0426, 0.0053)
AMPLIFICATION_FORCE = 30e-3


def kappa_of(spring_kn_m: float) -> float:
    return dict((float(s), k) for s, k in SPRINGS)[spring_kn_m]


def _pct(a, b) -> str:
    return "" if a is None or b is None or not b else f"{(a / b - 1) * 100:+.1f}%"


def exact_orbits(motor, frequency_hz: float, force: float):
    """The stable exact periodic orbits at this drive (continuation a little past it)."""
    from analysis.exact import excitation_diagram

    return [o for o in excitation_diagram(motor, frequency_hz, force * 1.05).orbits_at(force)
            if o.stable]


def orbit_curve(motor, frequency_hz: float, orbit, samples: int = 256):
    """One period of an exact orbit: (t s, displacement m, velocity m/s)."""
    from analysis.periodic_map import sample_orbit
    from analysis.theory import Model

    m = Model.of(motor)
    z = -float(motor.z_from_force(orbit.excitation))
    w = float(motor.omega_from_hz(frequency_hz))
    g, gp = np.empty(samples), np.empty(samples)
    sample_orbit(orbit.start[0] / motor.length, orbit.start[1] / (motor.length * motor.omega0),
                 m.eta, m.eta_a, m.a, m.b, z, w, orbit.period, samples, g, gp)
    t = np.arange(samples) / samples * orbit.period / frequency_hz
    return t, g * motor.length, gp * motor.length * motor.omega0


def dwell_step(results):
    """A dwell run's dwell step result (its last result is the steady response)."""
    [r] = [x for x in results if x.kind == "dwell"]
    return r


def sweep_result(results):
    """A sweep run's level sweep step result."""
    [r] = [x for x in results if x.kind == "level_sweep"]
    return r


def dwell_sections(runs, analysed, motor_of, save, orbits=exact_orbits) -> list[Section]:
    """Figs 3 and 4: the dwells at 26 Hz, 30.4 mN; ``orbits``: how the exact orbits at a
    drive are had (:mod:`rig.workflows.reproduce.orbits`)."""
    out = []
    for fig, preload, statement in (
            ("3", 0.95, "Fig. 3 (26 Hz, preload ratio 0.95; measured): with the softest axial "
             "suspension the beam shows a 1.99% reduction in RMS velocity against a sinusoid of "
             "the same displacement amplitude, and a 21.2% greater peak acceleration (91.3 "
             "versus 75.3 m/s^2) at the ends of the stroke."),
            ("4", 1.10, "Fig. 4 (26 Hz, 30.4 mN, preload ratio 1.10): eq 4.10 integrated and the "
             "measurements agree qualitatively and in amplitude and phase differences among the "
             "four springs.")):
        sec = Section(fig, f"Figure {fig}: dwells at 26 Hz, preload ratio {preload:g}", statement)
        f = Figure(figsize=(10, 3.4))
        ax_t, ax_p = f.subplots(1, 2)
        for run in [r for r in runs if r.figure == fig]:
            step = dwell_step(analysed[run.task.key])
            item, series = step.results[-1], step.series
            motor = motor_of(run)
            force = item["excitation_mN"] * 1e-3
            stable = orbits(motor, 26.0, force)
            v = item["velocity_amplitude_mm_s"]
            near = min(stable, key=lambda o: abs(o.velocity_amplitude * 1e3 - v), default=None)
            th = None if near is None else near.velocity_amplitude * 1e3
            k = f"k_d {run.spring_kn_m:g} kN/m (kappa {kappa_of(run.spring_kn_m):g})"
            shown = "; ".join(f"{o.velocity_amplitude * 1e3:.1f}" for o in stable)
            if item.get("periodic", True):
                sim, diff = f"{v:.1f}", _pct(v, th) + " (from the nearest)"
            else:  # no steady state to compare with an orbit
                sim, diff = f"{v:.1f}, not periodic at the drive frequency", "n/a"
                near = None
                if stable:
                    sec.notes.append(
                        f"{k}: started from rest, the simulated rig ends in motion that is not "
                        f"periodic at 26 Hz (cross-well), although a stable orbit of "
                        f"{shown} mm/s exists at this level: the responses coexist, and which "
                        "one a run reaches depends on where it starts (see rig campaign's "
                        "basins).")
            sec.rows.append({"what": f"{k}: velocity amplitude (fundamental), mm/s",
                             "paper": "", "theory": f"stable: {shown}" if shown else "none",
                             "simulated rig": sim, "difference": diff})
            t, d, vel = series["t"], series["displacement"], series["velocity"]
            keep = slice(max(0, t.size - int(3 / 26.0 * 4266.67)), t.size)
            line, = ax_t.plot(t[keep] - t[keep][0], vel[keep] * 1e3, lw=1, label=k)
            ax_p.plot(d[keep] * 1e3, vel[keep] * 1e3, lw=1, color=line.get_color())
            if near is not None:
                _, od, ov = orbit_curve(motor, 26.0, near)
                ax_p.plot(od * 1e3, ov * 1e3, ":", color="k", lw=0.8)
            if fig == "3" and run.spring_kn_m == 42.1:
                sec.rows += _fig3_shape(series, 26.0)
        ax_t.set_xlabel("time (s)")
        ax_t.set_ylabel("velocity (mm/s)")
        ax_p.set_xlabel("displacement (mm)")
        ax_p.set_ylabel("velocity (mm/s)")
        ax_t.legend(fontsize=6)
        f.suptitle(f"Fig. {fig} on the simulated rig (dotted: the exact orbit)", fontsize=9)
        f.tight_layout()
        sec.images.append(save(f, f"fig{fig}.png"))
        out.append(sec)
    out[0].notes.append(
        "The paper's 1.99% and 21.2% are measured on the hardware, whose lubricated bearings "
        "add drag; the simulated rig is eq 4.10 with the aerodynamic-like term eta_a of Table "
        "1. Its own reduction and excess are shown for the softest spring.")
    return out


def _fig3_shape(series, f: float) -> list[dict]:
    """The paper's two shape measures of the softest spring's dwell, from the velocity alone:
    the displacement decoder's 20 um steps would bias its amplitude by percents, so the
    displacement is the velocity integrated (whole cycles, mean removed), and the
    acceleration its derivative after the 100 Hz zero-phase low-pass (the decoder's noise
    differentiated would swamp the peak)."""
    from analysis.filters import zero_phase_lowpass

    v = series["velocity"]
    rate = 1.0 / float(np.median(np.diff(series["t"])))
    n = int(int(v.size * f / rate) * rate / f)  # whole cycles
    v = zero_phase_lowpass(v[:n], rate)
    v = v - v.mean()
    d = np.cumsum(v) / rate
    d = d - d.mean()
    x = (d.max() - d.min()) / 2
    w = 2 * math.pi * f
    rms_red = 1 - float(np.std(v)) / (w * x / math.sqrt(2))
    peak = float(np.max(np.abs(np.gradient(v) * rate)))
    return [{"what": "k_d 42.1 kN/m: RMS velocity below the sinusoid of equal displacement",
             "paper": "1.99%", "theory": "", "simulated rig": f"{rms_red * 100:.2f}%",
             "difference": f"{(rms_red * 100 - 1.99):+.2f} points"},
            {"what": "k_d 42.1 kN/m: peak acceleration above the sinusoid's",
             "paper": "21.2% (91.3 vs 75.3 m/s^2)", "theory": "",
             "simulated rig": f"{(peak / (w * w * x) - 1) * 100:.1f}% ({peak:.1f} vs "
                              f"{w * w * x:.1f} m/s^2)",
             "difference": f"{((peak / (w * w * x) - 1) * 100 - 21.2):+.1f} points"}]


def sweep_sections(runs, analysed, motor_of, save, orbits=exact_orbits) -> list[Section]:
    """Figs 5 and 7: the 24 level sweeps against the exact branches."""
    out = []
    for fig, freq in (("5", 16.0), ("7", 26.0)):
        sec = Section(fig, f"Figure {fig}: level sweeps at {freq:g} Hz", {
            "5": "Fig. 5 (16 Hz): softer axial suspension and higher preload amplify the "
                 "velocity; at 30 mN the measured amplification between kappa 0.0426 and 0.0053 "
                 "(f, h) is about 3.6 for preload ratio 0.95.",
            "7": "Fig. 7 (26 Hz): coexisting responses over a broader range of levels than at "
                 "16 Hz; in (d) the high-amplitude response (about 500 mm/s) ends when the "
                 "force is lowered to about 26 mN."}[fig])
        f = Figure(figsize=(10, 8))
        axes = f.subplots(2, 2).ravel()
        at30 = {}
        for ax, (spring, kappa) in zip(axes, SPRINGS, strict=True):
            for run in [r for r in runs if r.figure == fig and r.spring_kn_m == float(spring)]:
                r = sweep_result(analysed[run.task.key])
                c = COLOURS[run.preload]
                w = r.windows
                for d, mk in (("up", "^"), ("down", "v")):
                    pts = [x for x in w if x["direction"] == d and x["periodic"]]
                    ax.plot([x["excitation_mN"] for x in pts],
                            [x["velocity_amplitude_mm_s"] for x in pts], mk, ms=2.5, color=c,
                            alpha=0.6)
                if r.theory is not None:
                    for br in r.theory.branches:
                        v = np.where(br.stable, br.velocity_amplitude * 1e3, np.nan)
                        ax.plot(br.excitation * 1e3, v, "-", color=c, lw=1.2)
                for j in r.jumps:
                    sec.rows.append({
                        "what": f"kappa {kappa:g}, preload {run.preload:g}: jump {j['direction']}"
                                f" ({j['velocity_before_mm_s']:.0f} -> "
                                f"{j['velocity_after_mm_s']:.0f} mm/s), mN",
                        "paper": "", "theory": f"fold {j['exact_fold_mN']:.2f}"
                        if "exact_fold_mN" in j else "",
                        "simulated rig": f"{j['excitation_mN']:.2f} +- "
                                         f"{j['excitation_uncertainty_mN']:.2f}",
                        "difference": f"lag {j['lag_mN']:.2f}" if "lag_mN" in j else ""})
                if fig == "7" and spring == "42.1" and r.theory is not None:
                    seen = set()
                    for b in r.theory.bifurcations:
                        key = (round(b.excitation * 1e5), round(b.velocity_amplitude * 1e2))
                        if b.kind == "fold" and b.jump == "jump-down" and key not in seen:
                            seen.add(key)
                            sec.rows.append({
                                "what": f"kappa 0.0053, preload {run.preload:g}: a branch ends "
                                        "(a down sweep jumps down), mN",
                                "paper": "about 26 mN from about 500 mm/s (7d)",
                                "theory": f"{b.excitation * 1e3:.2f} mN from "
                                          f"{b.velocity_amplitude * 1e3:.0f} mm/s",
                                "simulated rig": "", "difference": ""})
                up = [x for x in w if x["direction"] == "up" and x["periodic"]]
                if up and run.preload == 0.95 and fig == "5" and kappa in AMPLIFICATION:
                    near = min(up, key=lambda x: abs(x["excitation_mN"] - 30.0))
                    th = [o.velocity_amplitude * 1e3 for o in orbits(
                        motor_of(run), freq, AMPLIFICATION_FORCE)]
                    at30[kappa] = (near["velocity_amplitude_mm_s"], max(th, default=np.nan))
            ax.set_title(f"kappa {kappa:g} (k_d {spring} kN/m)", fontsize=8)
            ax.set_xlabel("excitation F_m (mN)")
            ax.set_ylabel("velocity amplitude (mm/s)")
            ax.grid(alpha=0.3)
        for p, c in COLOURS.items():
            axes[0].plot([], [], "-", color=c, label=f"preload {p:g}: exact (stable)")
        axes[0].plot([], [], "^", color="0.4", label="measured up")
        axes[0].plot([], [], "v", color="0.4", label="measured down")
        axes[0].legend(fontsize=6)
        f.suptitle(f"Fig. {fig} on the simulated rig: {freq:g} Hz", fontsize=9)
        f.tight_layout()
        sec.images.append(save(f, f"fig{fig}.png"))
        if all(k in at30 for k in AMPLIFICATION):
            low, high = (at30[k] for k in AMPLIFICATION)
            m, t = high[0] / low[0], high[1] / low[1]
            sec.rows.insert(0, {"what": "amplification at 30 mN, preload 0.95, kappa 0.0426 -> "
                                "0.0053 (up sweep)", "paper": "3.6 (measured)",
                                "theory": f"{t:.2f}", "simulated rig": f"{m:.2f}",
                                "difference": _pct(m, 3.6) + " from the paper"})
            sec.notes.append("The 3.6 is the paper's hardware measurement; the model and the "
                             "simulated rig give their own ratio. The paper's experiments and its "
                             "model differ; the model is the simulator's reference.")
        out.append(sec)
    return out


def save_into(folder: Path):
    def save(fig, name: str) -> str:
        from analysis.plots import save as write

        write(fig, folder / name)
        return name

    return save
