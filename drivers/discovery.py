"""What hardware this machine can see: DAQ devices (NI-DAQmx) and VISA resources."""

from __future__ import annotations

from drivers.daq import list_devices


def daq_devices(daqmx=None) -> tuple[list[str], str]:
    """DAQ device names with product types, and a note when none can be listed."""
    return list_devices(daqmx)


def visa_resources(backend: str = "", resource_manager=None) -> tuple[list[str], str]:
    """VISA resource names, and a note when no VISA implementation is installed."""
    try:
        import pyvisa

        rm = resource_manager or pyvisa.ResourceManager(backend)
        found = list(rm.list_resources())
        return found, "" if found else "a VISA implementation is installed but finds nothing"
    except (ValueError, OSError) as exc:
        return [], (f"no VISA implementation found ({exc}); install NI-VISA, or "
                    "`pip install pyvisa-py pyserial` for serial ports")
    except Exception as exc:  # noqa: BLE001 - any VISA failure is reported, not raised
        return [], f"cannot list VISA resources: {type(exc).__name__}: {exc}"
