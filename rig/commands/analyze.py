"""``rig analyze``: reanalyse a run log, step by step: tables, ``--json``, ``--plot``."""

from __future__ import annotations

import json
import sys


def main(args) -> int:
    from analysis.recording import ON_DEMAND, read
    from rig.errors import UsageError
    from rig.files.units import QuantityError, parse_quantity
    from rig.offline.analyze import analyze, plot
    from rig.planning.steps import orbit_labels as labels
    from rig.planning.steps import resolution
    from rig.planning.steps import validity as valid

    try:
        bandwidth = parse_quantity(getattr(args, "bandwidth", "1 Hz"), "frequency").value
    except QuantityError as exc:
        raise UsageError(f"--bandwidth: {exc}") from None
    if not 0.05 <= bandwidth <= 20:
        raise UsageError("--bandwidth must be within 0.05 Hz to 20 Hz")
    if args.plot:
        from rig.commands.common import output_folder

        output_folder(args.plot, "--plot")  # known before the log is read
    rec = read(args.log, samples=ON_DEMAND)  # samples by the piece: memory flat in its length
    if rec.summary:
        raise UsageError(f"{args.log} is a summary log (a campaign's choice): no samples were "
                         "written, so there is nothing to analyse; its live response windows "
                         "are in the campaign's table, and rig info shows the run")
    results = analyze(rec, options={"bandwidth_hz": bandwidth})
    if args.plot:
        try:
            written = plot(rec, results, args.plot)
        except OSError as exc:
            raise UsageError(f"--plot {args.plot}: cannot write the figures there "
                             f"({exc.strerror or exc})") from None
        for p in written:
            print(f"plot: {p}", file=sys.stderr)
    if args.json:
        print(json.dumps({"log": rec.path, "outcome": rec.outcome, "complete": rec.complete,
                          "problems": rec.problems,
                          "steps": [r.as_dict() for r in results]}, indent=1))
        return 0
    print(f"# {rec.path}: {rec.outcome}" + ("" if rec.complete else " (crashed log)"))
    for r in results:
        print(f"\nstep {r.index + 1}: {r.kind}: {r.summary}" + (f"  [{r.note}]" if r.note else ""))
        validity = r.extra.get("validity")
        if validity and not validity["valid"]:
            print(f"  {valid.text(validity)}")
        if r.windows:
            print("  velocity = fundamental-harmonic amplitude, beam relative to its supports")
            print(f"  {'dir':<5}{'F_m mN':>9}{'v mm/s':>10}{'offset mm':>11}")
            step = max(1, len(r.windows) // 40)
            for w in r.windows[::step]:
                print(f"  {w['direction']:<5}{w['excitation_mN']:9.3f}"
                      f"{w['velocity_amplitude_mm_s']:10.2f}{w['offset_mm']:11.3f}"
                      + (f"  NOT VALID: {w['invalid']}" if w.get("invalid") else ""))
            for j in r.jumps:
                fold = (f"; exact fold at {j['exact_fold_mN']:.2f} mN, lag {j['lag_mN']:.2f} mN"
                        if "exact_fold_mN" in j else "")
                print(f"  jump ({j['direction']}) at {j['excitation_mN']:.2f} +- "
                      f"{j['excitation_uncertainty_mN']:.2f} mN: "
                      f"{j['velocity_before_mm_s']:.1f} -> {j['velocity_after_mm_s']:.1f} mm/s"
                      + fold)
            for s in r.aperiodic:
                print(f"  not periodic at the drive frequency ({s['direction']}) from "
                      f"{s['excitation_from_mN']:.2f} to {s['excitation_to_mN']:.2f} mN "
                      f"({s['windows']} windows): amplitudes there are not steady states")
        table = r.extra.get("table")
        for item in r.results if not (table and table.get("of_results")) else ():
            print("  " + ("NOT VALID (" + item["invalid"] + "): " if item.get("invalid") else "")
                  + ", ".join(f"{k} {resolution.shown(k, v, item)}" for k, v in item.items()
                              if k not in ("orbit", "invalid", "valid", resolution.KEY)))
            if "orbit" in item:
                print("    " + labels.text(item["orbit"]))
        if labels.KEY in r.extra:
            unit = "mN" if r.windows else "Hz"
            for line in labels.summary_text(r.extra[labels.KEY], unit):
                print(line)
        if table:
            width = table.get("width", 16)
            for line in table.get("notes", ()):
                print(f"  {line}")
            print("  " + "".join(f"{c:>{width}}" for c in table["columns"]))
            for row in table["rows"]:
                print("  " + "".join(f"{v:>{width}}" if isinstance(v, str) else
                                     f"{v:{width}.4g}" for v in row))
            for item in r.results if table.get("of_results") else ():
                if item.get("invalid"):
                    print(f"  NOT VALID ({item['invalid']}): {item.get('point', '')}")
        for m in r.extra.get("modes", ()):
            print(f"  linear mode fitted ({m['direction']}): {m['natural_frequency_hz']:.3f} Hz, "
                  f"eta {m['eta']:.4f} ({m['points']} points, {m['rms_error'] * 100:.1f}% rms)")
        if "mode_mean" in r.extra:
            m = r.extra["mode_mean"]
            print(f"  linear mode, up and down averaged: {m['natural_frequency_hz']:.3f} Hz, "
                  f"eta {m['eta']:.4f}")
    return 0
