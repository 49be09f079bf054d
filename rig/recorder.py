"""The log: a subscriber that writes the engine's records into one MCAP file per run, as the
run goes. The layout (topics, encodings, schemas, metadata) is :mod:`analysis.logformat`'s; the
messages are :class:`rig.log_encoder.LogEncoder`'s (the live view publishes the same).

The writer closes a chunk (zstd) every ``chunk_seconds`` (0.25 s) of rig time, so a crash loses
at most about that much; the file is fsynced when the run ends. It is an essential subscriber:
if the log cannot be written, the run stops (the engine ramps down and the run ends as an
error).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

from mcap.writer import CompressionType, Writer

from analysis.logformat import (
    LOG_FORMAT,
    META_CHANNELS,
    META_END,
    META_PLAN,
    META_RUN,
    META_SPECIMEN,
    EndMeta,
    channels_record,
    metadata_digest,
)
from rig.log_encoder import LogEncoder, topic_specs
from rig.records import InputBlock, RunEnd, RunStart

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
        self._encoder = LogEncoder()
        self._ch: dict[str, int] = {}
        self._last_flush_index = 0
        self._finished = False
        self._digest = ""
        self.bytes_raw_samples = 0  # the samples as float32 would take, for the size figure

    @property
    def _handlers(self) -> set[type]:
        return self._encoder.handled

    def __call__(self, record) -> None:
        if isinstance(record, RunStart):
            self._start(record)
        if self.is_open:  # a subscriber's failure after the end is in the run's result only
            for m in self._encoder.encode(record):
                self._writer.add_message(self._ch[m.topic], log_time=m.log_time, data=m.data,
                                         publish_time=m.publish_time)
        if isinstance(record, InputBlock):
            self._after_block(record)
        elif isinstance(record, RunEnd):
            self._finish(record)

    @property
    def is_open(self) -> bool:
        """Started and not yet finished: messages can be written."""
        return self._writer is not None and not self._finished

    def time_ns(self, index: int) -> int:
        """Log time of a sample: the run's start plus index / rate (integer arithmetic)."""
        return self._encoder.time_ns(index)

    # ---- lifecycle -------------------------------------------------------------------------

    def _start(self, rs: RunStart) -> None:
        meta = rs.metadata
        # exclusive creation: an existing file is never overwritten
        self._file = self._opened or open(self.path, "xb")  # noqa: SIM115 - closed at the end
        w = Writer(self._file, chunk_size=64 * 1024 * 1024, compression=CompressionType.ZSTD)
        w.start(profile="", library=f"shaker-rig {LOG_FORMAT}")
        self._writer = w
        schemas: dict[str, int] = {}
        for spec in topic_specs(self._encoder.proto):
            if spec.schema_name not in schemas:
                schemas[spec.schema_name] = w.register_schema(spec.schema_name,
                                                              spec.schema_encoding, spec.schema)
            self._ch[spec.topic] = w.register_channel(spec.topic, spec.message_encoding,
                                                      schemas[spec.schema_name])
        written = {META_RUN: meta.run.to_record(),
                   META_CHANNELS: channels_record(meta.channels),
                   META_SPECIMEN: meta.specimen.to_record(), META_PLAN: meta.plan.to_record(),
                   **{name: dict(fields) for name, fields in meta.records.items()}}
        for name, fields in written.items():
            w.add_metadata(name, fields)
        self._digest = metadata_digest(written)
        start_ns = meta.run.start_unix_ns
        for name, data, media in meta.attachments:
            w.add_attachment(start_ns, start_ns, name, media, data)
        self._writer.flush()

    def _after_block(self, rec: InputBlock) -> None:
        block = rec.block
        self.bytes_raw_samples += block.data.size * 4
        end = block.index + block.n
        if self.is_open and end - self._last_flush_index >= \
                self.chunk_seconds * self._encoder.rate:
            self._writer.flush()
            self._last_flush_index = end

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
