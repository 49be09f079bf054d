"""``rig predict``: the exact periodic orbits of eq 4.10 and their bifurcations, the one-term
harmonic balance beside them (``--one-term-only``: the harmonic balance alone, Floquet-checked).
"""

from __future__ import annotations

import json
import math
from dataclasses import replace

from rig.commands import predict_census as pc
from rig.commands.common import excitation, motor_from_args
from rig.errors import UsageError
from rig.files.units import parse_quantity

#: Frequencies of a response's census when --frequency gives no COUNT.
CENSUS_FREQUENCIES = 9


def main(args) -> int:
    if args.plot:  # a figure is never written over, and where it goes is known first
        from rig.commands.common import new_output_file

        new_output_file(args.plot, "--plot")
    if args.census and args.one_term_only:
        raise UsageError("--census checks the exact continuation: not with --one-term-only")
    if args.workers is not None and not 1 <= args.workers <= 256:
        raise UsageError(f"--workers must be 1 to 256, got {args.workers}")
    motor = motor_from_args(args)
    if args.eta_a is not None:
        motor = replace(motor, eta_a=args.eta_a)
    if ":" in args.frequency:
        if args.one_term_only:
            raise UsageError("--one-term-only takes one --frequency, not a range")
        return _frequency_response(args, motor)
    freq = parse_quantity(args.frequency, "frequency").value
    if not freq > 0:
        raise UsageError(f"--frequency must be > 0, got {args.frequency}")
    forces = _forces(args, motor)
    if args.one_term_only:
        return _one_term(args, motor, freq, forces)
    return _levels(args, motor, freq, forces)


def _forces(args, motor):
    import numpy as np

    from rig.files.units import parse_range

    if ":" in args.excitation:
        a, b, n = parse_range(args.excitation, "force", "acceleration")
        lo, hi = (q.value if q.dimension == "force" else motor.modal_force(q.value)
                  for q in (a, b))
        forces = np.linspace(lo, hi, n)
    else:
        forces = np.array([motor.modal_force(excitation(args.excitation, motor))])
    if np.any(forces < 0):
        raise UsageError("excitation must be >= 0")
    return forces


def _specimen(motor) -> str:
    return (f"kappa {motor.kappa:.4g}, preload ratio {motor.preload_ratio:.3g} "
            f"({motor.stability_class})")


# ---- excitation: orbits at the levels asked, the diagram from 0 to the largest ---------------

def _levels(args, motor, freq, forces) -> int:
    from analysis.census_report import census_at
    from analysis.exact import excitation_diagram, pair_with_one_term

    top = float(forces.max())
    d = excitation_diagram(motor, freq, max(top * 1.02, 1e-4), asked=forces)
    rows = [(float(f), pair_with_one_term(motor, freq, float(f), d.orbits_at(float(f))))
            for f in forces]
    # every negative statement is checked at its level by integration, and so is every level
    # the diagram integrated at anyway
    done = {round(float(c.p), 15) for c in d.raw.censuses}
    checks = {f: census_at(d, f) for f, pairs in rows
              if any(p.orbit is None for p in pairs)
              or round(float(motor.z_from_force(f)), 15) in done}
    scans = pc.scan(args, d, [float(f) for f in forces]) if args.census else []
    if args.plot:
        _plot(args.plot, d, motor, f"{freq:g} Hz, {_specimen(motor)}")
    if args.json:
        out = {"orbits": [_row_dict(f, p) for f, ps in rows for p in ps],
               "checks": [pc.census_dict(c) for c in checks.values()],
               "diagram": d.as_dict()}
        if args.census:
            out["census"] = [pc.census_dict(c) for c in scans]
        print(json.dumps(out, indent=1))
        return pc.status(scans)
    print(f"# {freq:g} Hz, {_specimen(motor)}: exact periodic orbits of eq 4.10 "
          "(continuation); the one-term harmonic balance beside them")
    print("# v: fundamental velocity amplitude; v_pp/2: half the peak-to-peak velocity")
    print(f"{'F_m mN':>8} {'v mm/s':>8} {'v_pp/2':>8} {'offset mm':>10} {'type':>10} "
          f"{'period':>6} {'stable':>6} {'|mu|max':>8} {'1-term':>8} {'diff':>7}  note")
    for f, pairs in rows:
        for p in pairs:
            print(_row_text(f, p, motor.is_bistable))
        if f in checks:
            _print_census(checks[f], "mN", 1e3)
    _print_bifurcations(d, "excitation")
    if args.census:
        pc.print_scan(scans, d, "F_m mN", 1e3)
    if args.plot:
        print(f"# plot written to {args.plot}")
    return pc.status(scans)


def _row_dict(force, p) -> dict:
    o = p.orbit
    one = None if math.isnan(p.one_term_velocity) else p.one_term_velocity * 1e3
    if o is None:
        return {"excitation_mN": force * 1e3, "exact_orbit": False,
                "one_term_velocity_amplitude_mm_s": one, "stable": False,
                "note": "one-term solution with no exact orbit nearby"}
    return {"excitation_mN": force * 1e3, "exact_orbit": True,
            "velocity_amplitude_mm_s": o.velocity_amplitude * 1e3,
            "velocity_half_range_mm_s": o.velocity_half_range * 1e3,
            "offset_mm": o.offset * 1e3, "symmetric": o.symmetric, "period": o.period,
            "stable": o.stable, "cross_well": o.cross_well,
            "multipliers": [[m.real, m.imag] for m in o.multipliers],
            "one_term_velocity_amplitude_mm_s": one,
            "one_term_stable": p.one_term_stable,
            "one_term_difference": None if math.isnan(p.difference) else p.difference}


def _row_text(force, p, bistable: bool) -> str:
    o = p.orbit
    one = "-" if math.isnan(p.one_term_velocity) else f"{p.one_term_velocity * 1e3:8.2f}"
    if o is None:
        return (f"{force * 1e3:8.3f} {'-':>8} {'-':>8} {'-':>10} {'one-term':>10} {'-':>6} "
                f"{'no':>6} {'-':>8} {one:>8} {'-':>7}  no exact orbit near this one-term "
                "solution: not a response to expect (checked by integration: below)")
    kind = o.family
    mu = max(abs(m) for m in o.multipliers)
    diff = "-" if math.isnan(p.difference) else f"{p.difference:+7.1%}"
    note = []
    if o.cross_well and bistable:
        note.append("cross-well")
    if p.one_term_stable is not None and p.one_term_stable != o.stable:
        note.append(f"one-term slow flow says {'stable' if p.one_term_stable else 'unstable'}")
    offset = 0.0 if o.symmetric else o.offset * 1e3
    return (f"{force * 1e3:8.3f} {o.velocity_amplitude * 1e3:8.2f} "
            f"{o.velocity_half_range * 1e3:8.2f} {offset:10.3f} {kind:>10} "
            f"{o.period:>6} {'yes' if o.stable else 'no':>6} {mu:8.3f} {one:>8} {diff:>7}  "
            + "; ".join(note))


def _print_bifurcations(d, parameter: str) -> None:
    unit = "mN" if parameter == "excitation" else "Hz"
    print(f"# bifurcations ({len(d.branches)} branches; mirror-image pairs of asymmetric "
          "branches share theirs)")
    seen = set()
    for b in d.bifurcations:
        where = b.excitation * 1e3 if parameter == "excitation" else b.frequency_hz
        key = (b.kind, round(where, 4), round(b.velocity_amplitude * 1e3, 3))
        if key in seen:
            continue
        seen.add(key)
        fam = d.branches[b.branch].family
        jump = f"  ({b.jump} of a sweep)" if b.jump else ""
        print(f"  {b.kind:<16} at {where:9.3f} {unit}  {fam:<10} period {b.period}, "
              f"v {b.velocity_amplitude * 1e3:8.2f} mm/s{jump}")
    from analysis.census_report import census_at

    scale = 1e3 if parameter == "excitation" else 1.0
    for a, b in d.no_stable_orbit:
        print(f"# no stable periodic orbit of period 1 or 2 from {a * scale:.2f} to "
              f"{b * scale:.2f} {unit}: the motion there is of higher period or chaotic")
        _print_census(census_at(d, 0.5 * (a + b)), unit, scale)


def _print_census(c, unit: str, scale: float) -> None:
    """The integrations' check at one level or frequency, one line per attractor."""
    print(f"#   integrated from {c.starts} starts at {c.value * scale:.3f} {unit}, eq 4.10 "
          "settles on:")
    for r in c.reached:
        print(f"#     {r.label()}")
    for r in c.missed:
        print(f"#   NOT FOUND by continuation: {r.label()}")


# ---- frequency response ---------------------------------------------------------------------

def _frequency_response(args, motor) -> int:
    import numpy as np

    from analysis.exact import frequency_diagram

    parts = args.frequency.split(":")
    if len(parts) not in (2, 3):
        raise UsageError(f"--frequency {args.frequency!r}: expected FROM:TO, e.g. 5Hz:80Hz")
    lo, hi = (parse_quantity(s, "frequency").value for s in parts[:2])
    if not 0 < lo < hi:
        raise UsageError(f"--frequency {args.frequency!r}: need 0 < FROM < TO")
    if ":" in args.excitation:
        raise UsageError("a frequency response takes one --excitation, not a range")
    force = float(motor.modal_force(excitation(args.excitation, motor)))
    d = frequency_diagram(motor, force, lo, hi)
    scans = []
    if args.census:  # at the COUNT frequencies of FROM:TO:COUNT
        count = int(parts[2]) if len(parts) == 3 else CENSUS_FREQUENCIES
        if not 1 <= count <= 1000:
            raise UsageError(f"--frequency {args.frequency!r}: COUNT must be 1 to 1000")
        scans = pc.scan(args, d, [float(f) for f in np.linspace(lo, hi, count)])
    if args.plot:
        _plot(args.plot, d, motor, f"{force * 1e3:.3g} mN, {_specimen(motor)}")
    if args.json:
        out = d.as_dict()
        out["resonance_peaks"] = [{"branch": i, "frequency_hz": f,
                                   "velocity_amplitude_mm_s": v * 1e3}
                                  for i, f, v in d.resonance_peaks()]
        if args.census:
            out["census"] = [pc.census_dict(c) for c in scans]
        print(json.dumps(out, indent=1))
        return pc.status(scans)
    print(f"# frequency response {lo:g}-{hi:g} Hz at {force * 1e3:.4g} mN, {_specimen(motor)}: "
          "exact periodic orbits of eq 4.10 by continuation")
    print(f"{'branch':>6} {'family':>11} {'from Hz':>8} {'to Hz':>8} {'v max mm/s':>11} "
          f"{'stable share':>12}")
    for i, b in enumerate(d.branches):
        print(f"{i:6d} {b.family:>11} {b.frequency_hz.min():8.2f} {b.frequency_hz.max():8.2f} "
              f"{b.velocity_amplitude.max() * 1e3:11.2f} {b.stable.mean():12.0%}")
    for i, f, v in d.resonance_peaks():
        print(f"# resonance peak on branch {i}: {v * 1e3:.2f} mm/s at {f:.3f} Hz")
    _print_bifurcations(d, "frequency")
    if args.census:
        pc.print_scan(scans, d, "f Hz", 1.0)
    if args.plot:
        print(f"# plot written to {args.plot}")
    return pc.status(scans)


def _plot(path, d, motor, title: str) -> None:
    from analysis.diagram_plot import diagram_figure
    from analysis.plots import save

    save(diagram_figure(d, title=title + ": exact (continuation), one-term faint"), path)


# ---- the one-term harmonic balance alone ------------------------------------------------------

def _one_term(args, motor, freq, forces) -> int:
    from analysis.prediction import predict_curve, predict_levels

    preds = predict_levels(motor, freq, forces, exact=False)
    if args.plot:
        from analysis.plots import response_figure, save

        branches = predict_curve(motor, freq, float(forces.max()), exact=False)
        title = f"{freq:g} Hz, {_specimen(motor)}: one-term harmonic balance"
        save(response_figure(branches, title=title), args.plot)
    if args.json:
        print(json.dumps([p.as_dict() for p in preds], indent=1))
        return 0
    print(f"# {freq:g} Hz, {_specimen(motor)}: one-term harmonic balance only (stability from "
          "its slow flow, unchecked); velocity = fundamental-harmonic amplitude")
    print(f"{'F_m mN':>8} {'v mm/s':>9} {'offset mm':>10} {'type':>10} {'stable':>7}")
    for p in preds:
        kind = "symmetric" if p.symmetric else "asymmetric"
        print(f"{p.excitation * 1e3:8.3f} {p.velocity_amplitude * 1e3:9.2f} "
              f"{p.offset * 1e3:10.3f} {kind:>10} {'yes' if p.stable else 'no':>7}")
    if args.plot:
        print(f"# plot written to {args.plot}")
    return 0
