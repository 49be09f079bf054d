"""Protocol files: what an experiment does, in people's units.

A protocol names its rig file, the specimen setting (spring and compression), its limits (within
the rig's), the control settings, and a list of steps, each a one-key mapping::

    - prompt: Set the micrometer to 0.26 mm, then confirm.
    - loop_check: {frequency: 16 Hz, level: 0.02 g, duration: 2 s}
    - level_sweep: {frequency: 16 Hz, excitation: {from: 0 mN, to: 40 mN},
                    modulation: triangle, modulation_frequency: 0.003 Hz, cycles: 1}
    - dwell: {frequency: 26 Hz, excitation: 30.4 mN, settle: 5 s, record: 10 s}
    - stepped_sine: {frequencies: [16 Hz, 20 Hz, 26 Hz], excitation: 10 mN, settle: 3 s,
                     record: 5 s}
    - ring_down: {frequency: 48 Hz, excitation: 10 mN, settle: 3 s, record: 5 s}
    - swept_sine: {from: 5 Hz, to: 80 Hz, rate: 1 oct/min, direction: both,
                   excitation: 0.02 g}

``control: {response_limit: {velocity: 50 mm/s}}`` holds the response below a limit by
lowering the target (notching) instead of aborting (:mod:`rig.control.limiting`).

Excitation levels are modal forces (``mN``) or base acceleration amplitudes (``g``, ``m/s^2``).
Every error names the file, the line and the key. The step types are those of a
:class:`rig.planning.steps.StepRegistry` (each owns its schema); see :mod:`rig.planning.steps` to
add one.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, model_validator

from drivers.base import STANDARD_GRAVITY
from rig.control.limiting import ResponseLimitSettings
from rig.files.channels import ROLE_UNITS
from rig.files.config import RigConfig, check_spec, load_rig
from rig.files.current import resolve
from rig.files.schema import Count, Level, Model, Name, Q, validate
from rig.files.yamlfile import Document, FileError, key_path, load
from rig.planning.steps import StepRegistry, StepType

BUILTIN_PROTOCOL = "fig5d-16hz-sweep.yaml"


class Specimen(Model):
    spring_stiffness: Q("stiffness", unit="kN/m", gt=0) | None = None
    kappa: Q("dimensionless", gt=0, le=100) | None = None
    preload_ratio: Q("dimensionless", ge=0, le=3) | None = None
    compression: Q("length", unit="mm", ge=0, le=0.01) | None = None

    @model_validator(mode="after")
    def _one_of_each(self):
        if (self.spring_stiffness is None) == (self.kappa is None):
            raise ValueError("give the spring as spring_stiffness or as kappa (exactly one)")
        if (self.preload_ratio is None) == (self.compression is None):
            raise ValueError("give the compression as preload_ratio or as compression "
                             "(exactly one)")
        return self


class Limits(Model):
    base_acceleration: Q("acceleration", unit="g", gt=0)
    drive: Q("voltage", unit="V", gt=0, le=10)
    response_velocity: Q("velocity", unit="mm/s", gt=0)


#: What the loop check may drive at, and below what target the tolerance bands sleep: each
#: a modal force or a base acceleration. Larger values would switch the protections off.
MAX_CHECK_LEVEL = {"force": 20e-3, "acceleration": 0.1 * STANDARD_GRAVITY}
MAX_MIN_TARGET = {"force": 5e-3, "acceleration": 0.05 * STANDARD_GRAVITY}


def _at_most(level: tuple[float, str], limits: dict[str, float], key: str) -> None:
    value, dim = level
    if value > limits[dim]:
        shown = (f"{limits[dim] * 1e3:g} mN" if dim == "force"
                 else f"{limits[dim] / STANDARD_GRAVITY:g} g")
        raise ValueError(f"{key} is out of range: at most {shown}")


class ResponseLimit(Model):
    """Hold the beam's response (its amplitude at the drive frequency, relative to the
    supports) at most at ``velocity`` or ``displacement`` by lowering the target base
    acceleration, the notch moving at most ``rate``; see :mod:`rig.control.limiting`."""

    velocity: Q("velocity", unit="mm/s", gt=0) | None = None
    displacement: Q("length", unit="mm", gt=0, le=0.05) | None = None
    rate: Q("rate", ge=0.5, le=200) = "20 dB/s"

    @model_validator(mode="after")
    def _one(self):
        if (self.velocity is None) == (self.displacement is None):
            raise ValueError("give the limit as velocity or as displacement (exactly one)")
        return self

    def settings(self) -> ResponseLimitSettings:
        if self.velocity is not None:
            return ResponseLimitSettings("velocity", self.velocity, self.rate)
        return ResponseLimitSettings("displacement", self.displacement, self.rate)


class LimitPoint(Model):
    frequency: Q("frequency", unit="Hz", gt=0)
    limit: str  # in the channel's unit: read once the rig file is known


class LimitChannel(Model):
    """A limit channel: the target is notched so that ``channel`` (by name) stays at most at
    ``limit``, or at a ``profile`` of limits against frequency (log-log between its points,
    flat beyond), written in the channel's unit (``0.06 g``, ``30 mm/s``, ``2 N``)."""

    channel: Name
    limit: str | None = None
    profile: list[LimitPoint] | None = Field(None, min_length=2, max_length=64)
    rate: Q("rate", ge=0.5, le=200) = "20 dB/s"

    @model_validator(mode="after")
    def _one(self):
        if (self.limit is None) == (self.profile is None):
            raise ValueError("give the limit as limit or as a profile (exactly one)")
        fs = [p.frequency for p in self.profile or ()]
        if any(b <= a for a, b in zip(fs, fs[1:], strict=False)):
            raise ValueError("the profile's frequencies must rise")
        return self


class Control(Model):
    """Sine-control settings; the bands are +- around the target. Every range keeps the alarm
    and abort bands meaningful: no setting switches the tolerance checks off."""

    alarm_band: Q("decibel", ge=0.1, le=6) = "1 dB"
    abort_band: Q("decibel", ge=0.5, le=12) = "3 dB"
    hold: Q("time", unit="s", ge=0.05, le=5) = "0.5 s"
    rate_limit: Q("rate", ge=0.5, le=200) = "20 dB/s"
    ramp_down: Q("time", unit="s", ge=0.1, le=10) | None = None
    check_level: Level = "0.02 g"
    check_time: Q("time", unit="s", ge=0.25, le=30) = "1 s"
    tracker_cycles: Count = Field(4, ge=1, le=64)
    min_target: Level = "0.5 mN"
    response_limit: ResponseLimit | None = None
    #: the control channels, by name (the base accelerometer unless given), and how their
    #: drive-frequency amplitudes make the one controlled (rig.control.control_channels)
    channels: list[Name] | None = Field(None, min_length=1, max_length=8)
    strategy: Literal["average", "maximum", "minimum"] = "average"
    #: limit channels, any number (rig.control.limiting.Limiters); with response_limit too
    limit_channels: list[LimitChannel] = Field(default_factory=list, max_length=16)

    @model_validator(mode="after")
    def _bands(self):
        if self.abort_band <= self.alarm_band:
            raise ValueError("abort_band must be wider than alarm_band")
        _at_most(self.check_level, MAX_CHECK_LEVEL, "check_level")
        _at_most(self.min_target, MAX_MIN_TARGET, "min_target")
        return self


class ProtocolHead(Model):
    spec: Literal[1]
    name: Name = Field(min_length=1, max_length=120)
    description: str = ""
    rig: str | None = None
    specimen: Specimen
    limits: Limits
    control: Control = Control()
    steps: list[Any] = Field(min_length=1)


class Protocol:
    """A validated protocol with its rig, ready for the planner."""

    def __init__(self, head: ProtocolHead, steps: list[tuple[StepType, Model]], rig: RigConfig,
                 doc: Document, rig_doc: Document, registry: StepRegistry):
        self.head = head
        self.steps = steps
        self.registry = registry
        self.rig = rig
        self.doc = doc
        self.rig_doc = rig_doc
        #: which revision of its rig file it got (rig.files.current); None: the built-in rig
        self.resolved = None

    @property
    def name(self) -> str:
        return self.head.name

    def motor(self):
        s = self.head.specimen
        return self.rig.motor(spring_stiffness=s.spring_stiffness, kappa=s.kappa,
                              preload_ratio=s.preload_ratio, compression=s.compression)

    def acceleration(self, level: tuple[float, str]) -> float:
        """Base acceleration amplitude (m/s^2) of an excitation level."""
        value, kind = level
        return value if kind == "acceleration" else self.motor().base_acceleration(value)


def builtin_protocol_path() -> Path:
    return Path(str(resources.files("rig") / "defaults" / BUILTIN_PROTOCOL))


def load_protocol(path: str | Path | None = None, *, rig_path: str | Path | None = None,
                  text: str | None = None, steps: StepRegistry | None = None) -> Protocol:
    """Read and validate a protocol and its rig file. Raises :class:`FileError`.

    ``steps``: the step types the protocol may use (default: the built-in ones and those
    installed packages declare).
    """
    registry = steps or StepRegistry.default()
    path = builtin_protocol_path() if path is None else Path(path)
    doc = load(path, text)
    if not isinstance(doc.data, dict):
        raise FileError(doc.path, [(1, "", "a protocol is a mapping of keys (spec, name, ...)")])
    check_spec(doc)
    head = validate(ProtocolHead, doc)
    problems: list[tuple[int | None, str, str]] = []
    parsed: list[tuple[StepType, Model]] = []
    known = ", ".join(registry.names)
    for i, item in enumerate(head.steps):
        loc = ("steps", i)
        if not isinstance(item, dict) or len(item) != 1:
            problems.append((doc.line_of(loc), key_path(loc), "each step is one key: " + known))
            continue
        kind, body = next(iter(item.items()))
        step_type = registry.get(kind) if isinstance(kind, str) else None
        if step_type is None:
            problems.append((doc.line_of((*loc, kind)), key_path((*loc, kind)),
                             f"unknown step; steps are: {known}"))
            continue
        if step_type.body_is_text:
            inner = loc
        elif not isinstance(body, dict):
            problems.append((doc.line_of((*loc, kind)), key_path((*loc, kind)),
                             "expected a mapping of keys"))
            continue
        else:
            inner = (*loc, kind)
        try:
            parsed.append((step_type, step_type.parse(body, doc, inner)))
        except FileError as exc:
            problems.extend(exc.problems)
    notch = head.control.response_limit
    if notch is not None and notch.velocity is not None and \
            notch.velocity >= head.limits.response_velocity:
        problems.append((doc.line_of(("control", "response_limit", "velocity")),
                         "control.response_limit.velocity",
                         f"{notch.velocity * 1e3:g} mm/s is not below the abort limit "
                         f"limits.response_velocity ({head.limits.response_velocity * 1e3:g} "
                         "mm/s): the abort limit must stay above the response limit"))
    if problems:
        raise FileError(doc.path, problems)
    rig_file = _rig_path(doc, head, rig_path)
    resolved = None if rig_file is None else resolve(rig_file)  # the current revision
    rig, rig_doc = load_rig(None if resolved is None else resolved.path)
    _check_limits(doc, head, rig)
    _check_control_channels(doc, head, rig)
    limit_settings(head, rig, doc)  # its errors name the file, line and key
    proto = Protocol(head, parsed, rig, doc, rig_doc, registry)
    proto.resolved = resolved
    return proto


#: Folders searched for rig files after the protocol's own (os.pathsep-separated).
RIG_PATH_ENV = "RIG_PATH"


def rig_candidates(protocol_path: str, rig: str) -> list[Path]:
    """Where a protocol's ``rig:`` is looked for, in order: an absolute path as it is; else
    relative to the protocol file's folder (and, for a linked protocol, its target's); then in
    each folder of ``$RIG_PATH`` (as written, then by its file name); then the package's own
    rig files by file name. So a copied ``protocols/`` folder, or a checkout without symbolic
    links (Git for Windows), still finds the paper's rig."""
    p = Path(rig)
    if p.is_absolute():
        return [p]
    here = Path(protocol_path).parent
    out = [here / p]
    resolved = Path(protocol_path).resolve().parent
    if resolved != here.resolve():
        out.append(resolved / p)
    for folder in filter(None, os.environ.get(RIG_PATH_ENV, "").split(os.pathsep)):
        out += [Path(folder) / p, Path(folder) / p.name]
    out.append(Path(str(resources.files("rig") / "defaults")) / p.name)
    return out


def _rig_path(doc: Document, head: ProtocolHead, override) -> Path | None:
    if override is not None:
        return Path(override)
    if head.rig is None:
        return None
    line = doc.line_of(("rig",))
    tried = rig_candidates(doc.path, head.rig)
    found = next((c for c in tried if c.exists()), None)
    if found is None:
        raise FileError(doc.path, [(line, "rig", f"no rig file {head.rig!r}; looked in "
                                    + ", ".join(str(c) for c in tried))])
    if not found.is_file():
        what = "a folder" if found.is_dir() else "not a regular file (a device or a pipe)"
        raise FileError(doc.path, [(line, "rig", f"{found} is {what}: refused")])
    return found


def _channel_units(rig: RigConfig) -> dict[str, str]:
    """Each of the rig's channels' SI unit, by name."""
    return {c.name: ROLE_UNITS.get(c.role, c.unit) for c in rig.channels}


def _check_control_channels(doc: Document, head: ProtocolHead, rig: RigConfig) -> None:
    names = head.control.channels or []
    units = _channel_units(rig)
    problems = [(doc.line_of(("control", "channels", k)), f"control.channels[{k}]",
                 f"{n!r}: " + (f"the rig file {rig.name} has no such channel (it has "
                               f"{', '.join(units)})" if n not in units else
                               f"a control channel measures acceleration; it measures "
                               f"{units[n] or 'a unit of its own'}"))
                for k, n in enumerate(names) if units.get(n) != "m/s^2"]
    if len(set(names)) != len(names):
        problems.append((doc.line_of(("control", "channels")), "control.channels",
                         "a channel is named twice"))
    if problems:
        raise FileError(doc.path, problems)


#: A channel's unit (SI) and the dimension its limits are read as.
UNIT_DIMENSIONS = {"m/s^2": "acceleration", "m/s": "velocity", "m": "length", "N": "force",
                   "V": "voltage"}


def limit_settings(head: ProtocolHead, rig: RigConfig, doc: Document | None = None):
    """The protocol's limit channels as :class:`ResponseLimitSettings`, their limits read in
    each channel's unit; a FileError naming the key for a channel or limit that cannot be."""
    from rig.files.units import QuantityError, parse_quantity

    units = _channel_units(rig)
    out, problems = [], []

    def where(*keys):
        return (doc.line_of(("control", "limit_channels", *keys)) if doc else 0,
                "control.limit_channels" + "".join(f"[{k}]" if isinstance(k, int) else f".{k}"
                                                  for k in keys))

    for k, lc in enumerate(head.control.limit_channels):
        unit = units.get(lc.channel)
        dim = UNIT_DIMENSIONS.get(unit or "")
        if dim is None:
            problems.append((*where(k, "channel"), f"{lc.channel!r}: " + (
                f"the rig file {rig.name} has no such channel" if unit is None else
                f"its unit {unit!r} has no limit this software reads")))
            continue
        texts = [(("limit",), lc.limit)] if lc.limit is not None else \
            [(("profile", j, "limit"), p.limit) for j, p in enumerate(lc.profile)]
        values = []
        for keys, text in texts:
            try:
                q = parse_quantity(text, dim)
                if not q.value > 0:
                    raise QuantityError(f"{text!r} must be above 0")
                values.append(q.value)
            except ValueError as exc:  # a QuantityError too
                problems.append((*where(k, *keys), f"{exc} (the channel {lc.channel} measures "
                                 f"{dim})"))
        if len(values) != len(texts):
            continue
        profile = () if lc.profile is None else tuple(
            (p.frequency, v) for p, v in zip(lc.profile, values, strict=True))
        out.append(ResponseLimitSettings("channel", values[0], lc.rate, lc.channel, unit,
                                         profile))
    if problems:
        raise FileError(doc.path if doc else Path("protocol"), problems)
    return tuple(out)


def _check_limits(doc: Document, head: ProtocolHead, rig: RigConfig) -> None:
    problems = []
    for key, unit, scale in (("base_acceleration", "g", 1 / STANDARD_GRAVITY), ("drive", "V", 1.0),
                             ("response_velocity", "mm/s", 1e3)):
        mine, hard = getattr(head.limits, key), getattr(rig.limits, key)
        if mine > hard * (1 + 1e-12):
            problems.append((doc.line_of(("limits", key)), f"limits.{key}",
                             f"{mine * scale:g} {unit} is beyond the rig's hard limit of "
                             f"{hard * scale:g} {unit} ({rig.name})"))
    if problems:
        raise FileError(doc.path, problems)
