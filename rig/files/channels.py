"""The rig file's input channels: a list, each channel with a role, a unit, a range and a
coupling, from which everything downstream (the backend request, safety, the plotted signals,
the analysis, the simulator) takes them.

A role is one the controller and the analysis know (``base_acceleration``, ``beam_velocity``,
``beam_displacement``) or a new name (an identifier: ``armature_force``, ``fixture_acceleration``);
a channel of a new role is logged, limited, plotted and analysed by its name and unit. The
known roles' units are fixed; a new role names its unit (``m/s^2``, ``m/s``, ``m`` or ``N``),
and its sensitivity is in volts per that unit (``100 mV/g``, ``22.5 mV/N``). The beam's
velocity and displacement are scaled by the vibrometer's decoder ranges (the ``vibrometer``
section), not by a sensitivity of their own.

Rig files written before the list (a mapping ``acceleration:``, ``velocity:``,
``displacement:``) are read as the same three channels, and their errors still name those keys.
"""

from __future__ import annotations

import math
import re
from typing import Any, Literal

from pydantic import ValidationInfo, field_validator, model_validator

from drivers.base import STANDARD_GRAVITY, Role
from rig.files.schema import Model, Q
from rig.files.units import QuantityError, parse_quantity

#: The unit of each known role's values (SI).
ROLE_UNITS = {Role.BASE_ACCELERATION.value: "m/s^2", Role.BEAM_VELOCITY.value: "m/s",
              Role.BEAM_DISPLACEMENT.value: "m"}
#: The units a channel's values may have, each with the dimension of its sensitivity (volts
#: per that unit) and of its noise and limit.
UNITS = {"m/s^2": ("sensitivity_accel", "acceleration"),
         "m/s": ("sensitivity_velocity", "velocity"),
         "m": ("sensitivity_length", "length"),
         "N": ("sensitivity_force", "force")}
#: How people read each unit: (label, scale from SI).
SHOWN = {"m/s^2": ("g", 1 / STANDARD_GRAVITY), "m/s": ("mm/s", 1e3), "m": ("mm", 1e3),
         "N": ("N", 1.0), "V": ("V", 1.0)}
#: The key each known role had in the rig files before the list.
LEGACY_KEYS = {"acceleration": Role.BASE_ACCELERATION.value,
               "velocity": Role.BEAM_VELOCITY.value,
               "displacement": Role.BEAM_DISPLACEMENT.value}
_NAME = re.compile(r"[a-z][a-z0-9_]{0,39}")


def _quantity(value: Any, dimension: str, what: str) -> float:
    if isinstance(value, int | float) and not isinstance(value, bool):
        raise ValueError(f"{value!r} has no unit; write {what} with one")
    try:
        q = parse_quantity(value, dimension)
    except QuantityError as exc:
        raise ValueError(str(exc)) from None
    if not (q.value > 0 and math.isfinite(q.value)):
        raise ValueError(f"{value!r} is out of range: must be above 0")
    return q.value


class ChannelSpec(Model):
    """One analog input. ``sensitivity``: volts per unit (IEPE accelerometers and new roles);
    ``noise``: the simulator's broadband noise, rms in the unit; ``limit``: a hard peak limit
    in the unit, checked by the safety monitor on every block."""

    name: str
    role: str
    physical: str
    kind: Literal["iepe_accelerometer", "voltage"] = "voltage"
    unit: str = ""
    model: str = ""
    sensitivity: Any = None
    excitation_current: Q("current", unit="mA", ge=0, le=0.02) = "0 mA"
    ac_coupling: Q("frequency", unit="Hz", ge=0, le=10) = "0 Hz"
    noise: Any = None
    limit: Any = None
    #: the simulator's model channel reads its model value times this (a fixture
    #: accelerometer that reads more than the base: ``role: fixture_acceleration``)
    simulator_gain: Q("dimensionless", gt=0, le=100) | None = None
    #: the date of its last calibration and the date the next one is due (YYYY-MM-DD); a run
    #: on a sensor past its due date warns, and is refused with ``rig run --strict``
    calibrated: str | None = None
    due: str | None = None

    @field_validator("calibrated", "due", mode="before")
    @classmethod
    def _date(cls, v):
        if v is None:
            return v
        import datetime as dt

        text = v.isoformat() if isinstance(v, dt.date) else v
        try:
            dt.date.fromisoformat(text)
        except (TypeError, ValueError):
            raise ValueError(f"{v!r}: a date, YYYY-MM-DD") from None
        return text

    def overdue(self, today) -> bool:
        """Whether its calibration was due before ``today`` (a datetime.date)."""
        import datetime as dt

        return self.due is not None and dt.date.fromisoformat(self.due) < today

    @field_validator("name", "role")
    @classmethod
    def _identifier(cls, v: str) -> str:
        if not isinstance(v, str) or not _NAME.fullmatch(v):
            raise ValueError(f"{v!r}: lower-case letters, digits and '_', starting with a letter")
        return v

    @field_validator("unit")
    @classmethod
    def _unit(cls, v: str, info: ValidationInfo) -> str:
        role = info.data.get("role")
        fixed = ROLE_UNITS.get(role)
        if fixed is not None:
            if v and v != fixed:
                raise ValueError(f"the {role} role's values are in {fixed}, not {v!r}")
            return fixed
        if v not in UNITS:
            raise ValueError(f"a channel of a new role names its unit: one of "
                             f"{', '.join(UNITS)}")
        return v

    @field_validator("sensitivity", "noise", "limit")
    @classmethod
    def _in_unit(cls, v: Any, info: ValidationInfo) -> float | None:
        unit = info.data.get("unit")
        if v is None or unit not in UNITS:
            return v
        dims = UNITS[unit]
        dim = dims[0] if info.field_name == "sensitivity" else dims[1]
        return _quantity(v, dim, f"the {info.field_name}")

    @model_validator(mode="after")
    def _complete(self):
        beam = self.role in (Role.BEAM_VELOCITY.value, Role.BEAM_DISPLACEMENT.value)
        if self.sensitivity is None and not beam:
            raise ValueError(f"channel {self.name!r} needs its sensitivity (volts per "
                             f"{self.unit})")
        if self.sensitivity is not None and beam:
            raise ValueError(f"channel {self.name!r}: the beam's {self.unit} channels are "
                             "scaled by the vibrometer's ranges; no sensitivity here")
        if self.kind == "iepe_accelerometer" and self.excitation_current <= 0:
            raise ValueError(f"channel {self.name!r}: an IEPE sensor needs its excitation "
                             "current (e.g. 2 mA)")
        return self

    def shown(self, value_si: float) -> str:
        label, scale = SHOWN.get(self.unit, (self.unit, 1.0))
        return f"{value_si * scale:.4g} {label}"


#: The paper's rig: the PCB 352C33 on the table, the vibrometer's two outputs.
DEFAULT_CHANNELS = (
    {"name": "acceleration", "role": "base_acceleration", "physical": "cDAQ1Mod1/ai0",
     "kind": "iepe_accelerometer", "model": "PCB 352C33", "sensitivity": "100 mV/g",
     "excitation_current": "2 mA", "ac_coupling": "0.5 Hz", "noise": "0.00015 g"},
    {"name": "velocity", "role": "beam_velocity", "physical": "cDAQ1Mod1/ai1"},
    {"name": "displacement", "role": "beam_displacement", "physical": "cDAQ1Mod1/ai2"},
)


def from_legacy(value: Any) -> Any:
    """The mapping of the rig files before the list, as the list (else ``value`` as it is)."""
    if not isinstance(value, dict):
        return value
    out = []
    defaults = {d["name"]: d for d in DEFAULT_CHANNELS}
    for key, body in value.items():
        role = LEGACY_KEYS.get(key) if isinstance(key, str) else None
        if role is None or not isinstance(body, dict):
            out.append({"name": key, **(body if isinstance(body, dict) else {})})
            continue
        base = {k: v for k, v in defaults[key].items() if k in ("name", "role", "kind")}
        if key == "acceleration":  # its defaults were those of the PCB 352C33
            base = dict(defaults[key])
        out.append({**base, **body})
    return out


def validate_list(channels: list[ChannelSpec]) -> list[ChannelSpec]:
    names = [c.name for c in channels]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"channel names must differ: {', '.join(dup)} given twice")
    roles = [c.role for c in channels]
    for role in ROLE_UNITS:
        if roles.count(role) != 1:
            raise ValueError(f"the rig needs exactly one channel of role {role} (it has "
                             f"{roles.count(role)})")
    phys = [c.physical for c in channels]
    same = sorted({p for p in phys if phys.count(p) > 1})
    if same:
        raise ValueError(f"two channels on one input: {', '.join(same)}")
    return channels


class ChannelOf(str):
    """A key in a path of rig-file keys (``rig.files.revision.write_revision``): the channel of
    this role, wherever the file has it (its index in the list, or its key in the mapping of
    the files before the list)."""

    def locate(self, node: Any) -> Any:
        if isinstance(node, list):
            for i, item in enumerate(node):
                if isinstance(item, dict) and item.get("role") == self:
                    return i
        elif isinstance(node, dict):
            for key, role in LEGACY_KEYS.items():
                if role == self and key in node:
                    return key
        raise KeyError(f"the rig file has no channel of role {str(self)!r}")


ChannelList = list[ChannelSpec]
__all__ = ["DEFAULT_CHANNELS", "ROLE_UNITS", "SHOWN", "UNITS", "ChannelList", "ChannelOf",
           "ChannelSpec",
           "from_legacy", "validate_list"]


def overdue_warnings(channels, today) -> list[str]:
    """A line for each channel whose calibration is past due on ``today`` (a date)."""
    return [f"WARNING: channel {c.name}'s calibration was due on {c.due}"
            + (f" (last calibrated {c.calibrated})" if c.calibrated else "")
            for c in channels if c.overdue(today)]
