"""What a drive program is: the typed description of what a segment drives, and the player
that makes its drive blocks while the engine runs it.

A :class:`DriveProgram` is a frozen dataclass with a ``kind`` (its key in the registry and in
the log) and named fields (SI units). It says

- whether it drives at all (:attr:`~DriveProgram.drives`: a prompt does not) and whether it is
  closed-loop (:attr:`~DriveProgram.closed_loop`);
- what peaks it will reach (:meth:`~DriveProgram.peaks`), from the rig's prior gain: the
  planner checks these against the limits, whatever the waveform;
- how it is played (:meth:`~DriveProgram.player`).

A :class:`Player` makes the drive blocks (:meth:`~Player.block`), measures what comes back
(:meth:`~Player.observe`) and makes its own fade to 0 V (:meth:`~Player.fade`). The engine owns
every fade: at the end of a step, before a program that cannot take over the drive as it is,
and on every exit path (abort, signal, device error, a subscriber's failure) it ramps down
whatever is playing by that player's fade; the safety monitor checks every block whatever made
it. A player never writes to the backend.
"""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from drivers.base import BackendInfo, Block


@dataclass(frozen=True)
class Peaks:
    """What a program is expected to reach: peak drive (V) and peak base acceleration
    (m/s^2), both as samples (not amplitudes of a component)."""

    drive_v: float = 0.0
    acceleration: float = 0.0


@dataclass
class PlayContext:
    """What a player may use while the engine runs it (one per run, made by the engine).

    ``shared`` keeps state that outlives one segment for a family of programs (the sine
    programs keep their controller there: its phase and learnt gain carry from the loop check
    into the control segments); ``event`` records an event, ``publish`` a record.
    """

    info: BackendInfo
    block_size: int
    queue_samples: int  # drive samples queued ahead of the inputs
    settings: Any  # rig.run.settings.EngineSettings
    safety: Any  # rig.control.safety.SafetyMonitor
    event: Callable[..., None]
    publish: Callable[[Any], None]
    shared: dict = dataclasses.field(default_factory=dict)
    #: the operator's requests (rig.run.operator_requests.Requests): its level offset scales
    #: closed-loop targets
    requests: Any = None
    #: the engine's counters, kept up to date by it: the next drive index to write and the
    #: next input index expected
    w: int = 0
    r: int = 0

    @property
    def rate(self) -> float:
        return self.info.sample_rate_hz

    @property
    def latency(self) -> int:
        return self.info.ai_latency_samples


class Player(ABC):
    """A program being played. The engine calls, in order: :meth:`begin` at the segment's first
    drive index, :meth:`block` for each drive block, :meth:`observe` for each input block (also
    after the segment, while a fade or the next prompt runs), :meth:`end` at the segment's end
    and :meth:`after` once its end is published (a verdict may abort there)."""

    #: The program it plays.
    program: DriveProgram
    #: Set (to the reason) when the rest of the step is not to be played (a backbone's stop
    #: criterion was met); the engine reads it after each segment.
    stop_step: str = ""

    def begin(self, at_index: int) -> None:  # noqa: B027 - optional hook
        """The segment starts: its first drive sample will be ``at_index``."""

    @abstractmethod
    def block(self, start: int, n: int, t0: float, t1: float) -> np.ndarray:
        """Drive samples ``start .. start + n`` (V); ``t0``, ``t1``: seconds from the
        segment's start at the block's ends."""

    @abstractmethod
    def fade(self) -> Callable[[int, int, float], np.ndarray]:
        """A fade from the drive as it is now: a function ``(start, n, fraction)`` making the
        next block, its level ``fraction`` (1 -> 0, linear across the calls) of the level at
        the fade's start. Fades are never checked against tolerances (an abort's ramp must not
        abort), only clipped to the drive limit by the safety monitor."""

    @property
    @abstractmethod
    def level(self) -> float:
        """The drive's level now (V, peak or amplitude): 0 when silent; what a fade starts
        from."""

    def observe(self, block: Block, checks: bool, step: int, segment) -> None:  # noqa: B027
        """Measure one input block (``segment`` is the segment in progress, or None between
        segments); raise :class:`rig.run.outcome.RunAbortError` to abort when ``checks``."""

    def done(self) -> bool:
        """Whether the segment may end now, before its duration (a phase lock that has
        settled); the engine asks after each block and logs a ``segment_done`` event."""
        return False

    def continues_into(self, program: DriveProgram) -> bool:
        """Whether ``program`` can take over the drive as it is now, without a fade."""
        return False

    def end(self, at_index: int) -> None:  # noqa: B027 - optional hook
        """The segment's drive ends before ``at_index``."""

    def after(self) -> None:  # noqa: B027 - optional hook
        """After the segment's end was published (a loop check's verdict)."""

    def on_gap(self, at_index: int) -> None:  # noqa: B027 - optional hook
        """Input samples were lost before ``at_index``: measurements across it are void."""


@dataclass(frozen=True)
class DriveProgram(ABC):
    """Base of every drive program: a frozen dataclass with a ``kind``."""

    kind: ClassVar[str]
    #: Whether it drives at all (a prompt holds 0 V).
    drives: ClassVar[bool] = True
    #: Whether it regulates a measured quantity (else it plays what it was told).
    closed_loop: ClassVar[bool] = False

    @abstractmethod
    def peaks(self, prior_gain: Callable[[float], float]) -> Peaks:
        """The peaks it will reach, from |drive-to-acceleration gain| (m/s^2 per V) against
        frequency (the rig file's shaker model)."""

    @abstractmethod
    def player(self, ctx: PlayContext, label: str, previous: Player | None) -> Player:
        """A player of this program; ``previous`` is what played before (it may hand over)."""

    @property
    def frequency_hz(self) -> float:
        """The drive frequency a sine program holds at its start (0: none)."""
        return 0.0

    def fields(self) -> dict[str, Any]:
        """Its named fields, as the log records them (JSON-able)."""
        return _jsonable(dataclasses.asdict(self))

    @classmethod
    def from_fields(cls, fields: dict[str, Any]) -> DriveProgram:
        """The program back from :meth:`fields` (a log's record)."""
        return cls(**fields)

    def describe(self) -> str:
        """One line for people (``rig check``)."""
        return self.kind


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value
