"""``rig devices --check RIGFILE``: what is there, what the rig file asks for, and what does
not match, before any drive.

The DAQ side comes from :func:`drivers.inventory.inventory` (device properties only: no task
is made, nothing is driven). The vibrometer side opens the controller over RS-232, reads its
identity, ranges and signal level, and closes it; it sets nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

from drivers.base import Role
from rig.files.config import VELOCITY_OUTPUT_V, RigConfig

#: The product type the rig file's ``daq.module`` names.
MODULE_TYPES = {"ni9234": "NI 9234"}


@dataclass(frozen=True)
class Finding:
    what: str
    wanted: str  # what the rig file asks for
    found: str  # what is there
    ok: bool


def check_daq(rig: RigConfig, inv) -> list[Finding]:
    d = rig.daq
    acc_channel = rig.channel(Role.BASE_ACCELERATION)
    out = [Finding(f"DAQ device {d.device}", "present",
                   inv.product_type if inv.found else inv.note +
                   (f" (found: {', '.join(inv.others)})" if inv.others else ""), inv.found)]
    if not inv.found:
        return out
    inputs = [(c.name, c.physical) for c in rig.channels]
    for label, physical in inputs:
        m = inv.module_of(physical)
        ok = m is not None and physical in m.ai_channels
        out.append(Finding(f"{label} input {physical}", "an AI channel",
                           f"on {m.name} ({m.product_type})" if ok else "no such AI channel",
                           ok))
        if not ok:
            continue
        if d.module in MODULE_TYPES:
            want = MODULE_TYPES[d.module]
            out.append(Finding(f"{physical} module type", want, m.product_type,
                               m.product_type.replace("-", " ").upper() == want.upper()))
        lo, hi = m.ai_min_rate, m.ai_max_rate
        if hi > 0:
            out.append(Finding(f"{m.name} sample rate", f"{d.sample_rate:g} S/s",
                               f"{lo:g} to {hi:g} S/s", lo <= d.sample_rate <= hi))
        if m.ai_ranges_v:
            best = min((r for r in m.ai_ranges_v if r >= d.ai_range), default=None)
            out.append(Finding(f"{m.name} input range", f"+-{d.ai_range:g} V",
                               ", ".join(f"+-{r:g}" for r in m.ai_ranges_v) + " V",
                               best is not None))
    acc = inv.module_of(acc_channel.physical)
    if acc is not None and acc_channel.physical in acc.ai_channels:
        amps = acc_channel.excitation_current
        out.append(Finding(f"IEPE on {acc.name}", f"accelerometer current excitation, "
                           f"{amps * 1e3:g} mA",
                           ("IEPE, " + ", ".join(f"{a * 1e3:g} mA" for a in acc.iepe_currents_a))
                           if acc.iepe else "no IEPE measurement on this module",
                           acc.iepe and (not acc.iepe_currents_a or any(
                               abs(a - amps) < 1e-6 for a in acc.iepe_currents_a))))
    ao = inv.module_of(d.ao_channel)
    ok = ao is not None and d.ao_channel in ao.ao_channels
    out.append(Finding(f"drive output {d.ao_channel}", "an AO channel",
                       f"on {ao.name} ({ao.product_type})" if ok else "no such AO channel", ok))
    if ok:
        if ao.ao_max_rate > 0:
            out.append(Finding(f"{ao.name} output rate", f"{d.sample_rate:g} S/s",
                               f"up to {ao.ao_max_rate:g} S/s", ao.ao_max_rate >= d.sample_rate))
        if ao.ao_ranges_v:
            out.append(Finding(f"{ao.name} output range", f"+-{d.ao_range:g} V",
                               ", ".join(f"+-{r:g}" for r in ao.ao_ranges_v) + " V",
                               any(r >= d.ao_range for r in ao.ao_ranges_v)))
    for m in inv.modules:
        for p in m.problems:
            out.append(Finding(f"{m.name} property", "readable", p, True))
    return out


def check_vibrometer(rig: RigConfig, *, resource_manager=None) -> list[Finding]:
    from drivers.polytec import Ofv3001

    vib = rig.vibrometer
    try:
        dev = Ofv3001.open(vib.resource, resource_manager=resource_manager,
                           visa_backend=vib.visa_backend, decoder=vib.velocity_decoder)
    except Exception as exc:  # noqa: BLE001 - not reachable: said, not raised
        return [Finding(f"vibrometer at {vib.resource}", "answering",
                        f"{type(exc).__name__}: {exc}", False)]
    try:
        r = dev.ranges()
        level = dev.signal_level()
    except Exception as exc:  # noqa: BLE001
        return [Finding(f"vibrometer at {vib.resource}", "answering",
                        f"{type(exc).__name__}: {exc}", False)]
    finally:
        dev.close()
    want_v, want_d = vib.velocity_range * 1e3, vib.displacement_range * 1e6
    return [
        Finding(f"vibrometer at {vib.resource}", "answering", "answers", True),
        # a range that differs is set (and read back) when a run starts: reported, not a fault
        Finding("velocity range", f"{want_v:g} mm/s/V (+-{VELOCITY_OUTPUT_V * want_v:g} mm/s)",
                f"{r.velocity_mm_s_per_v:g} mm/s/V" + _set_by_run(r.velocity_mm_s_per_v, want_v),
                True),
        Finding("displacement range", f"{want_d:g} um/V", f"{r.displacement_um_per_v:g} um/V"
                + _set_by_run(r.displacement_um_per_v, want_d), True),
        Finding("signal level", f"at least {vib.min_signal_level}", str(level),
                level >= vib.min_signal_level),
    ]


def _set_by_run(now: float, want: float) -> str:
    return "" if abs(now - want) < 1e-9 else " (differs: rig run sets it before any drive)"
