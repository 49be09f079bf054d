"""What hardware this machine can see: DAQ devices (NI-DAQmx) and VISA resources."""

from __future__ import annotations

from drivers.base import DeviceNotFoundError
from drivers.daq import load_daqmx


def daq_devices(daqmx=None) -> tuple[list[str], str]:
    """Names and product types of the DAQ devices found, and a note (e.g. driver absent)."""
    try:
        daqmx = daqmx or load_daqmx()
        system = daqmx.system.System.local()
        devices = [f"{d.name} ({d.product_type})" for d in system.devices]
        return devices, "" if devices else "NI-DAQmx is installed but finds no device"
    except DeviceNotFoundError as exc:
        return [], str(exc)
    except Exception as exc:  # noqa: BLE001 - any driver failure is reported, not raised
        if daqmx is not None and isinstance(exc, daqmx.errors.DaqNotFoundError):
            return [], ("NI-DAQmx driver not installed on this machine: no DAQ devices can be "
                        "listed (the simulated rig needs nothing)")
        return [], f"cannot list DAQ devices: {type(exc).__name__}: {exc}"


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
