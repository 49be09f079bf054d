"""The report's sections from the theory alone: Fig. 6 (coexisting responses at 16 Hz and
5.82 mN, the softest suspension) and Fig. 8 (supported mass and aerodynamic power, eqs
5.1-5.2)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from rig.workflows.reproduce.orbits import FIG6
from rig.workflows.reproduce.sections import COLOURS, Section, exact_orbits, orbit_curve


def fig6_section(motor_at, save, orbits=exact_orbits) -> Section:
    sec = Section("6", "Figure 6: coexisting responses, kappa 0.0053, 16 Hz, 5.82 mN",
                  "Fig. 6 (eq 4.10 integrated): the three preloads give responses of very "
                  "different amplitudes; at preload ratio 1.10 the motor is bistable, the level "
                  "is too low for large symmetric motions, and two asymmetric responses (of "
                  "either offset) are possible.")
    f = Figure(figsize=(10, 3.4))
    ax_t, ax_p = f.subplots(1, 2)
    spring, preloads, freq, force = FIG6
    for p in preloads:
        motor = motor_at(spring, p)
        stable = orbits(motor, freq, force)
        kinds = sorted({o.family for o in stable})
        sec.rows.append({"what": f"preload {p:g}: stable exact orbits (velocity mm/s, offset "
                                 "mm)", "paper": "", "theory": "; ".join(
                                     f"{o.family} {o.velocity_amplitude * 1e3:.1f}, "
                                     f"{o.offset * 1e3:+.2f}" for o in stable),
                         "simulated rig": "", "difference": ""})
        if p == 1.10:
            ok = kinds == ["asymmetric"] and len(stable) >= 2
            sec.notes.append(f"Preload 1.10: the stable orbits are {', '.join(kinds)} "
                             f"({len(stable)}): " + ("as the paper says, asymmetric only, in "
                             "mirror pairs." if ok else "not what the paper says."))
        for o in stable:
            t, d, v = orbit_curve(motor, freq, o)
            style = "--" if o.family == "asymmetric" else "-"
            ax_t.plot(np.concatenate([t, t + t[-1] + t[1]]) * 1e3, np.tile(d, 2) * 1e3, style,
                      color=COLOURS[p], lw=1)
            ax_p.plot(d * 1e3, v * 1e3, style, color=COLOURS[p], lw=1)
        ax_p.plot([], [], "-", color=COLOURS[p], label=f"preload {p:g}")
    ax_t.set_xlabel("time (ms)")
    ax_t.set_ylabel("displacement (mm)")
    ax_p.set_xlabel("displacement (mm)")
    ax_p.set_ylabel("velocity (mm/s)")
    ax_p.legend(fontsize=7)
    f.suptitle("Fig. 6: the exact stable orbits (dashed: asymmetric)", fontsize=9)
    f.tight_layout()
    sec.images.append(save(f, "fig6.png"))
    return sec


def _crossing(freqs, values, target):
    """The lowest frequency where ``values`` reaches ``target`` (linear interpolation)."""
    v = np.asarray(values)
    for i in range(1, v.size):
        if np.isfinite(v[i - 1]) and np.isfinite(v[i]) and (v[i - 1] - target) * (
                v[i] - target) <= 0 and v[i] != v[i - 1]:
            return float(freqs[i - 1] + (target - v[i - 1]) * (freqs[i] - freqs[i - 1]) /
                         (v[i] - v[i - 1]))
    return None


def fig8_section(save) -> Section:
    from dataclasses import replace

    from analysis.aero import SECTION_5_2_ETA, Wing, aero_curves
    from analysis.plots import aero_figure
    from sim.motor import MotorParams

    sec = Section("8", "Figure 8: supported mass and aerodynamic power (eqs 5.1-5.2)",
                  "Fig. 8: (a, b) preload 0.95, 50 mN: to bear 16 mg, kappa 0.001 flaps at 10 Hz "
                  "and kappa 0.1 at 30 Hz, which needs more than 70% more power; the "
                  "uncompressed motor cannot bear 16 mg. (c, d) preload 1.10, 200 mN: 250 mg at "
                  "about 33 Hz (softer) against 57 Hz (kappa 0.1); 130 mg by kappa 0.002 at "
                  "14 Hz or by the linear motor at resonance (48 Hz) with almost twice the "
                  "power.")
    base = replace(MotorParams(), eta=SECTION_5_2_ETA)
    freqs = np.linspace(4.0, 70.0, 331)
    wing = Wing.of_beam(base.length)
    for tag, preload, force, cases in (
            ("a, b", 0.95, 50e-3, ((0.001, 16e-6, "10 Hz"), (0.1, 16e-6, "30 Hz"))),
            ("c, d", 1.10, 200e-3, ((0.01, 250e-6, "about 33 Hz"), (0.1, 250e-6, "57 Hz"),
                                    (0.002, 130e-6, "14 Hz")))):
        kappas = [0.001, 0.002, 0.01, 0.1]
        motors = [base.with_kappa(k).with_preload_ratio(preload) for k in kappas]
        motors.append(base.with_kappa(0.001).with_preload_ratio(0.0))
        curves = aero_curves(motors, [f"kappa {k:g}" for k in kappas] + ["uncompressed"],
                             force, freqs, wing)
        by = {c.label: c for c in curves}
        powers = {}
        for kappa, mass, paper in cases:
            c = by[f"kappa {kappa:g}"]
            f_at = _crossing(freqs, c.mass, mass)
            p_at = None if f_at is None else float(np.interp(f_at, freqs, c.power))
            powers[kappa] = p_at
            sec.rows.append({"what": f"({tag}) kappa {kappa:g} bearing {mass * 1e6:g} mg: "
                                     "frequency", "paper": paper,
                             "theory": "never" if f_at is None else
                             f"{f_at:.1f} Hz ({p_at:.1f} W/kg)",
                             "simulated rig": "", "difference": ""})
        lin = by["uncompressed"]
        k = int(np.nanargmax(lin.mass))
        sec.rows.append({"what": f"({tag}) the uncompressed motor's largest mass",
                         "paper": "below 16 mg" if tag == "a, b" else "130 mg at 48 Hz",
                         "theory": f"{lin.mass[k] * 1e6:.1f} mg at {freqs[k]:.1f} Hz "
                                   f"({lin.power[k]:.1f} W/kg)",
                         "simulated rig": "", "difference": ""})
        if tag == "a, b" and powers.get(0.001) and powers.get(0.1):
            sec.rows.append({"what": "(b) power, kappa 0.1 over kappa 0.001, for 16 mg",
                             "paper": "more than 1.7", "theory":
                             f"{powers[0.1] / powers[0.001]:.2f}", "simulated rig": "",
                             "difference": ""})
        title = f"F_m {force * 1e3:g} mN, preload ratio {preload:g} (eqs 5.1-5.2)"
        sec.images.append(save(aero_figure(freqs, [(c.label, c.mass, c.power) for c in curves],
                                           title=title), f"fig8-{preload:g}.png"))
    sec.notes.append("Inconsistent in the paper: eqs 5.1-5.2 with the stated R = 4 L_b and Phi "
                     "do not give the masses Fig. 8 plots under any one reading of Phi and R. "
                     "Here Phi is the peak-to-peak stroke 2 g1 of the largest stable one-term "
                     "response, as written, with no constant tuned to the figure; the power "
                     "ratios the text quotes follow from its quoted frequencies.")
    return sec
