"""The records the engine emits, in the order a run makes them.

A run is a stream: one :class:`RunStart`, then for every block a :class:`DriveBlock` (what was
queued for the output) and an :class:`InputBlock` (what came back), a :class:`ControlUpdate`
per controller update, :class:`SegmentStart` / :class:`SegmentEnd` around each segment of the
plan, :class:`Event` for everything a person should know (step boundaries, prompts, alarms,
aborts, lost samples, a subscriber's failure), :class:`ResponseWindow` from the live response
analysis, and last one :class:`RunEnd` with the outcome. Subscribers (the log, the console,
the live analysis, a live view) receive them all; see :mod:`rig.run.stream`.

Every record carries ``index``: the sample index it belongs to (input samples for inputs,
responses and events; drive samples for drive blocks and segments), and, but for the run's
start and end, ``step``: the index of the plan's step it belongs to (-1 outside every step),
so a subscriber knows the step of any record without parsing event text. Values are SI.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from drivers.base import BackendInfo, Block
from rig.control.sine import ControlState

if TYPE_CHECKING:
    from rig.planning.plan import Segment
    from rig.run.metadata import RunMetadata


@dataclass(frozen=True)
class RunStart:
    """The run is about to start the backend: everything known beforehand."""

    metadata: RunMetadata
    info: BackendInfo
    index: int = 0


@dataclass(frozen=True)
class DriveBlock:
    """Drive samples (volts) queued for the output from drive sample ``index`` on."""

    index: int
    samples: np.ndarray
    step: int = -1  # the plan's step being run (-1: none yet, or between steps)


@dataclass(frozen=True)
class InputBlock:
    """One block read from the backend (rows in ``BackendInfo.channels`` order)."""

    block: Block
    step: int = -1  # the plan's step being run (-1: none yet, or between steps)

    @property
    def index(self) -> int:
        return self.block.index


@dataclass(frozen=True)
class ControlUpdate:
    """The controller's state after measuring the input block that starts at ``index``."""

    index: int
    step: int
    segment: str
    state: ControlState
    status: str  # ok | alarm | saturated | notched
    notch_db: float = 0.0  # how far the response limit lowered the target, dB
    response: float = float("nan")  # the limited response amplitude, SI (nan: no limit)
    #: a phase-locked drive's measured phase and its target (rad: the beam displacement's
    #: against the modal force; nan: no phase lock), and whether the lock holds
    phase: float = float("nan")
    phase_target: float = float("nan")
    locked: bool | None = None
    #: (alarm, abort) bands (dB) in place of the protocol's: a sine profile's piece
    bands_db: tuple[float, float] | None = None
    #: several control channels: (name, drive-frequency amplitude m/s^2) each, and the one that
    #: controlled ("average" for their mean)
    control_channels: tuple[tuple[str, float], ...] | None = None
    controlled_by: str = ""
    #: an open-loop block (the loop check): its level is the prior's, not controlled
    open_loop: bool = False
    #: several limits: the one lowering the target now ("" while none does)
    limiting: str | None = None


@dataclass(frozen=True)
class SegmentStart:
    """A segment of the plan begins: its drive starts at drive sample ``drive_index``."""

    index: int
    step: int
    step_kind: str
    segment: Segment
    drive_index: int
    samples: int


@dataclass(frozen=True)
class SegmentEnd:
    index: int
    step: int
    segment: Segment


@dataclass(frozen=True)
class ResponseWindow:
    """The beam's response over one window centred on input sample ``index`` (SI units)."""

    index: int
    step: int
    frequency_hz: float
    excitation: float  # modal force, N
    base_acceleration: float  # m/s^2, drive-frequency amplitude
    velocity_amplitude: float  # m/s, fundamental harmonic, beam relative to its supports
    offset: float  # m
    harmonics: tuple[float, ...]  # m/s, harmonics 1..k
    direction: str  # up | down | hold


@dataclass(frozen=True)
class Event:
    """Something a person should know; ``kind`` is a short machine-readable word."""

    index: int
    kind: str
    message: str
    fields: Mapping[str, Any] = field(default_factory=dict)
    step: int = -1  # the plan's step it happened in (-1: before the first, or after the last)


@dataclass(frozen=True)
class RunEnd:
    """The run is over, the output at 0 V (or stopped by the device, as an event says)."""

    index: int
    outcome: str  # completed | aborted | interrupted | error
    reason: str
    samples: int
    duration_s: float
    steps_completed: int
    steps_planned: int
    failures: tuple[str, ...] = ()


Record = (RunStart | DriveBlock | InputBlock | ControlUpdate | SegmentStart | SegmentEnd
          | ResponseWindow | Event | RunEnd)
