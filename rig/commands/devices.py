"""``rig devices``: the DAQ devices and VISA resources this machine finds, or why none; with
``--check RIGFILE``, what the rig file asks for against what is there
(:mod:`rig.session.devices_check`).
"""

from __future__ import annotations


def main(args) -> int:
    if getattr(args, "check", None):
        from rig.files.config import load_rig

        rig, _ = load_rig(args.check)
        return report(rig, vibrometer=not args.no_vibrometer)
    from drivers.discovery import daq_devices, visa_resources

    daq, note = daq_devices()
    print("DAQ devices (NI-DAQmx):")
    for d in daq:
        print(f"  {d}")
    if note:
        print(f"  none: {note}")
    backend = args.visa_backend
    if backend is None:
        from rig.files.config import load_rig

        backend = load_rig(args.rig)[0].vibrometer.visa_backend
    print(f"VISA implementation: {backend or 'NI-VISA'}")
    visa, vnote = visa_resources(backend)
    print("VISA resources:")
    for r in visa:
        print(f"  {r}")
    if vnote:
        print(f"  none: {vnote}")
    print("simulated rig: always available (--backend sim)")
    return 0


def report(rig, *, vibrometer: bool = True, daqmx=None, resource_manager=None) -> int:
    """Print the findings; 0 when everything matches, 1 otherwise."""
    from drivers.inventory import inventory
    from rig.session.devices_check import check_daq, check_vibrometer

    findings = check_daq(rig, inventory(rig.daq.device, daqmx))
    if vibrometer:
        findings += check_vibrometer(rig, resource_manager=resource_manager)
    print(f"rig file {rig.name} (revision {rig.revision}) against this machine:")
    width = max(len(f.what) for f in findings)
    for f in findings:
        print(f"  {'ok  ' if f.ok else 'FAIL'} {f.what:<{width}}  wanted {f.wanted}; "
              f"found {f.found}")
    bad = [f for f in findings if not f.ok]
    print(f"{len(findings) - len(bad)} of {len(findings)} match" +
          ("" if not bad else f"; {len(bad)} do not: fix them before any drive"))
    return 1 if bad else 0
