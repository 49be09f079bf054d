"""Setting up the instruments around a hardware run: the vibrometer's ranges are set from the
rig file and read back before any drive, so the scaling the run uses is the one the controller
really has, and the log records it."""

from __future__ import annotations

from drivers.polytec import Ofv3001
from drivers.signal_monitor import SignalMonitor
from rig.files.config import RigConfig


def prepare_vibrometer(rig: RigConfig, *, resource_manager=None, sleep=None) -> dict[str, str]:
    """Configure the OFV-3001 S as the rig file says; returns the log's metadata record.

    Raises :class:`~drivers.polytec.SettingNotTaken` when a range does not take.
    """
    vib = rig.vibrometer
    kw = {"decoder": vib.velocity_decoder}
    if sleep is not None:
        kw["sleep"] = sleep
    with Ofv3001.open(vib.resource, resource_manager=resource_manager,
                      visa_backend=vib.visa_backend, **kw) as dev:
        ranges = dev.configure(vib.velocity_range * 1e3, vib.displacement_range * 1e6)
        identity = dev.identify()
    return {
        "resource": vib.resource,
        "visa_backend": vib.visa_backend or "NI-VISA",
        "identity": identity,
        "velocity_range_mm_s_per_v": repr(ranges.velocity_mm_s_per_v),
        "displacement_range_um_per_v": repr(ranges.displacement_um_per_v),
        "velocity_range_number": str(vib.velocity_range_number),
        "displacement_range_number": str(vib.displacement_range_number),
    }


class VibrometerWatch:
    """The vibrometer's signal level polled for the length of a hardware run: the controller's
    serial resource stays open, a :class:`~drivers.signal_monitor.SignalMonitor` asks it,
    and :meth:`close` stops the polls and closes the resource (every path of the run)."""

    def __init__(self, rig: RigConfig, *, resource_manager=None) -> None:
        vib = rig.vibrometer
        self.device = Ofv3001.open(vib.resource, resource_manager=resource_manager,
                                   visa_backend=vib.visa_backend, decoder=vib.velocity_decoder)
        self.monitor = SignalMonitor(self.device.signal_level, min_level=vib.min_signal_level,
                                     interval_s=vib.signal_poll)

    def start(self) -> VibrometerWatch:
        self.monitor.start()
        return self

    def close(self) -> None:
        try:
            self.monitor.stop()
        finally:
            self.device.close()
