"""The log: a subscriber that writes the engine's records into one MCAP file per run, as the
run goes. The layout (topics, encodings, schemas, metadata) is :mod:`analysis.logformat`'s.

The writer closes a chunk (zstd) every ``chunk_seconds`` (0.25 s) of rig time, so a crash loses
at most about that much; the file is fsynced when the run ends. It is an essential subscriber:
if the log cannot be written, the run stops (the engine ramps down and the run ends as an
error).
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

import numpy as np
from mcap.writer import CompressionType, Writer

from analysis.log_messages import LogMessages
from analysis.logformat import (
    EVENT_SEGMENT,
    JSON_SCHEMAS,
    LOG_ERROR,
    LOG_FORMAT,
    LOG_INFO,
    LOG_WARNING,
    META_CHANNELS,
    META_END,
    META_PLAN,
    META_RUN,
    META_SPECIMEN,
    PROTOBUF,
    PROTOBUF_TOPICS,
    TOPIC_CONTROL,
    TOPIC_DRIVE,
    TOPIC_EVENTS,
    TOPIC_LOG,
    TOPIC_RAW,
    TOPIC_RESPONSE,
    TOPIC_SIGNALS,
    EndMeta,
    SegmentEvent,
    channels_record,
    encode_block,
    encode_drive,
    metadata_digest,
)
from drivers.base import STANDARD_GRAVITY
from rig.metadata import segment_meta
from rig.plot_signals import PlotSignals
from rig.records import (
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

#: Rig time between chunk closes, s: a crash loses at most about this much (and the first
#: data are on disk this long after the drive starts).
CHUNK_SECONDS = 0.25


class Recorder:
    """Writes one run's MCAP log.

    Parameters
    ----------
    path : where to write: a new file (it must not exist: a log is never overwritten)
    file : the file already created at ``path`` (``rig.session.create_log``), if any
    chunk_seconds : rig time between chunk closes (a crash loses at most about this)
    clock : wall-clock source for the end record's time (injectable for tests)
    """

    name = "recorder"
    essential = True

    def __init__(self, path: str | Path, *, file: BinaryIO | None = None,
                 chunk_seconds: float = CHUNK_SECONDS,
                 clock: Callable[[], float] = time.time) -> None:
        self.path = Path(path)
        self._opened = file
        self.chunk_seconds = chunk_seconds
        self._clock = clock
        self._file = None
        self._writer: Writer | None = None
        self._rate = 0.0
        self._start_ns = 0
        self._resolution: np.ndarray | None = None
        self._proto = LogMessages()
        self._names: list[str] = []
        self._signals: PlotSignals | None = None
        self._pending: list[tuple[int, bytes]] = []  # the last block's /signals, written next
        self._last_flush_index = 0
        self._finished = False
        self._now = 0  # first sample of the latest raw block
        self._last_log = 0
        self.bytes_raw_samples = 0  # the samples as float32 would take, for the size figure
        self._handlers = {
            RunStart: self._start, DriveBlock: self._drive, InputBlock: self._raw,
            ControlUpdate: self._control, ResponseWindow: self._response, Event: self._event,
            SegmentStart: self._segment, SegmentEnd: _ignore, RunEnd: self._finish,
        }

    def __call__(self, record) -> None:
        self._handlers.get(type(record), _ignore)(record)

    @property
    def is_open(self) -> bool:
        """Started and not yet finished: messages can be written."""
        return self._writer is not None and not self._finished

    # ---- lifecycle -------------------------------------------------------------------------

    def _start(self, rs: RunStart) -> None:
        meta = rs.metadata
        # exclusive creation: an existing file is never overwritten
        self._file = self._opened or open(self.path, "xb")  # noqa: SIM115 - closed at the end
        w = Writer(self._file, chunk_size=64 * 1024 * 1024, compression=CompressionType.ZSTD)
        w.start(profile="", library=f"shaker-rig {LOG_FORMAT}")
        self._writer = w
        self._rate = rs.info.sample_rate_hz
        self._start_ns = meta.run.start_unix_ns
        self._resolution = np.array([c.resolution for c in rs.info.channels])
        self._names = [c.name for c in rs.info.channels]
        self._signals = PlotSignals(self._proto, self._rate,
                                    [str(c.role) for c in rs.info.channels])
        self._ch = {}
        for topic, message in PROTOBUF_TOPICS.items():
            sid = w.register_schema(LogMessages.schema_name(message), PROTOBUF,
                                    self._proto.schema)
            self._ch[topic] = w.register_channel(topic, PROTOBUF, sid)
        for topic, title, schema in JSON_SCHEMAS:
            sid = w.register_schema(title, "jsonschema", json.dumps(schema).encode())
            self._ch[topic] = w.register_channel(topic, "json", sid)
        written = {META_RUN: meta.run.to_record(),
                   META_CHANNELS: channels_record(meta.channels),
                   META_SPECIMEN: meta.specimen.to_record(), META_PLAN: meta.plan.to_record(),
                   **{name: dict(fields) for name, fields in meta.records.items()}}
        for name, fields in written.items():
            w.add_metadata(name, fields)
        self._digest = metadata_digest(written)
        for name, data, media in meta.attachments:
            w.add_attachment(self._start_ns, self._start_ns, name, media, data)
        self._writer.flush()

    def _finish(self, end: RunEnd) -> None:
        """Write the end record and the index, and close. Idempotent."""
        if self._finished or self._writer is None:
            return
        self._finished = True
        record = EndMeta(outcome=end.outcome, reason=end.reason, samples=end.samples,
                         duration_s=end.duration_s, steps_completed=end.steps_completed,
                         steps_planned=end.steps_planned, failures=end.failures,
                         finished_unix_ns=int(self._clock() * 1e9),
                         metadata_digest=self._digest)
        self._write_signals()
        self._writer.add_metadata(META_END, record.to_record())
        self._writer.finish()
        self._file.flush()
        os.fsync(self._file.fileno())
        self._file.close()

    def abandon(self) -> None:
        """Close the file without the end record (what a crash leaves), for tests."""
        if self._writer is not None and not self._finished:
            self._writer.flush()
            self._file.close()
            self._finished = True

    # ---- messages --------------------------------------------------------------------------

    def time_ns(self, index: int) -> int:
        """Log time of a sample: the run's start plus index / rate (integer arithmetic)."""
        return self._start_ns + round(index * 1e9 / self._rate)

    def _raw(self, rec: InputBlock) -> None:
        block = rec.block
        self._write_signals()  # the last block's, all before this block's first sample
        self._now = block.index  # what the run has read: the log time of what follows
        self._message(TOPIC_RAW, block.index,
                      encode_block(self._proto, block.index, block.data, block.flags,
                                   self._resolution, self._names))
        self._pending = self._signals.block(block.index, block.data)
        self.bytes_raw_samples += block.data.size * 4
        end = block.index + block.n
        if end - self._last_flush_index >= self.chunk_seconds * self._rate:
            self._writer.flush()
            self._last_flush_index = end

    def _drive(self, rec: DriveBlock) -> None:
        self._message(TOPIC_DRIVE, rec.index, encode_drive(self._proto, rec.index, rec.samples))
        self._signals.drive(rec.index, rec.samples)

    def _write_signals(self) -> None:
        for index, data in self._pending:
            self._message(TOPIC_SIGNALS, index, data, at_sample=True)
        self._pending = []

    def _control(self, rec: ControlUpdate) -> None:
        st = rec.state
        self._json(TOPIC_CONTROL, rec.index, {
            "step": rec.step, "segment": rec.segment, "frequency_hz": st.frequency_hz,
            "target_g": st.target / STANDARD_GRAVITY,
            "measured_g": st.measured / STANDARD_GRAVITY, "error_db": st.error_db,
            "drive_v": st.drive, "gain_g_per_v": st.gain / STANDARD_GRAVITY,
            "status": rec.status,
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
        if self.is_open:  # a subscriber's failure after the end is in the run's result only
            self._json(TOPIC_EVENTS, ev.index, {"index": ev.index, "kind": ev.kind,
                                                "message": ev.message, **ev.fields})
            self._log(ev.index, ev.kind, ev.message, _level(ev))

    def _log(self, index: int, kind: str, message: str, level: int) -> None:
        t = self.time_ns(index)
        self._message(TOPIC_LOG, index, json.dumps({
            "timestamp": {"sec": t // 1_000_000_000, "nsec": t % 1_000_000_000},
            "level": level, "message": message, "name": kind, "file": "", "line": 0,
        }).encode())

    def _segment(self, rec: SegmentStart) -> None:
        fields = SegmentEvent(step=rec.step, drive_index=rec.drive_index, samples=rec.samples,
                              segment=segment_meta(rec.segment))
        message = f"{rec.step_kind}: {rec.segment.label}"
        self._json(TOPIC_EVENTS, rec.index, {
            "index": rec.index, "kind": EVENT_SEGMENT, "message": message,
            **fields.model_dump(mode="json")})
        self._log(rec.index, EVENT_SEGMENT, message, LOG_INFO)

    def _json(self, topic: str, index: int, record: dict) -> None:
        rec = {"t": index / self._rate, **record}
        rec = {k: (None if isinstance(v, float) and v != v else v) for k, v in rec.items()}
        self._message(topic, index, json.dumps(rec, allow_nan=False,
                                               default=_jsonable).encode())

    def _message(self, topic: str, index: int, data: bytes, *, at_sample: bool = False) -> None:
        # publish time: the sample the message refers to; log time: how far the run had read
        # (never decreasing: the drive is written ahead, a response window describes the past),
        # or for /signals its own sample (so a plot against log time has every point in place)
        log = max(self.time_ns(index if at_sample else self._now), self._last_log)
        self._last_log = log
        self._writer.add_message(self._ch[topic], log_time=log, data=data,
                                 publish_time=self.time_ns(index))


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
