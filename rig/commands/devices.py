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
    visa, vnote = visa_resources(args.visa_backend)
    print("VISA resources:")
    for r in visa:
        print(f"  {r}")
    if vnote:
        print(f"  none: {vnote}")
    print("simulated rig: always available (--backend sim)")
    return 0
