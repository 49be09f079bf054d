"""``rig aero``: supported mass and aerodynamic power against frequency (eqs 5.1-5.2, Fig. 8)."""

from __future__ import annotations

from rig.files.units import parse_quantity


def main(args) -> int:
    if args.plot:  # a figure is never written over
        from rig.commands.common import new_output_file

        new_output_file(args.plot, "--plot")
    from dataclasses import replace

    import numpy as np

    from analysis.aero import SECTION_5_2_ETA, Wing, aero_curves
    from sim.motor import MotorParams

    eta = SECTION_5_2_ETA if args.eta is None else args.eta
    force = parse_quantity(args.excitation, "force").value
    lo, hi, n = (parse_quantity(x, "frequency").value if i < 2 else int(x)
                 for i, x in enumerate(args.frequencies.split(":")))
    freqs = np.linspace(lo, hi, n)
    kappas = np.geomspace(args.kappa_min, args.kappa_max, args.curves)
    base = replace(MotorParams(), eta=eta)
    motors = [base.with_kappa(k).with_preload_ratio(args.preload_ratio) for k in kappas]
    labels = [f"kappa {k:.3g}" for k in kappas]
    motors.append(base.with_kappa(float(kappas[0])).with_preload_ratio(0.0))
    labels.append("uncompressed")
    curves = aero_curves(motors, labels, force, freqs, Wing.of_beam(base.length))
    print(f"# eqs 5.1-5.2, F_m {force * 1e3:g} mN, preload ratio {args.preload_ratio:g}, eta "
          f"{eta:g}; Phi = peak-to-peak g_hat / L_b = 2 g1 (largest stable one-term "
          "response); mass in mg, power in W/kg")
    print("f Hz    " + "  ".join(f"{c.label:>22}" for c in curves))
    for i in range(0, freqs.size, max(1, freqs.size // 20)):
        cells = [f"{c.mass[i] * 1e6:10.1f} mg {c.power[i]:7.1f}" for c in curves]
        print(f"{freqs[i]:6.1f}  " + "  ".join(f"{x:>22}" for x in cells))
    if args.plot:
        from analysis.plots import aero_figure, save

        title = (f"F_m {force * 1e3:g} mN, preload ratio {args.preload_ratio:g} "
                 f"(eqs 5.1-5.2, Fig. 8)")
        save(aero_figure(freqs, [(c.label, c.mass, c.power) for c in curves], title=title),
             args.plot)
        print(f"# plot written to {args.plot}")
    return 0
