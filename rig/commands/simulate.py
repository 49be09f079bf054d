"""``rig simulate``: an open-loop sine on the simulated rig, and its steady response."""

from __future__ import annotations

import json
from dataclasses import replace

from drivers.base import STANDARD_GRAVITY
from rig.commands.common import excitation, initial_state, motor_from_args
from rig.errors import UsageError
from rig.files.units import parse_quantity


def main(args) -> int:
    from rig.offline.simulate import run_open_loop
    from sim.config import SimConfig
    from sim.shaker import ShakerParams

    motor = motor_from_args(args)
    freq = parse_quantity(args.frequency, "frequency").value
    accel = excitation(args.excitation, motor)
    duration = parse_quantity(args.duration, "time").value
    x0, v0 = initial_state(args.initial)
    cfg = SimConfig(motor=motor, initial_displacement=x0, initial_velocity=v0,
                    initial_well=args.well, seed=args.seed,
                    shaker=ShakerParams(ideal=args.ideal_shaker))
    if args.frame:
        cfg = replace(cfg, vibrometer=replace(cfg.vibrometer, frame=args.frame))
    try:
        res = run_open_loop(cfg, freq, accel, duration_s=duration)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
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
