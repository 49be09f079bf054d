"""``rig devices``: the DAQ devices and VISA resources this machine finds, or why none."""

from __future__ import annotations


def main(args) -> int:
    from drivers.discovery import daq_devices, visa_resources

    daq, note = daq_devices()
    print("DAQ devices (NI-DAQmx):")
    for d in daq:
        print(f"  {d}")
    if note:
        print(f"  none: {note}")
    backend = args.visa_backend
    if backend is None:
        from rig.config import load_rig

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
