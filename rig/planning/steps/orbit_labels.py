"""Each steady measurement of a step labelled with the exact orbit it sits on
(:mod:`analysis.orbit_match`), and the step's share of measurements on no predicted orbit.

Level sweeps: every steady window (periodic at the drive frequency, not in a jump's
transient) against the sweep's exact diagram. Dwells and stepped sines: each recorded
frequency's steady response against the exact orbits at its measured level and frequency.
"""

from __future__ import annotations

#: What a step's result carries under this key (``rig analyze --json``).
KEY = "measured_against_predicted"
#: Measured levels within this share of their mean are one level: a stepped sine's
#: frequencies are then labelled from one frequency response at that level.
SAME_LEVEL = 0.005


def label_sweep(res, curve) -> None:
    """Label the steady windows of a level sweep's result (its ``theory`` the diagram)."""
    import numpy as np

    from analysis.orbit_match import label, orbits_at, summary
    from analysis.sweep import transitional

    if res.theory is None or not len(curve):
        return
    steady = curve.periodic & ~transitional(curve)
    labels = []
    for w, ok, f, v, off in zip(res.windows, steady, curve.excitation,
                                curve.velocity_amplitude, curve.offset, strict=True):
        w["steady"] = bool(ok)
        if ok:
            w["orbit"] = label(orbits_at(res.theory, float(f)), float(v), float(off))
            labels.append(w["orbit"])
    res.extra[KEY] = summary(labels, np.asarray(curve.excitation)[steady], 1e3, "mN")
    # a ramp lags past a fold or a loss of stability: name the one an off stretch is beside
    span = float(np.ptp(curve.excitation)) * 1e3
    for o in res.extra[KEY]["off_orbit"]:
        near = [b for b in res.theory.bifurcations if min(
            abs(b.excitation * 1e3 - o["from_mN"]), abs(b.excitation * 1e3 - o["to_mN"]))
            <= 0.02 * span]
        if near:
            b = min(near, key=lambda b: abs(b.excitation * 1e3 - o["from_mN"]))
            o["beside"] = {"kind": b.kind, "excitation_mN": b.excitation * 1e3}
    res.extra[KEY]["steady_windows"] = int(np.count_nonzero(steady))
    res.extra[KEY]["windows"] = len(curve)


def label_steady(res, data) -> None:
    """Label each periodic steady item of a dwell's or a stepped sine's result (none when the
    log does not say what the specimen is)."""
    import numpy as np

    from analysis.exact import excitation_diagram
    from analysis.orbit_match import label, orbits_at, summary

    try:
        motor = data.motor()
    except ValueError:  # no rig file or specimen in the log: nothing to predict from
        return
    if motor is None:
        return
    from analysis.census_report import census_at

    labels, values = [], []
    items = res.results
    levels = np.array([item["excitation_mN"] * 1e-3 for item in items])
    shared = None
    if len(items) > 1 and np.ptp(levels) <= SAME_LEVEL * levels.mean():
        # a stepped sine held at one level: one frequency response through its frequencies
        from analysis.exact import frequency_diagram

        freqs = [item["frequency_hz"] for item in items]
        shared = frequency_diagram(motor, float(levels.mean()), 0.98 * min(freqs),
                                   1.02 * max(freqs))
    for item in items:
        f, force = item["frequency_hz"], item["excitation_mN"] * 1e-3
        d = shared or excitation_diagram(motor, f, max(force * 1.05, 1e-4), asked=[force])
        at = f if shared else force
        if len(items) == 1:
            res.theory = d  # a dwell's figure draws its exact orbits
        if not item.get("periodic", False):
            # not periodic: is a motion of a higher period, or not periodic, predicted here?
            others = census_at(d, at).others
            item["orbit"] = {"on_orbit": bool(others), "orbit": None, "distance": None,
                             "attractors": [{"period": r.period, "share": r.share}
                                            for r in others],
                             "note": "not periodic at the drive frequency"}
            labels.append(item["orbit"])
            values.append(f)
            continue
        item["orbit"] = label(orbits_at(d, at), item["velocity_amplitude_mm_s"] * 1e-3,
                              item["offset_mm"] * 1e-3)
        labels.append(item["orbit"])
        values.append(f)
    if labels:
        res.extra[KEY] = summary(labels, np.array(values), 1.0, "hz")
        res.extra[KEY]["not_periodic"] = sum("attractors" in lab for lab in labels)


def text(lab: dict) -> str:
    """One line of ``rig analyze``'s text for a label."""
    if lab["orbit"] is None and "attractors" in lab:
        if not lab["attractors"]:
            return (f"{lab['note']}, and ON NO PREDICTED ATTRACTOR: the integrations at this "
                    "level reach only orbits of period 1 or 2")
        kinds = ", ".join(("not periodic" if a["period"] is None else f"period {a['period']}")
                          + f" ({a['share']:.0%} of the starts)" for a in lab["attractors"])
        return f"{lab['note']}, as predicted: the integrations at this level reach {kinds}"
    if lab["orbit"] is None:
        out = f"on no predicted orbit: {lab['note']}"
        if "unstable_orbit" in lab:
            out += "; on the unstable one: " + text(lab["unstable_orbit"])
        return out
    o = lab["orbit"]
    kind = o["family"] if o["period"] == 1 else f"{o['family']} (period {o['period']})"
    where = "" if o["symmetric"] else f" at {o['offset_mm']:+.2f} mm"
    head = "on the exact" if lab["on_orbit"] else "on NO predicted orbit; nearest: the"
    dv = lab["velocity_difference"]
    return (f"{head} {o['velocity_amplitude_mm_s']:.1f} mm/s {kind} orbit{where} (branch "
            f"{o['branch']}): distance {lab['distance']:.2f} (v {dv:+.1%}, offset "
            f"{lab['offset_difference_mm']:+.3f} mm)")


def summary_text(s: dict, unit: str) -> list[str]:
    """The step's lines of ``rig analyze``'s text."""
    if not s["labelled"]:
        return ["  measured against predicted: no steady measurement to label"]
    largest = s["largest_distance_on"]
    what = ("a predicted stable orbit, or not periodic where the integrations predict motion "
            "that is not" if s.get("not_periodic") else "a predicted stable orbit")
    out = [f"  measured against predicted: {s['on_predicted_orbit']} of {s['labelled']} "
           f"measurements ({s['share_on']:.1%}) on {what}"
           + (f", largest distance {largest:.2f} (1 = the tolerance: "
              f"{s['tolerance']['velocity']:.0%} in v, {s['tolerance']['offset_mm']:.2f} mm "
              "in offset)" if largest is not None else "")]
    key = "mN" if unit == "mN" else "hz"
    for o in s["off_orbit"]:
        why = (f"; {o['on_unstable_orbit']} of them on an unstable orbit" if
               o["on_unstable_orbit"] else "")
        if "beside" in o:
            why += (f"; beside the {o['beside']['kind']} at {o['beside']['excitation_mN']:.2f} "
                    "mN: a ramp lags past it")
        out.append(f"  ON NO PREDICTED STABLE ORBIT: {o['count']} ({o['share']:.1%}) from "
                   f"{o[f'from_{key}']:.3f} to {o[f'to_{key}']:.3f} {unit}{why}")
    return out
