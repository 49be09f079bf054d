"""The plan as a log records it: steps, their segments and each segment's drive program (the
``plan`` metadata record and the ``segment`` events); part of the schema of
:mod:`analysis.logformat`."""

from __future__ import annotations

from typing import Any

from pydantic import model_validator

from analysis.log_meta import _Meta


class EnvelopeMeta(_Meta):
    """Target against time within a segment: ``hold`` (a), ``ramp`` (a to b over
    ``duration_s``), ``triangle`` (a -> b -> a at ``frequency_hz``)."""

    shape: str
    a: float
    b: float = 0.0
    duration_s: float = 0.0
    frequency_hz: float = 0.0


class SweepMeta(_Meta):
    """A sweep in frequency across the segment (``analysis.chirp.SweepLaw``): ``law`` "log"
    (``rate`` in octaves per second) or "linear" (Hz/s), from ``f_start`` to ``f_end``."""

    law: str
    f_start: float
    f_end: float
    rate: float


class ProgramMeta(_Meta):
    """A segment's drive program: its ``kind`` (a key of the drive-program registry) and its
    named fields (SI units; a sine program's are ``frequency``, ``envelope`` and, when it
    sweeps, ``sweep``)."""

    kind: str
    fields: dict[str, Any] = {}


class SegmentMeta(_Meta):
    """One segment of the plan: its label, duration, whether it is recorded, and its drive
    program. Logs of the format before (``rig-log-3``) recorded a sine segment's ``kind``,
    ``frequency_hz``, ``envelope`` and ``sweep`` at this level; they are read into a program
    the same way."""

    label: str
    duration_s: float
    record: bool
    program: ProgramMeta

    @model_validator(mode="before")
    @classmethod
    def _from_format_3(cls, data: Any) -> Any:
        if not isinstance(data, dict) or "program" in data or "kind" not in data:
            return data
        old = dict(data)
        kind = old.pop("kind")
        if kind == "prompt":
            fields = {"text": old.pop("text", "")}
        else:
            fields = {"frequency": old.pop("frequency_hz", 0.0),
                      "envelope": old.pop("envelope", {"shape": "hold", "a": 0.0})}
            sweep = old.pop("sweep", None)
            if kind == "control":
                fields["sweep"] = sweep
        old.pop("frequency_hz", None)
        old.pop("envelope", None)
        old.pop("sweep", None)
        return {**old, "program": {"kind": kind, "fields": fields}}

    @property
    def kind(self) -> str:
        return self.program.kind

    @property
    def frequency_hz(self) -> float:
        return float(self.program.fields.get("frequency", 0.0))

    @property
    def envelope(self) -> EnvelopeMeta:
        return EnvelopeMeta.model_validate(self.program.fields.get("envelope")
                                           or {"shape": "hold", "a": 0.0})

    @property
    def sweep(self) -> SweepMeta | None:
        sweep = self.program.fields.get("sweep")
        return None if sweep is None else SweepMeta.model_validate(sweep)


class StepMeta(_Meta):
    index: int
    kind: str
    summary: str
    frequency_hz: float
    duration_s: float
    segments: tuple[SegmentMeta, ...] = ()


class PlanMeta(_Meta):
    steps: tuple[StepMeta, ...]
    duration_s: float


class SegmentEvent(_Meta):
    """The fields of an ``/events`` message of kind ``segment``: where a segment's drive began
    (``drive_index``; its inputs follow ``ai_latency_samples`` later) and how long it is."""

    step: int
    drive_index: int
    samples: int
    segment: SegmentMeta
    #: filled by the reader from the run's events, not logged in the segment event itself:
    #: the operator's holds, ``(drive index, samples held)`` (``samples`` above includes them),
    #: and level steps, ``(drive index, offset dB, ramp samples)``
    holds: tuple[tuple[int, int], ...] = ()
    levels: tuple[tuple[int, float, int], ...] = ()
