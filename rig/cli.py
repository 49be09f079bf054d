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
    from sim.motor import MotorParams

    m = MotorParams()
    if args.kappa is not None:
        if not args.kappa > 0:
            raise CliError(f"--kappa must be > 0, got {args.kappa}")
        m = m.with_kappa(args.kappa)
    elif args.spring is not None:
        k = parse_quantity(args.spring, "stiffness").value
        if not k > 0:
            raise CliError(f"--spring must be > 0, got {args.spring}")
        m = m.with_spring(k)
    if args.compression is not None:
        d = parse_quantity(args.compression, "length").value
        if d < 0:
            raise CliError(f"--compression must be >= 0, got {args.compression}")
        m = m.with_compression(d)
    else:
        ratio = 0.0 if args.preload_ratio is None else args.preload_ratio
        if ratio < 0:
            raise CliError(f"--preload-ratio must be >= 0, got {ratio}")
        m = m.with_preload_ratio(ratio)
    return m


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
        "base_acceleration_g": res.measured_acceleration / 9.80665,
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
          f"({res.measured_acceleration / 9.80665:.3f} g measured, open loop)")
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


def build_parser() -> argparse.ArgumentParser:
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
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (CliError, QuantityError) as exc:
        print(f"rig {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"rig {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
