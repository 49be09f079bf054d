"""``rig check``: validate a protocol and dry-run its plan (durations, peaks against limits)."""

from __future__ import annotations

import sys
from datetime import UTC, datetime

from drivers.base import STANDARD_GRAVITY
from rig.commands.common import load
from rig.files.channels import overdue_warnings


def main(args) -> int:
    from rig.planning.plan import plan

    proto = load(args)
    pl = plan(proto)
    motor = proto.motor()
    print(f"protocol  {proto.name}  ({proto.doc.path})")
    print(f"rig       {proto.rig.name}  ({proto.rig_doc.path})")
    if proto.resolved is not None:
        for line in proto.resolved.lines()[1:]:  # a pinned or a waiting revision
            print(f"          {line}")
    for line in overdue_warnings(proto.rig.channels, datetime.now(UTC).date()):
        print(f"          {line}")
    print(f"specimen  k_d {motor.spring_stiffness / 1e3:.4g} kN/m (kappa {motor.kappa:.4g}), "
          f"compression {motor.compression * 1e3:.4g} mm (preload ratio "
          f"{motor.preload_ratio:.3g}, {motor.stability_class})")
    lim = proto.head.limits
    print(f"limits    {lim.base_acceleration / STANDARD_GRAVITY:g} g, {lim.drive:g} V, "
          f"{lim.response_velocity * 1e3:g} mm/s")
    notch = proto.head.control.response_limit
    if notch is not None:
        s = notch.settings()
        print(f"notching  the target is lowered to hold the response at {s.shown(s.limit)} "
              f"({s.quantity}, at most {s.rate_db_s:g} dB/s), below the abort limit")
    rig = proto.rig
    prior = "measured transfer function" if rig.shaker.response is not None else \
        "shaker model (uncalibrated)"
    print(f"rig file  revision {rig.revision}; the controller's prior: {prior}")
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
          "fundamental-harmonic (stable one-term solutions; every branch for a phase-locked step)")
    if getattr(args, "plot", None):
        _plot_profiles(pl, args.plot)
    if not pl.ok:
        print("check FAILED: the protocol would exceed its limits or cannot run on this rig",
              file=sys.stderr)
        return 1
    print("check passed")
    return 0


def _plot_profiles(pl, folder: str) -> None:
    """``--plot``: one figure per step with a sine profile (:mod:`analysis.profile_figure`)."""
    from pathlib import Path

    from analysis.plots import save
    from analysis.profile_figure import profile_figure
    from rig.commands.common import output_folder
    from rig.session.say import say

    output_folder(folder, "--plot")
    proto = pl.protocol
    prior = proto.rig.shaker_model(proto.motor()).gain_magnitude
    ctl, lim = proto.head.control, proto.head.limits
    for s in pl.steps:
        seg = next((g for g in s.segments if getattr(g.program, "profile", None) is not None),
                   None)
        if seg is None:
            continue
        fs = [f for g in s.segments if getattr(g.program, "sweep", None) is not None
              for f in (g.program.sweep.f_start, g.program.sweep.f_end)]
        fig = profile_figure(seg.program.profile, min(fs), max(fs), prior,
                             alarm_db=ctl.alarm_band, abort_db=ctl.abort_band,
                             accel_limit=lim.base_acceleration, drive_limit=lim.drive,
                             title=f"{proto.name}, step {s.index + 1}: {s.summary}")
        say(f"plot: {save(fig, Path(folder) / f'{proto.name}-step{s.index + 1:02d}-profile.png')}",
            sys.stdout)
