"""The backend contract: one streaming interface for every rig, real or simulated.

A backend moves drive samples (volts) out and sensor samples (engineering units, SI) in.
It owns no physics and no control. Time is the integer sample index from the run's start;
seconds are ``index / info.sample_rate_hz`` and nothing else.

Backends are chosen by a spec string in the manner of pyvisa's ``"...@sim"``: ``sim``,
``sim:faults=accel_open@12s``, ``nidaq:cDAQ1``. The registry finds backend classes through the
``rig.backends`` entry-point group, so this package never imports the simulator or a vendor
library at import time.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, Protocol, runtime_checkable

import numpy as np

#: Standard gravity, m/s^2: what "1 g" means on every accelerometer channel and in people's units.
STANDARD_GRAVITY = 9.80665

# --------------------------------------------------------------------------------------------
# Exceptions: one root, builtin bases, codes as attributes.
# --------------------------------------------------------------------------------------------


class BackendError(OSError):
    """Root of every error a backend raises.

    Parameters
    ----------
    message : str
        What went wrong, for a person.
    code : int or None
        The vendor's error code (NI-DAQmx codes are negative integers), kept as an attribute.
    sample_index : int or None
        The sample index at which the error was detected, when known.
    output_running : bool
        The error stopped the inputs only: the output still plays what was queued and takes
        more through :meth:`PlayOut.play_out` (the engine fades the drive by it). False: the
        output was stopped at 0 V with the error, and nothing more can be written.
    """

    def __init__(self, message: str, *, code: int | None = None, sample_index: int | None = None,
                 output_running: bool = False):
        self.code = code
        self.sample_index = sample_index
        self.output_running = output_running
        text = message if code is None else f"{message} (error {code})"
        super().__init__(text)


class DriveUnderflowError(BackendError):
    """The output ran out of queued drive samples: the runner fell behind the hardware."""


class InputOverflowError(BackendError):
    """Input samples were overwritten or lost before they were read."""


class ReadTimeoutError(BackendError):
    """The requested samples did not arrive within the timeout."""


class SensorOverrangeError(BackendError):
    """A sensor or ADC channel is beyond its range (raised only by callers that choose to)."""


class SensorFaultError(BackendError):
    """A sensor is open, shorted or has lost its signal."""


class DeviceError(BackendError):
    """The device reported an error not covered by a more specific class."""


class DeviceNotFoundError(DeviceError):
    """The device, or the vendor driver it needs, is absent."""


class BackendSpecError(ValueError):
    """A backend spec string cannot be understood."""


class DriveRejectedError(ValueError):
    """A drive block was refused before anything of it reached the output (NaN, inf, beyond
    the AO range, wrong shape). The output goes on with what was queued before: a caller can
    still ramp down. Raised by :func:`drivers.drive_check.check_drive`, the one check every
    backend applies."""


# --------------------------------------------------------------------------------------------
# Data carried across the contract.
# --------------------------------------------------------------------------------------------


class Role(StrEnum):
    """What a channel measures. The engine, the controller and the analysis address channels by
    role, never by position, so a backend may deliver them in any order and add others."""

    BASE_ACCELERATION = "base_acceleration"  # accelerometer on the shaker table
    BEAM_VELOCITY = "beam_velocity"  # vibrometer velocity output at the beam centre
    BEAM_DISPLACEMENT = "beam_displacement"  # vibrometer displacement output
    OTHER = "other"  # recorded, not used by the controller


@dataclass(frozen=True)
class ChannelInfo:
    """One analog input channel as delivered in a :class:`Block`.

    Attributes
    ----------
    name : str
        The channel's own name (``"acceleration"``, ``"velocity"``, ``"displacement"`` on this
        rig); for people and the log.
    unit : str
        SI unit of the delivered values (``"m/s^2"``, ``"m/s"``, ``"m"``).
    full_scale : float
        The largest magnitude the channel can deliver before it is flagged overrange, in ``unit``.
    resolution : float
        One ADC code in ``unit`` when every value is a whole number of codes; a recorder then
        stores the codes, losslessly. 0: the backend's values are not whole codes (scaled and
        calibrated by the vendor's driver), and a log stores them as float64.
    role : Role
        What the channel measures.
    ac_coupling_hz : float
        -3 dB corner of the channel's AC coupling (IEPE), Hz; 0 for DC coupling.
    """

    name: str
    unit: str
    full_scale: float
    resolution: float = 0.0
    role: Role = Role.OTHER
    ac_coupling_hz: float = 0.0


@dataclass(frozen=True)
class BackendInfo:
    """What a started backend really does (after rate coercion and range selection).

    Attributes
    ----------
    sample_rate_hz, requested_rate_hz : the rate the hardware runs at, and the one asked for
    channels : the AI channels, in the row order of every :class:`Block`
    ao_range_v : the drive's range, +- V
    ai_latency_samples : AO-to-AI delay: the input sample k answers the drive sample k - latency
    description : for people and the log
    simulated : a simulated rig (no instruments to set up)
    virtual_clock : time advances only when the caller reads (a simulated rig that is not
        paced): a caller may wait for a person without feeding the output
    vibrometer_frame : ``"lab"`` (the vibrometer sees base plus beam motion) or ``"table"``
        (it rides on the table and sees the beam relative to its supports)
    rest_displacement_m : beam-centre displacement at the start, relative to the flat beam,
        where the displacement decoder was reset (0 when unknown, as on hardware)
    settings : free-form details recorded in the log as they are (never read by the engine)
    """

    sample_rate_hz: float
    requested_rate_hz: float
    channels: tuple[ChannelInfo, ...]
    ao_range_v: float
    ai_latency_samples: int = 0
    description: str = ""
    simulated: bool = False
    virtual_clock: bool = False
    vibrometer_frame: str = "lab"
    rest_displacement_m: float = 0.0
    settings: Mapping[str, Any] = field(default_factory=dict)

    @property
    def rate_coerced(self) -> bool:
        return abs(self.sample_rate_hz - self.requested_rate_hz) > 1e-9 * self.requested_rate_hz

    def row(self, role: Role | str) -> int:
        """The row of the channel with this role in every :class:`Block`."""
        for i, c in enumerate(self.channels):
            if c.role == role:
                return i
        raise BackendSpecError(f"the backend has no {Role(role).value} channel; it has: "
                               + ", ".join(f"{c.name} ({c.role})" for c in self.channels))

    def channel(self, role: Role | str) -> ChannelInfo:
        return self.channels[self.row(role)]


# Channel flags, one bit each, per channel per block.
FLAG_OVERRANGE = 1
FLAG_FAULT = 2


@dataclass(frozen=True)
class Block:
    """Consecutive input samples of every AI channel.

    Attributes
    ----------
    index : int
        Sample index of the first column, counted from the run's start.
    data : ndarray, shape (channels, n), float64
        Engineering units (SI), rows in the order of ``BackendInfo.channels`` (find a row
        with ``BackendInfo.row(role)``).
    flags : ndarray, shape (channels,), uint8
        OR of ``FLAG_OVERRANGE`` / ``FLAG_FAULT`` seen anywhere in the block, per channel.
    """

    index: int
    data: np.ndarray
    flags: np.ndarray

    @property
    def n(self) -> int:
        return self.data.shape[1]

    def overrange(self, channel: int) -> bool:
        return bool(self.flags[channel] & FLAG_OVERRANGE)

    def fault(self, channel: int) -> bool:
        return bool(self.flags[channel] & FLAG_FAULT)


@dataclass(frozen=True)
class ChannelRequest:
    """One input channel a run wants, in SI. Backends map it onto their hardware."""

    name: str
    kind: str  # "iepe_accelerometer" | "voltage"
    physical: str = ""  # e.g. "cDAQ1Mod1/ai0"; ignored by the simulator
    sensitivity: float = 1.0  # volts per SI unit (V per m/s^2, V per m/s, V per m)
    full_scale: float = 10.0  # SI units
    excitation_current_a: float = 0.0
    ac_coupling_hz: float = 0.0  # 0: DC coupled
    role: Role = Role.OTHER
    unit: str = ""  # SI unit of the scaled values


@dataclass(frozen=True)
class BackendRequest:
    """What the run asks of any backend. Backend-specific parameters travel in ``extras``.

    ``ai_latency_samples`` is the rig file's calibrated AO-to-AI delay (a real backend cannot
    measure it by itself); ``vibrometer_frame`` says where the vibrometer head stands.
    """

    sample_rate_hz: float = 4096.0
    block_size: int = 256
    channels: tuple[ChannelRequest, ...] = ()
    ao_physical: str = ""
    ao_range_v: float = 10.0
    ai_range_v: float = 10.0
    ai_latency_samples: int = 0
    vibrometer_frame: str = "lab"
    extras: Mapping[str, Any] = field(default_factory=dict)


@runtime_checkable
class Backend(Protocol):
    """The streaming contract every rig implements."""

    info: BackendInfo

    def start(self, first_block: np.ndarray) -> None:
        """Queue the first drive block (volts), then start output and input together."""

    def write(self, drive: np.ndarray) -> None:
        """Queue the next drive block (volts). The output never regenerates old samples."""

    def read(self, n: int, timeout: float = 10.0) -> Block:
        """Return the next ``n`` samples of every input channel."""

    def stop(self) -> None:
        """Bring the output to 0 V and stop the tasks. Idempotent; safe after any error."""

    @property
    def drive_queued(self) -> int:
        """Drive samples written but not yet output."""


# Optional parts of the contract: a backend has them as methods, or not at all.


@runtime_checkable
class EmergencyZero(Protocol):
    """A backend class whose output outlives its process (an NI analog output holds its last
    sample): ``emergency_zero`` puts 0 V on it from another process, without the backend
    object (the supervisor, after the worker died). Never raises; whether 0 V was written."""

    @classmethod
    def emergency_zero(cls, spec: BackendSpec, request: BackendRequest) -> bool: ...


@runtime_checkable
class PlayOut(Protocol):
    """A backend whose output can outlive an input error (its own clock, a separate task):
    after an error raised with ``output_running`` true, ``play_out`` queues these drive blocks
    after those written and returns once all of them have been output; nothing is read. The
    engine fades the drive to 0 V through it, then calls ``stop()``. It raises a
    :class:`BackendError` if the output fails too (the output is then stopped at 0 V)."""

    def play_out(self, blocks: Sequence[np.ndarray]) -> None: ...


@runtime_checkable
class MonitorAttachable(Protocol):
    """A backend that takes a signal monitor during a run (the vibrometer's signal level,
    polled over RS-232: ``monitor.lost`` turns its velocity and displacement channels'
    blocks into sensor faults)."""

    def attach_monitor(self, monitor) -> None: ...


# --------------------------------------------------------------------------------------------
# Spec strings and the registry.
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class BackendSpec:
    """A parsed spec string: ``prefix[:target][,key=value...]``.

    ``nidaq:cDAQ1`` has target ``cDAQ1``; ``sim:faults=accel_open@12s,seed=3`` has options
    ``faults`` and ``seed``. A first field with ``=`` is an option, otherwise it is the target.
    """

    prefix: str
    target: str = ""
    options: Mapping[str, str] = field(default_factory=dict)

    @classmethod
    def parse(cls, text: str) -> BackendSpec:
        text = text.strip()
        if not text:
            raise BackendSpecError("empty backend spec; expected e.g. 'sim' or 'nidaq:Dev1'")
        prefix, _, rest = text.partition(":")
        prefix = prefix.strip().lower()
        if not prefix.isidentifier():
            raise BackendSpecError(f"backend spec {text!r}: {prefix!r} is not a backend name")
        target = ""
        options: dict[str, str] = {}
        fields = [f.strip() for f in rest.split(",")] if rest else []
        for i, part in enumerate(fields):
            if not part:
                raise BackendSpecError(f"backend spec {text!r}: empty field")
            key, eq, value = part.partition("=")
            if not eq:
                if i != 0:
                    raise BackendSpecError(
                        f"backend spec {text!r}: field {part!r} must be key=value"
                    )
                target = part
                continue
            key = key.strip()
            if not key.isidentifier():
                raise BackendSpecError(f"backend spec {text!r}: bad option name {key!r}")
            if key in options:
                raise BackendSpecError(f"backend spec {text!r}: option {key!r} given twice")
            options[key] = value.strip()
        return cls(prefix, target, options)


def parse_bool(text: str, *, key: str) -> bool:
    low = text.strip().lower()
    if low in ("1", "true", "yes", "on"):
        return True
    if low in ("0", "false", "no", "off"):
        return False
    raise BackendSpecError(f"option {key}={text!r}: expected true or false")
