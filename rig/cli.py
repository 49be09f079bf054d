"""The ``rig`` command line.

Each sub-command is a function ``cmd_NAME(args) -> int``; errors the user can fix are raised
as :class:`CliError` (or a project error) and printed as one line, never as a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from dataclasses import replace
from datetime import UTC

from drivers.base import STANDARD_GRAVITY
from rig.units import QuantityError, parse_quantity


class CliError(Exception):
    """A mistake on the command line: printed as one line, exit status 2."""


def _specimen_args(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--kappa", type=float, help="axial stiffness ratio k_d L_b / (E_b A_b)")
    g.add_argument("--spring", help="axial spring stiffness k_d, e.g. 42.1kN/m")
    c = p.add_mutually_exclusive_group()
    c.add_argument("--preload-ratio", type=float, help="k_d Delta / P_cr (default 0)")
    c.add_argument("--compression", help="micrometer compression Delta, e.g. 0.26mm")


def _motor_from_args(args):
    from sim.motor import specimen_motor

    if args.kappa is not None and not args.kappa > 0:
        raise CliError(f"--kappa must be > 0, got {args.kappa}")
    if args.preload_ratio is not None and args.preload_ratio < 0:
        raise CliError(f"--preload-ratio must be >= 0, got {args.preload_ratio}")
    spring = compression = None
    if args.spring is not None:
        spring = parse_quantity(args.spring, "stiffness").value
        if not spring > 0:
            raise CliError(f"--spring must be > 0, got {args.spring}")
    if args.compression is not None:
        compression = parse_quantity(args.compression, "length").value
        if compression < 0:
            raise CliError(f"--compression must be >= 0, got {args.compression}")
    return specimen_motor(spring_stiffness=spring, kappa=args.kappa,
                          preload_ratio=args.preload_ratio, compression=compression)


def _excitation(text: str, motor) -> float:
    """Base acceleration amplitude (m/s^2) from a modal force (mN) or an acceleration (g)."""
    q = parse_quantity(text, "force", "acceleration")
    if q.value < 0:
        raise CliError(f"excitation must be >= 0, got {text}")
    return q.value if q.dimension == "acceleration" else motor.base_acceleration(q.value)


def _initial(text: str | None) -> tuple[float | None, float]:
    if text is None:
        return None, 0.0
    parts = [s.strip() for s in text.split(",")]
    if len(parts) != 2:
        raise CliError(f"--initial takes DISPLACEMENT,VELOCITY, e.g. 2mm,0mm/s; got {text!r}")
    return (
        parse_quantity(parts[0], "length").value,
        parse_quantity(parts[1], "velocity").value,
    )


def cmd_simulate(args) -> int:
    from rig.simulate import run_open_loop
    from sim.config import SimConfig
    from sim.shaker import ShakerParams

    motor = _motor_from_args(args)
    freq = parse_quantity(args.frequency, "frequency").value
    accel = _excitation(args.excitation, motor)
    duration = parse_quantity(args.duration, "time").value
    x0, v0 = _initial(args.initial)
    cfg = SimConfig(
        motor=motor,
        initial_displacement=x0,
        initial_velocity=v0,
        initial_well=args.well,
        seed=args.seed,
        shaker=ShakerParams(ideal=args.ideal_shaker),
    )
    if args.frame:
        cfg = replace(cfg, vibrometer=replace(cfg.vibrometer, frame=args.frame))
    try:
        res = run_open_loop(cfg, freq, accel, duration_s=duration)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    r = res.response
    report = {
        "frequency_hz": freq,
        "excitation_mN": res.modal_force * 1e3,
        "base_acceleration_g": res.measured_acceleration / STANDARD_GRAVITY,
        "kappa": motor.kappa,
        "preload_ratio": motor.preload_ratio,
        "motor": motor.stability_class,
        "sample_rate_hz": res.sample_rate_hz,
        "analysed_s": res.analysed_s,
        **r.as_report(),
    }
    if not r.periodic:
        report["velocity_amplitude_mm_s"] = None
        report["velocity_half_pp_mm_s"] = None
        report["note"] = "the response is not periodic at the drive frequency; no amplitude"
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print(f"motor       kappa {motor.kappa:.4g}, preload ratio {motor.preload_ratio:.3g} "
          f"({motor.stability_class}); f_0 = {motor.natural_frequency_hz:.1f} Hz")
    print(f"excitation  {freq:g} Hz, {res.modal_force * 1e3:.2f} mN "
          f"({res.measured_acceleration / STANDARD_GRAVITY:.3f} g measured, open loop)")
    print(f"rig         {res.sample_rate_hz:.2f} S/s, last {res.analysed_s:.2f} s of "
          f"{res.duration_s:.1f} s analysed, beam relative to its supports")
    if r.periodic:
        print(f"velocity    {r.velocity_amplitude * 1e3:.2f} mm/s fundamental-harmonic amplitude"
              f"; {r.velocity_half_pp * 1e3:.2f} mm/s half peak-to-peak")
    else:
        print("velocity    NOT PERIODIC at the drive frequency (cross-well or still settling): "
              "no amplitude; try --initial or a longer --duration")
    kind = "symmetric" if r.symmetric else "asymmetric"
    print(f"offset      {r.offset * 1e3:+.3f} mm ({kind}); third harmonic "
          f"{100 * r.third_harmonic_ratio:.1f}% of the fundamental")
    return 0


def cmd_predict(args) -> int:
    import numpy as np

    from analysis.prediction import predict_curve, predict_levels
    from rig.units import parse_range

    motor = _motor_from_args(args)
    if args.eta_a is not None:
        motor = replace(motor, eta_a=args.eta_a)
    freq = parse_quantity(args.frequency, "frequency").value
    if ":" in args.excitation:
        a, b, n = parse_range(args.excitation, "force", "acceleration")
        lo, hi = (q.value if q.dimension == "force" else motor.modal_force(q.value)
                  for q in (a, b))
        forces = np.linspace(lo, hi, n)
    else:
        forces = np.array([motor.modal_force(_excitation(args.excitation, motor))])
    if np.any(forces < 0):
        raise CliError("excitation must be >= 0")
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


def _safe_name(name: str) -> str:
    """A file name from a protocol name: letters, digits, '-', '_' and '.' only, no path."""
    import re

    clean = re.sub(r"[^A-Za-z0-9._-]+", "-", name).strip(".-") or "run"
    return clean[:80]


def _log_path(out: str | None, protocol_name: str):
    from datetime import datetime
    from pathlib import Path

    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    fname = f"{_safe_name(protocol_name)}-{stamp}.mcap"
    if out is None:
        folder = Path("runs")
        folder.mkdir(parents=True, exist_ok=True)
        return folder / fname
    p = Path(out)
    if p.suffix == ".mcap":
        p.parent.mkdir(parents=True, exist_ok=True)
        if p.exists():
            raise CliError(f"{p} exists: a run log is never overwritten")
        return p
    p.mkdir(parents=True, exist_ok=True)
    return p / fname


def _load(args):
    from rig.protocol import load_protocol

    return load_protocol(args.protocol, rig_path=args.rig)


def cmd_check(args) -> int:
    from rig.plan import plan

    proto = _load(args)
    pl = plan(proto)
    motor = proto.motor()
    print(f"protocol  {proto.name}  ({proto.doc.path})")
    print(f"rig       {proto.rig.name}  ({proto.rig_doc.path})")
    print(f"specimen  k_d {motor.spring_stiffness / 1e3:.4g} kN/m (kappa {motor.kappa:.4g}), "
          f"compression {motor.compression * 1e3:.4g} mm (preload ratio "
          f"{motor.preload_ratio:.3g}, {motor.stability_class})")
    lim = proto.head.limits
    print(f"limits    {lim.base_acceleration / STANDARD_GRAVITY:g} g, {lim.drive:g} V, "
          f"{lim.response_velocity * 1e3:g} mm/s")
    print()
    print(f"{'#':>2}  {'step':<13}{'duration':>10}  {'peak accel':>10}  {'drive':>7}  "
          f"{'expected response':>19}  what")
    for s in pl.steps:
        lo, hi = s.expected_response
        resp = f"{lo * 1e3:.0f}-{hi * 1e3:.0f} mm/s" if hi > 0 else "-"
        print(f"{s.index + 1:>2}  {s.kind:<13}{s.duration_s:>9.1f}s  "
              f"{s.peak_acceleration / STANDARD_GRAVITY:>9.3f}g  {s.peak_drive:>6.2f}V  "
              f"{resp:>19}  {s.summary}")
        for v in s.violations:
            print(f"    VIOLATION: {v}")
    total = pl.duration_s
    print(f"\ntotal {total:.1f} s ({total / 60:.1f} min) of rig time; response amplitudes are "
          "fundamental-harmonic (stable one-term solutions)")
    if not pl.ok:
        print("check FAILED: the protocol would exceed its limits", file=sys.stderr)
        return 1
    print("check passed")
    return 0


def cmd_run(args) -> int:
    from drivers.base import BackendError, BackendRegistry, BackendSpecError
    from rig.console import LiveDisplay
    from rig.plan import plan
    from rig.recorder import Recorder
    from rig.runner import AutoConfirm, ConsolePrompter, Runner

    proto = _load(args)
    pl = plan(proto)
    if not pl.ok:
        for s in pl.steps:
            for v in s.violations:
                print(f"step {s.index + 1} ({s.kind}): {v}", file=sys.stderr)
        raise CliError("the protocol would exceed its limits (see rig check); nothing was run")
    motor = proto.motor()
    request = proto.rig.backend_request(motor)
    registry = BackendRegistry.from_entry_points()
    try:
        backend = registry.open(args.backend, request)
    except BackendSpecError as exc:
        raise CliError(str(exc)) from None
    except BackendError as exc:
        raise CliError(f"cannot open backend {args.backend!r}: {exc}") from None
    extra = {}
    if not backend.info.simulated and not args.no_vibrometer:
        from rig.hardware import prepare_vibrometer

        try:
            extra["vibrometer"] = prepare_vibrometer(proto.rig)
        except Exception as exc:
            backend.stop()
            raise CliError(f"vibrometer set-up failed, nothing was driven: {exc}") from None
    path = _log_path(args.out, proto.name)
    recorder = Recorder(path)
    prompter = AutoConfirm() if args.yes else ConsolePrompter()
    if not args.yes and not sys.stdin.isatty():
        raise CliError("the protocol has prompts and there is no terminal to answer them: "
                       "use --yes for unattended runs")
    info = backend.info
    print(f"running {proto.name} on {info.description} at {info.sample_rate_hz:.6g} S/s"
          + (f" (asked {info.requested_rate_hz:g} S/s, coerced)" if info.rate_coerced else "")
          + f"; {pl.duration_s:.0f} s of rig time", file=sys.stderr)
    display = LiveDisplay(every_s=max(10.0, pl.duration_s / 10)) if not args.quiet else None
    runner = Runner(pl, backend, recorder, prompter=prompter, progress=display,
                    backend_spec=args.backend, metadata=extra)
    if display is not None:
        with display:
            res = runner.run()
    else:
        res = runner.run()
    print(f"{res.outcome}: {res.reason}", file=sys.stderr)
    print(f"log: {res.log_path}")
    return 0 if res.outcome == "completed" else (130 if res.outcome == "interrupted" else 3)


def cmd_devices(args) -> int:
    from drivers.discovery import daq_devices, visa_resources

    daq, note = daq_devices()
    print("DAQ devices (NI-DAQmx):")
    for d in daq:
        print(f"  {d}")
    if note:
        print(f"  none: {note}")
    visa, vnote = visa_resources(args.visa_backend)
    print("VISA resources:")
    for r in visa:
        print(f"  {r}")
    if vnote:
        print(f"  none: {vnote}")
    print("simulated rig: always available (--backend sim)")
    return 0


def cmd_info(args) -> int:
    from analysis.recording import read

    rec = read(args.log)
    run, end = rec.metadata.get("run", {}), rec.end
    print(f"log       {rec.path}")
    print(f"run       {run.get('protocol', '?')} with {run.get('software', '?')}; backend "
          f"{run.get('backend_spec') or run.get('backend', '?')}")
    print(f"rig       {rec.metadata.get('rig', {}).get('name', '?')}")
    sp = rec.metadata.get("specimen", {})
    if sp:
        print(f"specimen  k_d {float(sp['spring_stiffness_n_per_m']) / 1e3:.4g} kN/m, kappa "
              f"{float(sp['kappa']):.4g}, preload ratio {float(sp['preload_ratio']):.3g}")
    rate = rec.sample_rate_hz
    req = float(run.get("requested_rate_hz", rate))
    print(f"rate      {rate:.6g} S/s actual" + (f" (asked {req:g})" if req != rate else ""))
    chans = ", ".join(f"{n} [{rec.metadata['channels'][n]['unit']}]" for n in rec.channels)
    print(f"channels  {chans}")
    print(f"data      {rec.index.size} samples = {rec.duration_s:.2f} s; {len(rec.events)} "
          f"events, {len(rec.response)} response windows")
    if rec.complete:
        print(f"outcome   {rec.outcome}: {end.get('reason', '')}")
    else:
        print("outcome   CRASHED: the log has no end record (rig recover LOG makes a complete "
              "copy)")
    for p in rec.problems:
        print(f"problem   {p}")
    if args.events:
        for e in rec.events:
            print(f"  {e.get('t', 0):9.3f} s  {e.get('kind', ''):<16} {e.get('message', '')}")
    return 0 if rec.complete else 4


def cmd_analyze(args) -> int:
    from analysis.recording import read
    from rig.analyze import analyze, plot

    rec = read(args.log)
    results = analyze(rec)
    if args.plot:
        for p in plot(rec, results, args.plot):
            print(f"plot: {p}", file=sys.stderr)
    if args.json:
        print(json.dumps({"log": rec.path, "outcome": rec.outcome, "complete": rec.complete,
                          "problems": rec.problems,
                          "steps": [r.as_dict() for r in results]}, indent=1))
        return 0
    print(f"# {rec.path}: {rec.outcome}" + ("" if rec.complete else " (crashed log)"))
    for r in results:
        print(f"\nstep {r.index + 1}: {r.kind}: {r.summary}" + (f"  [{r.note}]" if r.note else ""))
        if r.kind == "level_sweep" and r.windows:
            print("  velocity = fundamental-harmonic amplitude, beam relative to its supports")
            print(f"  {'dir':<5}{'F_m mN':>9}{'v mm/s':>10}{'offset mm':>11}")
            step = max(1, len(r.windows) // 40)
            for w in r.windows[::step]:
                print(f"  {w['direction']:<5}{w['excitation_mN']:9.3f}"
                      f"{w['velocity_amplitude_mm_s']:10.2f}{w['offset_mm']:11.3f}")
            for j in r.jumps:
                print(f"  jump ({j['direction']}) at {j['excitation_mN']:.2f} mN: "
                      f"{j['velocity_before_mm_s']:.1f} -> {j['velocity_after_mm_s']:.1f} mm/s")
            for s in r.aperiodic:
                print(f"  not periodic at the drive frequency ({s['direction']}) from "
                      f"{s['excitation_from_mN']:.2f} to {s['excitation_to_mN']:.2f} mN "
                      f"({s['windows']} windows): amplitudes there are not steady states")
        for item in r.results:
            print("  " + ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                                   for k, v in item.items()))
    return 0


def cmd_recover(args) -> int:
    from pathlib import Path

    from rig.recover import recover

    src = Path(args.log)
    dst = Path(args.out) if args.out else src.with_name(src.stem + "-recovered.mcap")
    if dst.exists():
        raise CliError(f"{dst} exists: choose another --out")
    summary = recover(src, dst)
    state = "was crashed; recovered" if summary["recovered"] else "was complete; copied"
    print(f"{src} {state}: {summary['messages']} messages into {dst}")
    if summary["problem"]:
        print(f"the copy stopped at damage: {summary['problem']}")
    return 0


def cmd_aero(args) -> int:
    from dataclasses import replace as dc_replace

    import numpy as np

    from analysis.aero import Wing, aero_curves
    from sim.motor import MotorParams

    force = parse_quantity(args.excitation, "force").value
    lo, hi, n = (parse_quantity(x, "frequency").value if i < 2 else int(x)
                 for i, x in enumerate(args.frequencies.split(":")))
    freqs = np.linspace(lo, hi, n)
    kappas = np.geomspace(args.kappa_min, args.kappa_max, args.curves)
    base = dc_replace(MotorParams(), eta=args.eta)
    motors = [base.with_kappa(k).with_preload_ratio(args.preload_ratio) for k in kappas]
    labels = [f"kappa {k:.3g}" for k in kappas]
    motors.append(base.with_kappa(float(kappas[0])).with_preload_ratio(0.0))
    labels.append("uncompressed")
    curves = aero_curves(motors, labels, force, freqs, Wing.of_beam(base.length))
    print(f"# eqs 5.1-5.2, F_m {force * 1e3:g} mN, preload ratio {args.preload_ratio:g}, eta "
          f"{args.eta:g}; Phi = peak-to-peak g_hat / L_b = 2 g1 (largest stable one-term "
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


def build_parser() -> argparse.ArgumentParser:
    from analysis.aero import SECTION_5_2_ETA

    p = argparse.ArgumentParser(prog="rig", description="Shaker rig controller")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("simulate", help="open-loop sine on the simulated rig: steady response")
    s.add_argument("--frequency", required=True, help="drive frequency, e.g. 26Hz")
    s.add_argument("--excitation", required=True,
                   help="modal force (30.4mN) or base acceleration amplitude (0.5g)")
    _specimen_args(s)
    s.add_argument("--duration", default="20s", help="simulated time (default 20s)")
    s.add_argument("--initial", help="beam start DISPLACEMENT,VELOCITY, e.g. 2mm,0mm/s")
    s.add_argument("--well", type=int, choices=(1, -1), default=1,
                   help="static well to start in when bistable and --initial is not given")
    s.add_argument("--ideal-shaker", action="store_true",
                   help="the base follows the command exactly (no specimen reaction)")
    s.add_argument("--frame", choices=("lab", "table"), help="vibrometer frame")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--json", action="store_true", help="machine-readable output")
    s.set_defaults(func=cmd_simulate)

    s = sub.add_parser("predict", help="theory: harmonic balance of eq 4.10, Floquet-checked")
    s.add_argument("--frequency", required=True, help="drive frequency, e.g. 16Hz")
    s.add_argument("--excitation", required=True,
                   help="one level (5.82mN, 0.1g) or FROM:TO:COUNT (0mN:40mN:401)")
    _specimen_args(s)
    s.add_argument("--eta-a", type=float, help="aerodynamic factor (default Table 1: 1.0)")
    s.add_argument("--one-term-only", action="store_true",
                   help="skip the exact (shooting/Floquet) check")
    s.add_argument("--json", action="store_true", help="machine-readable output")
    s.add_argument("--plot", help="write the response curve to this image file (PNG, PDF, SVG)")
    s.set_defaults(func=cmd_predict)

    s = sub.add_parser("aero", help="supported mass and aerodynamic power against frequency "
                       "(eqs 5.1-5.2, Fig. 8)")
    s.add_argument("--excitation", default="50mN", help="modal force (default 50mN)")
    s.add_argument("--preload-ratio", type=float, default=0.95)
    s.add_argument("--frequencies", default="5Hz:60Hz:111", help="FROM:TO:COUNT")
    s.add_argument("--kappa-min", type=float, default=0.001)
    s.add_argument("--kappa-max", type=float, default=0.1)
    s.add_argument("--curves", type=int, default=5)
    s.add_argument("--eta", type=float, default=SECTION_5_2_ETA,
                   help=f"motor damping (section 5.2 uses {SECTION_5_2_ETA:g} here)")
    s.add_argument("--plot", help="write the figure to this file")
    s.set_defaults(func=cmd_aero)

    s = sub.add_parser("run", help="run a protocol (simulated rig unless --backend)")
    s.add_argument("protocol", nargs="?", help="protocol file (default: the built-in Fig. 5d "
                   "sweep)")
    s.add_argument("--backend", default="sim", help="backend spec: sim, sim:faults=..., "
                   "nidaq:cDAQ1")
    s.add_argument("--rig", help="rig file (default: the protocol's)")
    s.add_argument("--out", help="log folder or .mcap file (default: runs/)")
    s.add_argument("--yes", action="store_true", help="confirm every prompt (unattended)")
    s.add_argument("--quiet", action="store_true", help="no progress display")
    s.add_argument("--no-vibrometer", action="store_true",
                   help="hardware runs: do not set up the vibrometer over RS-232")
    s.set_defaults(func=cmd_run)

    s = sub.add_parser("devices", help="list DAQ devices and VISA resources")
    s.add_argument("--visa-backend", default="", help="pyvisa backend, e.g. @py")
    s.set_defaults(func=cmd_devices)

    s = sub.add_parser("check", help="validate a protocol and dry-run its plan")
    s.add_argument("protocol", nargs="?")
    s.add_argument("--rig")
    s.set_defaults(func=cmd_check)

    s = sub.add_parser("info", help="what a run log holds, and how the run ended")
    s.add_argument("log")
    s.add_argument("--events", action="store_true", help="list the events")
    s.set_defaults(func=cmd_info)

    s = sub.add_parser("analyze", help="reanalyse a run log: tables, --json, --plot")
    s.add_argument("log")
    s.add_argument("--json", action="store_true")
    s.add_argument("--plot", help="folder for the figures")
    s.set_defaults(func=cmd_analyze)

    s = sub.add_parser("recover", help="turn a crashed log into a complete, indexed one")
    s.add_argument("log")
    s.add_argument("--out")
    s.set_defaults(func=cmd_recover)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except BrokenPipeError:  # output piped into `head` and closed: not an error
        sys.stderr.close()
        return 0
    except (CliError, QuantityError) as exc:
        print(f"rig {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:  # FileError, LogError: the project's errors about inputs
        from analysis.recording import LogError
        from rig.yamlfile import FileError

        if not isinstance(exc, FileError | LogError):
            raise
        print(f"rig {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        from drivers.base import BackendError

        if not isinstance(exc, BackendError):
            raise
        print(f"rig {args.command}: error: {exc}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print(f"rig {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
