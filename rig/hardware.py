"""Setting up the instruments around a hardware run: the vibrometer's ranges are set from the
rig file and read back before any drive, so the scaling the run uses is the one the controller
really has, and the log records it."""

from __future__ import annotations

from drivers.polytec import Ofv3001
from rig.config import RigConfig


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
