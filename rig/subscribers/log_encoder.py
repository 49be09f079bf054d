"""The engine's records as log messages: what both the log file and the live view publish.

One encoder per run turns each record into ``LogMessage`` values (topic, log time, bytes) in
the encodings of :mod:`analysis.logformat` (protobuf for the signal topics, JSON with JSON
schemas for the others, ``foxglove.Log`` for the events). The recorder writes them into the
MCAP file; the live view hands them to Foxglove's WebSocket server. Times follow one rule:

* the sample a message refers to is in the message;
* the log time is how far the run had read (the first sample of the latest raw block), so it
  never decreases although the drive is written ahead and a response window describes the
  past; ``/signals`` messages are logged at their own sample and written just before the next
  raw block, so they keep the order too.
"""

from __future__ import annotations

import itertools
import json
import math
import re
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import orjson

from analysis.log_messages import LogMessages
from analysis.logformat import (
    EVENT_SEGMENT,
    JSON_SCHEMAS,
    LOG_ERROR,
    LOG_INFO,
    LOG_WARNING,
    PROTOBUF,
    PROTOBUF_TOPICS,
    TOPIC_CONTROL,
    TOPIC_DRIVE,
    TOPIC_EVENTS,
    TOPIC_LOG,
    TOPIC_RAW,
    TOPIC_RESPONSE,
    TOPIC_SIGNALS,
    SegmentEvent,
)
from analysis.wire import RawBlockWire, drive_wire
from drivers.base import STANDARD_GRAVITY, Role
from rig.run.metadata import segment_meta
from rig.run.records import (
    ControlUpdate,
    DriveBlock,
    Event,
    InputBlock,
    ResponseWindow,
    RunEnd,
    RunStart,
    SegmentEnd,
    SegmentStart,
)
from rig.subscribers.plot_signals import PlotSignals


class LogMessage(NamedTuple):  # a tuple: a run makes about 19 a block
    topic: str
    log_time: int  # ns
    data: bytes


@dataclass(frozen=True)
class TopicSpec:
    """What a sink registers for a topic: its message encoding and its schema."""

    topic: str
    message_encoding: str
    schema_name: str
    schema_encoding: str
    schema: bytes


def topic_specs(messages: LogMessages) -> list[TopicSpec]:
    out = [TopicSpec(topic, PROTOBUF, LogMessages.schema_name(name), PROTOBUF, messages.schema)
           for topic, name in PROTOBUF_TOPICS.items()]
    out += [TopicSpec(topic, "json", title, "jsonschema", json.dumps(schema).encode())
            for topic, title, schema in JSON_SCHEMAS]
    return out


def signal_fields_of(channels) -> tuple[tuple[int, str, float], ...]:
    """(row, ``/signals`` field, scale from SI) of each channel of a role beyond the paper's
    rig's three, as many as ``Signals`` has room for."""
    from analysis.log_messages import MAX_SIGNALS_FIELD, SIGNALS_FIELDS
    from rig.files.channels import SHOWN

    known = {str(r) for r in (Role.BASE_ACCELERATION, Role.BEAM_VELOCITY,
                              Role.BEAM_DISPLACEMENT)}
    out = []
    for row, c in enumerate(channels):
        if str(c.role) in known:
            continue
        label, scale = SHOWN.get(c.unit, (c.unit, 1.0))
        name = re.sub(r"[^A-Za-z0-9_]", "_", f"{c.name}_{label}")
        out.append((row, name, scale))
    return tuple(out[:MAX_SIGNALS_FIELD - len(SIGNALS_FIELDS)])


class LogEncoder:
    """Encodes one run's records; ``encode(record)`` returns the messages it makes."""

    def __init__(self, messages: LogMessages | None = None, *, samples: bool = True) -> None:
        """``samples=False``: a summary log's encoder, which makes no ``/raw``, ``/drive`` or
        ``/signals`` (the control, response and event records only)."""
        self.proto = messages or LogMessages()
        self.samples = samples
        self.rate = 0.0
        self.start_ns = 0
        self._raw_wire: RawBlockWire | None = None
        self._extra: tuple | None = None  # /signals' further channels: (row, field, scale)
        self._signals: PlotSignals | None = None
        self._pending: tuple[list[int], list[bytes]] = ([], [])  # the last block's
        # /signals: their own log times and messages
        self._now = 0  # first sample of the latest raw block
        self._last_log = 0
        self._out: list[LogMessage] = []
        self._handlers = {
            RunStart: self._start, DriveBlock: self._drive, InputBlock: self._raw,
            ControlUpdate: self._control, ResponseWindow: self._response, Event: self._event,
            SegmentStart: self._segment, SegmentEnd: _ignore, RunEnd: self._end,
        }

    @property
    def handled(self) -> set[type]:
        return set(self._handlers)

    def encode(self, record) -> list[LogMessage]:
        self._out = []
        self._handlers.get(type(record), _ignore)(record)
        return self._out

    def time_ns(self, index: int) -> int:
        """Time of a sample: the run's start plus index / rate (integer arithmetic)."""
        return self.start_ns + round(index * 1e9 / self.rate)

    # ---- records -------------------------------------------------------------------------

    def prepare(self, rs: RunStart) -> None:
        """Know the run's channels before its topics are made: ``/signals`` gets a field for
        each channel beyond the paper's three (its name and people's unit, e.g. ``force_N``),
        as many as its schema has room for (the rest are in ``/raw`` only)."""
        if self._extra is not None:
            return
        self._extra = signal_fields_of(rs.info.channels)
        if self._extra:
            self.proto = LogMessages(tuple(name for _, name, _ in self._extra))

    def _start(self, rs: RunStart) -> None:
        self.prepare(rs)
        self.rate = rs.info.sample_rate_hz
        self.start_ns = rs.metadata.run.start_unix_ns
        self._raw_wire = RawBlockWire([c.name for c in rs.info.channels],
                                      np.array([c.resolution for c in rs.info.channels]))
        self._signals = PlotSignals(self.rate, [str(c.role) for c in rs.info.channels],
                                    self.start_ns, self._extra)

    def _end(self, _end: RunEnd) -> None:
        self._flush_signals()

    def _raw(self, rec: InputBlock) -> None:
        if not self.samples:
            return
        block = rec.block
        self._flush_signals()  # the last block's, all before this block's first sample
        self._now = block.index
        self._add(TOPIC_RAW, self._raw_wire.encode(block.index, block.data, block.flags))
        self._pending = self._signals.block(block.index, block.data)

    def _drive(self, rec: DriveBlock) -> None:
        if not self.samples:
            return
        self._add(TOPIC_DRIVE, drive_wire(rec.index, rec.samples))
        self._signals.drive(rec.index, rec.samples)

    def _flush_signals(self) -> None:
        """Log the last block's ``/signals``, each at its own sample (``time_ns``'s integer
        arithmetic, made with the messages), never before the last message."""
        times, data = self._pending
        if not data:
            return
        last = self._last_log
        if times[0] < last:  # the own times increase: only the first ones can be earlier
            times = [max(t, last) for t in times]
        self._last_log = times[-1]
        # made by tuple.__new__ from (topic, time, data) tuples: no Python call a message
        self._out.extend(map(tuple.__new__, itertools.repeat(LogMessage),
                             zip(itertools.repeat(TOPIC_SIGNALS), times, data)))
        self._pending = ([], [])

    def _control(self, rec: ControlUpdate) -> None:
        st = rec.state
        self._json(TOPIC_CONTROL, rec.index, {
            "step": rec.step, "segment": rec.segment, "frequency_hz": st.frequency_hz,
            "target_g": st.target / STANDARD_GRAVITY,
            "measured_g": st.measured / STANDARD_GRAVITY, "error_db": st.error_db,
            "ready": st.ready, "drive_v": st.drive, "gain_g_per_v": st.gain / STANDARD_GRAVITY,
            "status": rec.status, "saturated": st.saturated,
            "distortion": None if math.isnan(st.distortion) else st.distortion,
            "notch_db": rec.notch_db,
            "response": None if math.isnan(rec.response) else rec.response,
            **({} if rec.bands_db is None else {"alarm_band_db": rec.bands_db[0],
                                                 "abort_band_db": rec.bands_db[1]}),
            **({"open_loop": True} if rec.open_loop else {}),
            **({} if rec.limiting is None else {"limiting": rec.limiting}),
            **({} if rec.control_channels is None else {
                "control_channels": {n: a / STANDARD_GRAVITY for n, a in rec.control_channels},
                "controlled_by": rec.controlled_by}),
            **({} if rec.locked is None else {
                "phase_deg": None if math.isnan(rec.phase) else math.degrees(rec.phase),
                "phase_target_deg": math.degrees(rec.phase_target), "locked": rec.locked}),
        })

    def _response(self, rec: ResponseWindow) -> None:
        self._json(TOPIC_RESPONSE, rec.index, {
            "step": rec.step, "frequency_hz": rec.frequency_hz,
            "excitation_mN": rec.excitation * 1e3,
            "base_acceleration_g": rec.base_acceleration / STANDARD_GRAVITY,
            "velocity_amplitude_mm_s": rec.velocity_amplitude * 1e3,
            "offset_mm": rec.offset * 1e3,
            "harmonics_mm_s": [x * 1e3 for x in rec.harmonics],
            "direction": rec.direction,
        })

    def _event(self, ev: Event) -> None:
        self._json(TOPIC_EVENTS, ev.index, {"index": ev.index, "kind": ev.kind,
                                            "message": ev.message, **ev.fields})
        self._log(ev.index, ev.kind, ev.message, _level(ev))

    def _segment(self, rec: SegmentStart) -> None:
        fields = SegmentEvent(step=rec.step, drive_index=rec.drive_index, samples=rec.samples,
                              segment=segment_meta(rec.segment))
        message = f"{rec.step_kind}: {rec.segment.label}"
        self._json(TOPIC_EVENTS, rec.index, {
            "index": rec.index, "kind": EVENT_SEGMENT, "message": message,
            **fields.model_dump(mode="json", exclude={"holds", "levels"})})
        self._log(rec.index, EVENT_SEGMENT, message, LOG_INFO)

    # ---- encodings -----------------------------------------------------------------------

    def _log(self, index: int, kind: str, message: str, level: int) -> None:
        t = self.time_ns(index)
        self._add(TOPIC_LOG, orjson.dumps({
            "timestamp": {"sec": t // 1_000_000_000, "nsec": t % 1_000_000_000},
            "level": level, "message": message, "name": kind, "file": "", "line": 0,
        }))

    def _json(self, topic: str, index: int, record: dict) -> None:
        # orjson writes a NaN or an infinity as null, as the schemas say of a missing value
        self._add(topic, orjson.dumps({"t": index / self.rate, **record},
                                             default=_jsonable,
                                             option=orjson.OPT_SERIALIZE_NUMPY))

    def _add(self, topic: str, data: bytes) -> None:
        """A message logged at how far the run had read (the latest raw block's start)."""
        log = max(self.time_ns(self._now), self._last_log)
        self._last_log = log
        self._out.append(LogMessage(topic, log, data))


def _ignore(_record) -> None:
    return None


#: Event kinds a person should notice in Foxglove's Log panel.
_WARNINGS = ("alarm", "samples_lost", "ramp_down", "subscriber_failed", "output_stopped")


def _level(ev: Event) -> int:
    if ev.kind == "run_end":
        return LOG_INFO if ev.fields.get("outcome") == "completed" else LOG_ERROR
    if ev.kind == "loop_check" and not ev.fields.get("ok", True):
        return LOG_ERROR
    return LOG_WARNING if ev.kind in _WARNINGS else LOG_INFO


def _jsonable(x):
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(f"cannot log {type(x).__name__}")
