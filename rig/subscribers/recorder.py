"""The log: a subscriber that writes the engine's records into one MCAP file per run, as the
run goes. The layout (topics, encodings, schemas, metadata) is :mod:`analysis.logformat`'s; the
messages are :class:`rig.subscribers.log_encoder.LogEncoder`'s (the live view publishes the same).

The writer is foxglove-sdk's (Rust): about 0.8 us a message in a run against the pure-Python
mcap writer's 3.4 us, and a run writes about 19 messages a block (16 of them ``/signals``).
The messages themselves are made by :mod:`analysis.wire` and :mod:`rig.subscribers.plot_signals`,
straight in protobuf's wire form. The log is still about 60% of a simulated run's time (0.67
s of a 336 s sweep's 1.1 s; writing the run's messages again with this writer alone, zstd
chunks included, takes 0.18 s). The writer has its own ``foxglove.Context``. Its
messages' publish time is their log time. (foxglove-sdk keeps every ``Channel`` ever made in a
registry of its own: about 17 KB a run stays in a process that records thousands of runs, as
a campaign's worker may.)

The writer closes a chunk (zstd, compressed on this thread) every ``chunk_seconds`` (0.25 s) of
rig time, so a crash loses at most about that much; the file is fsynced when the run ends. It
is an essential subscriber: if the log cannot be written, the run stops (the engine ramps down
and the run ends as an error, with the file's own error as the reason).
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

from foxglove import Channel, Context, Schema, open_mcap
from foxglove.mcap import MCAPCompression, MCAPWriteOptions, MCAPWriter

from analysis.logformat import (
    META_CHANNELS,
    META_END,
    META_LOG,
    META_PLAN,
    META_RUN,
    META_SPECIMEN,
    EndMeta,
    channels_record,
    metadata_digest,
)
from rig.run.records import InputBlock, RunEnd, RunStart
from rig.subscribers.log_encoder import LogEncoder, topic_specs

#: Rig time between chunk closes, s: a crash loses at most about this much (and the first
#: data are on disk this long after the drive starts).
CHUNK_SECONDS = 0.25


def writer_options() -> MCAPWriteOptions:
    """The writer's options: zstd chunks compressed on the writing thread, closed by the
    recorder (no size limit: a chunk is written, and a write error seen, only at a flush)."""
    return MCAPWriteOptions(compression=MCAPCompression.Zstd, profile="", chunk_size=None,
                            compression_threads=0)


class Recorder:
    """Writes one run's MCAP log.

    Parameters
    ----------
    path : where to write: a new file (it must not exist: a log is never overwritten)
    file : the file already created at ``path`` (``rig.session.assemble.create_log``), if any
    chunk_seconds : rig time between chunk closes (a crash loses at most about this)
    clock : wall-clock source for the end record's time (injectable for tests)
    """

    name = "recorder"
    essential = True

    def __init__(self, path: str | Path, *, file: BinaryIO | None = None,
                 chunk_seconds: float = CHUNK_SECONDS,
                 clock: Callable[[], float] = time.time, summary: bool = False) -> None:
        self.path = Path(path)
        self._opened = file
        self.chunk_seconds = chunk_seconds
        self._clock = clock
        self._file = None
        self._sink: _File | None = None
        self._context: Context | None = None
        self._writer: MCAPWriter | None = None
        #: a summary log: no samples (/raw, /drive, /signals), the rest as always; its
        #: ``log`` metadata record says so (``samples: none``)
        self.summary = summary
        self._encoder = LogEncoder(samples=not summary)
        self._ch: dict[str, Channel] = {}
        #: each topic's ``Channel.base.log`` (data, log time, sink): the bytes go straight to
        #: the Rust channel (``Channel.log`` first checks the message's type: a run logs about
        #: 19 messages a block, and that check was 1 us of each)
        self._log: dict[str, Callable[[bytes, int, int | None], None]] = {}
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
            log = self._log
            for topic, log_time, data in self._encoder.encode(record):
                log[topic](data, log_time, None)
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
        self._sink = _File(self._file)
        ctx = self._context = Context()
        w = open_mcap(self._sink, context=ctx, writer_options=writer_options())
        self._writer = w
        self._encoder.prepare(rs)  # the run's channels decide /signals' fields
        for spec in topic_specs(self._encoder.proto):
            self._ch[spec.topic] = Channel(
                spec.topic, message_encoding=spec.message_encoding, context=ctx,
                schema=Schema(name=spec.schema_name, encoding=spec.schema_encoding,
                              data=spec.schema))
            self._log[spec.topic] = self._ch[spec.topic].base.log
        written = {META_RUN: meta.run.to_record(),
                   META_CHANNELS: channels_record(meta.channels),
                   META_SPECIMEN: meta.specimen.to_record(), META_PLAN: meta.plan.to_record(),
                   **{name: dict(fields) for name, fields in meta.records.items()},
                   **({META_LOG: {"samples": "none", "why": "a summary log: the control, "
                                  "response and event records only"}} if self.summary else {})}
        with self._file_errors():
            for name, fields in written.items():
                w.write_metadata(name, fields)
            start_ns = meta.run.start_unix_ns
            for name, data, media in meta.attachments:
                w.attach(log_time=start_ns, create_time=start_ns, name=name, media_type=media,
                         data=data)
            w.flush()
        self._digest = metadata_digest(written)

    def _after_block(self, rec: InputBlock) -> None:
        block = rec.block
        self.bytes_raw_samples += block.data.size * 4
        end = block.index + block.n
        if self.is_open and end - self._last_flush_index >= \
                self.chunk_seconds * self._encoder.rate:
            self._flush()
            self._last_flush_index = end

    def _flush(self) -> None:
        """Close the chunk and write it out."""
        with self._file_errors():
            self._writer.flush()

    @contextlib.contextmanager
    def _file_errors(self):
        """The file's own error (disk full, say) where a write fails: the writer says only
        that a write failed."""
        try:
            yield
        except RuntimeError:
            self._sink.raise_error()
            raise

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
        with self._file_errors():
            self._writer.write_metadata(META_END, record.to_record())
            self._writer.close()
        self._file.flush()
        os.fsync(self._file.fileno())
        self._file.close()

    def abandon(self) -> None:
        """Close the file without the end record (what a crash leaves), for tests."""
        if self._writer is not None and not self._finished:
            self._flush()
            self._sink.cut()
            self._file.close()
            self._finished = True


class _File:
    """The log file as the writer sees it: keeps the first error of a write (the writer reports
    only that a write failed), and after ``cut`` takes writes without storing them, so an
    abandoned writer's end never reaches the file. It keeps the position itself: the writer
    asks for it (``seek(0, 1)``) more often than it writes."""

    def __init__(self, file: BinaryIO) -> None:
        self._f = file
        self._error: OSError | None = None
        self._cut = False
        self._pos = self._end = file.tell()

    def write(self, data) -> int:
        n = len(data)
        if not self._cut:
            try:
                written = self._f.write(data)
            except OSError as e:
                self._error = self._error or e
                self._pos = self._f.tell()
                raise
            if written is not None:  # a short write: the writer writes the rest
                n = written
        self._pos += n
        self._end = max(self._end, self._pos)
        return n

    def seek(self, offset: int, whence: int = 0) -> int:
        if whence == os.SEEK_CUR and offset == 0:
            return self._pos
        if self._cut:  # the end is where the furthest write reached
            base = {os.SEEK_SET: 0, os.SEEK_CUR: self._pos, os.SEEK_END: self._end}[whence]
            self._pos = base + offset
        else:
            self._pos = self._f.seek(offset, whence)
        return self._pos

    def flush(self) -> None:
        if not self._cut:
            self._f.flush()

    def cut(self) -> None:
        self._cut = True
        self._end = self._f.seek(0, os.SEEK_END)
        self._pos = self._f.seek(self._pos)

    def raise_error(self) -> None:
        if self._error is not None:
            raise self._error
