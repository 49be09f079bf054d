"""``rig predict``: theory curves of eq 4.10, one-term harmonic balance checked by Floquet."""

from __future__ import annotations

import json
from dataclasses import replace

from rig.commands.common import excitation, motor_from_args
from rig.errors import UsageError
from rig.units import parse_quantity


def main(args) -> int:
    import numpy as np

    from analysis.prediction import predict_curve, predict_levels
    from rig.units import parse_range

    motor = motor_from_args(args)
    if args.eta_a is not None:
        motor = replace(motor, eta_a=args.eta_a)
    freq = parse_quantity(args.frequency, "frequency").value
    if ":" in args.excitation:
        a, b, n = parse_range(args.excitation, "force", "acceleration")
        lo, hi = (q.value if q.dimension == "force" else motor.modal_force(q.value)
                  for q in (a, b))
        forces = np.linspace(lo, hi, n)
    else:
        forces = np.array([motor.modal_force(excitation(args.excitation, motor))])
    if np.any(forces < 0):
        raise UsageError("excitation must be >= 0")
    exact = not args.one_term_only
    preds = predict_levels(motor, freq, forces, exact=exact)
    if args.plot:
        from analysis.plots import response_figure, save

        branches = predict_curve(motor, freq, float(forces.max()), exact=exact)
        title = (f"{freq:g} Hz, kappa {motor.kappa:.4g}, preload ratio "
                 f"{motor.preload_ratio:.3g}: harmonic balance" + (", Floquet-checked" * exact))
        save(response_figure(branches, title=title), args.plot)
    if args.json:
        print(json.dumps([p.as_dict() for p in preds], indent=1))
        return 0
    print(f"# {freq:g} Hz, kappa {motor.kappa:.4g}, preload ratio {motor.preload_ratio:.3g} "
          f"({motor.stability_class}); velocity = fundamental-harmonic amplitude")
    head = f"{'F_m mN':>8} {'v mm/s':>9} {'exact':>9} {'offset mm':>10} {'type':>10} {'stable':>7}"
    print(head + "  note")
    for p in preds:
        kind = "symmetric" if p.symmetric else "asymmetric"
        ex = (f"{p.exact_velocity_amplitude * 1e3:9.2f}" if p.orbit_found else f"{'-':>9}")
        note = ""
        if exact and not p.orbit_found:
            note = "no periodic orbit near the one-term solution: unreliable"
        elif exact and not p.reliable:
            note = (f"one-term solution unreliable: slow flow says "
                    f"{'stable' if p.stable_slow_flow else 'unstable'}, Floquet says "
                    f"{p.loss_of_stability}")
        print(f"{p.excitation * 1e3:8.3f} {p.velocity_amplitude * 1e3:9.2f} {ex} "
              f"{p.offset * 1e3:10.3f} {kind:>10} {'yes' if p.stable else 'no':>7}  {note}")
    if args.plot:
        print(f"# plot written to {args.plot}")
    return 0
