"""What a DAQ device really is, read through NI-DAQmx's device properties before any task is
made: its modules, their channels, their IEPE support, ranges and rates. ``rig devices
--check`` compares it with what a rig file asks for (:mod:`rig.session.devices_check`)."""

from __future__ import annotations

from dataclasses import dataclass, field

from drivers.daq import load_daqmx


@dataclass(frozen=True)
class ModuleInfo:
    """One device (a cDAQ chassis' module, or a whole board)."""

    name: str
    product_type: str
    ai_channels: tuple[str, ...] = ()
    ao_channels: tuple[str, ...] = ()
    iepe: bool = False  # accelerometer current-excitation measurements
    iepe_currents_a: tuple[float, ...] = ()
    ai_min_rate: float = 0.0
    ai_max_rate: float = 0.0
    ai_ranges_v: tuple[float, ...] = ()  # the largest +- range of each pair
    ao_max_rate: float = 0.0
    ao_ranges_v: tuple[float, ...] = ()
    problems: tuple[str, ...] = ()  # properties the driver refused to give


@dataclass(frozen=True)
class DeviceInventory:
    name: str
    product_type: str = ""
    found: bool = False
    modules: tuple[ModuleInfo, ...] = ()
    note: str = ""  # why nothing was found
    others: tuple[str, ...] = field(default_factory=tuple)  # the devices that are there

    def module_of(self, physical: str) -> ModuleInfo | None:
        """The module a physical channel (``cDAQ1Mod1/ai0``) belongs to."""
        for m in self.modules:
            if physical in m.ai_channels or physical in m.ao_channels:
                return m
        prefix = physical.split("/")[0]
        return next((m for m in self.modules if m.name == prefix), None)


def _ranges(flat) -> tuple[float, ...]:
    vals = list(flat or ())
    return tuple(max(abs(a), abs(b)) for a, b in zip(vals[::2], vals[1::2], strict=False))


def _module(dev, constants) -> ModuleInfo:
    problems = []

    def get(name, default):
        try:
            return getattr(dev, name)
        except Exception as exc:  # noqa: BLE001 - a module without the property says so
            if not isinstance(exc, AttributeError):
                problems.append(f"{name}: {type(exc).__name__}")
            return default

    meas = get("ai_meas_types", ()) or ()
    iepe_kind = constants.UsageTypeAI.ACCELERATION_ACCELEROMETER_CURRENT_INPUT
    return ModuleInfo(
        name=dev.name, product_type=str(get("product_type", "")),
        ai_channels=tuple(c.name for c in get("ai_physical_chans", ()) or ()),
        ao_channels=tuple(c.name for c in get("ao_physical_chans", ()) or ()),
        iepe=iepe_kind in meas,
        iepe_currents_a=tuple(get("ai_current_int_excit_discrete_vals", ()) or ()),
        ai_min_rate=float(get("ai_min_rate", 0.0) or 0.0),
        ai_max_rate=float(get("ai_max_single_chan_rate", 0.0) or 0.0),
        ai_ranges_v=_ranges(get("ai_voltage_rngs", ())),
        ao_max_rate=float(get("ao_max_rate", 0.0) or 0.0),
        ao_ranges_v=_ranges(get("ao_voltage_rngs", ())),
        problems=tuple(problems))


def inventory(device: str, daqmx=None) -> DeviceInventory:
    """The device ``device`` (a chassis with its modules, or a board) as NI-DAQmx sees it."""
    try:
        daqmx = daqmx or load_daqmx()
        devices = list(daqmx.system.System.local().devices)
    except Exception as exc:  # noqa: BLE001 - no driver, no devices: said, not raised
        return DeviceInventory(device, note=f"NI-DAQmx cannot list devices ({exc})")
    names = tuple(d.name for d in devices)
    top = next((d for d in devices if d.name == device), None)
    if top is None:
        return DeviceInventory(device, note=f"no device {device!r}", others=names)
    modules = list(top.chassis_module_devices) if _is_chassis(top) else [top]
    return DeviceInventory(device, str(top.product_type), True,
                           tuple(_module(m, daqmx.constants) for m in modules), others=names)


def _is_chassis(dev) -> bool:
    try:
        return bool(list(dev.chassis_module_devices))
    except Exception:  # noqa: BLE001 - not a chassis (an X-series board refuses it)
        return False
