"""Reading run logs (MCAP, written by ``rig.subscribers.recorder``; layout in
:mod:`analysis.logformat`) into arrays with their typed metadata.

The reader streams the file record by record, so it reads a log cut off by a crash as far as
it is intact, and says so: ``Recording.complete`` is False and ``outcome`` is ``"crashed"`` when
the end record is missing. Any damage beyond the last intact record is reported in
``problems``, never raised as a library's traceback; a file that is not a run log at all raises
:class:`LogError`.
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.exceptions import McapError
from mcap.records import Attachment, Channel, Message, Metadata

from analysis.json_records import JsonRecords
from analysis.log_messages import LogMessages
from analysis.log_topics import BlockHeads, TopicBuilder, blocks_read, drive_arrays, raw_arrays
from analysis.logformat import (
    EVENT_SEGMENT,
    JSON_TOPICS,
    META_CHANNELS,
    META_END,
    META_LOG,
    META_PLAN,
    META_RIG,
    META_RUN,
    META_SPECIMEN,
    READABLE_FORMATS,
    TOPIC_CONTROL,
    TOPIC_DRIVE,
    TOPIC_EVENTS,
    TOPIC_RAW,
    TOPIC_RESPONSE,
    ChannelMeta,
    EndMeta,
    LogError,
    PlanMeta,
    RunMeta,
    SegmentEvent,
    SpecimenMeta,
    metadata_digest,
    parse_channels,
)
from analysis.logstream import MAGIC, Ends, open_log, records
from analysis.sample_store import SampleStore

__all__ = ["ON_DEMAND", "LogError", "Recording", "read"]


@dataclass
class Recording:
    """One run, as far as the log goes.

    Attributes
    ----------
    path, metadata : metadata records by name, as string maps (values JSON-decoded where they
        are JSON), for what a person wants to see; the typed records are below
    run, channel_meta, specimen, plan, end_meta : the typed metadata (``end_meta`` None for a
        crashed run; ``specimen`` and ``plan`` None if the log has none)
    sample_rate_hz : the actual rate the run used
    channels : names in row order of ``data``
    samples : the samples, loaded or read from the file by the piece
        (:class:`~analysis.sample_store.SampleStore`); the properties below load them whole
    index : (N,) sample index of each column (gaps show where samples were lost)
    data : (C, N) float64, SI units
    flags : (B, C) uint8 per raw block, with ``block_index`` (B,) their first samples
    drive_index, drive : (M,) drive samples (volts) and their indices
    control, response : the records as logged, read-only sequences of dicts decoded when read
        (:class:`~analysis.json_records.JsonRecords`); events : a list of dicts
    segments : the typed ``segment`` events, in order
    outcome : "completed", "aborted", "interrupted", "error" or "crashed" (no end record)
    complete : the end record, the data section's end and the footer are there (a log cut
        while it was being finished has its end record but not its index)
    problems : what the reader found wrong (truncation, damage)
    attachments : name -> bytes
    """

    path: str
    metadata: dict[str, dict[str, Any]]
    run: RunMeta
    channel_meta: dict[str, ChannelMeta]
    specimen: SpecimenMeta | None
    plan: PlanMeta | None
    end_meta: EndMeta | None
    sample_rate_hz: float
    channels: list[str]
    samples: SampleStore
    control: JsonRecords
    response: JsonRecords
    events: list[dict]
    segments: list[SegmentEvent]
    outcome: str
    complete: bool
    problems: list[str] = field(default_factory=list)
    attachments: dict[str, bytes] = field(default_factory=dict)

    @property
    def index(self) -> np.ndarray:
        return self.samples.arrays()[0]

    @property
    def data(self) -> np.ndarray:
        return self.samples.arrays()[1]

    @property
    def block_index(self) -> np.ndarray:
        return self.samples.arrays()[2]

    @property
    def flags(self) -> np.ndarray:
        return self.samples.arrays()[3]

    @property
    def drive_index(self) -> np.ndarray:
        return self.samples.drive_arrays()[0]

    @property
    def drive(self) -> np.ndarray:
        return self.samples.drive_arrays()[1]

    @property
    def duration_s(self) -> float:
        end = self.samples.end_index
        return float(end) / self.sample_rate_hz if end else 0.0

    @property
    def summary(self) -> bool:
        """A summary log (a campaign's choice): no samples were written, only the control,
        response and event records."""
        return self.metadata.get(META_LOG, {}).get("samples") == "none"

    @property
    def end(self) -> dict[str, Any]:
        return self.metadata.get(META_END, {})

    @property
    def rig_config(self) -> dict[str, Any]:
        """The rig file the run used, as the log's ``rig`` record holds it (decoded; empty
        when the log has none)."""
        config = self.metadata.get(META_RIG, {}).get("config")
        if isinstance(config, str):
            config = _decode(config)
        return config if isinstance(config, dict) else {}

    def row(self, role: str) -> int:
        """The row of ``data`` holding the channel with this role (``drivers.base.Role``)."""
        for i, name in enumerate(self.channels):
            if self.channel_meta[name].role == role:
                return i
        raise LogError(f"{self.path}: the log has no {role} channel")

    def channel(self, role: str) -> np.ndarray:
        """The samples of the channel with this role."""
        return self.data[self.row(role)]

    def span(self, first: int, last: int) -> slice:
        """Columns of ``data`` whose sample index lies in [first, last)."""
        return slice(*self.samples.span(first, last))


def _decode(value: str):
    try:
        return json.loads(value)
    except (ValueError, TypeError):
        return value


#: ``read(path, samples=ON_DEMAND)``: the samples are read from the file when they are asked for.
ON_DEMAND = "on demand"


def read(path: str | Path, *, samples: bool | str = True) -> Recording:
    """Load a run log. Reads crashed (truncated) logs as far as they are intact.

    ``samples``: True loads them; False skips them unread (the metadata, the events and the
    control and response records only: ``rig info``, a third of the time); :data:`ON_DEMAND`
    notes where each block lies and decodes a range of them when it is asked for
    (:class:`~analysis.sample_store.SampleStore`): memory that does not grow with the log."""
    path = str(path)
    on_demand = samples == ON_DEMAND
    fh = open_log(path)
    ends = Ends()
    with fh:
        head = fh.read(8)
        if head[:5] != MAGIC:
            raise LogError(f"{path}: not an MCAP file (no MCAP magic at the start)")
        fh.seek(0)
        channels: dict[int, str] = {}
        raw_meta: dict[str, dict[str, str]] = {}
        attachments: dict[str, bytes] = {}
        sample_topics = (TOPIC_RAW, TOPIC_DRIVE) if samples else ()
        messages: dict[str, list[bytes]] = {t: [] for t in sample_topics}
        heads = {t: BlockHeads() for t in sample_topics}
        chunks: list[tuple[int, int]] | None = [] if on_demand else None
        builders = {t: TopicBuilder(t) for t in JSON_TOPICS}
        wanted = set(sample_topics) | set(JSON_TOPICS)
        problems: list[str] = []
        where = [(-1, 0)]  # a wanted message's place in its chunk's data (on demand)
        try:
            # the channels of /signals (most of the records, plotted and never read) are
            # skipped unread
            for rec in records(fh, ends, lambda cid: channels.get(cid, "") in wanted, chunks,
                               where if on_demand else None):
                if isinstance(rec, Message):
                    topic = channels.get(rec.channel_id, "")
                    if topic in builders:
                        builders[topic].add(rec.data, problems)
                    elif on_demand and topic in heads:
                        heads[topic].add(rec.data, chunks, where[0], topic, problems)
                    elif topic in messages:
                        messages[topic].append(rec.data)
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec.topic
                elif isinstance(rec, Metadata):
                    raw_meta.setdefault(rec.name, dict(rec.metadata))
                elif isinstance(rec, Attachment):
                    attachments[rec.name] = bytes(rec.data)
        except (McapError, EOFError, struct.error, ValueError, OSError, MemoryError) as exc:
            blocks = blocks_read(messages, heads)
            problems.append(f"the log ends early or is damaged after {blocks} blocks "
                            f"({type(exc).__name__}: {exc}); everything before is kept")
        except Exception as exc:  # noqa: BLE001 - the stream reader fails in many ways on damage
            problems.append(f"the log is damaged after {blocks_read(messages, heads)} blocks "
                            f"({type(exc).__name__}); everything before is kept")
    if META_RUN not in raw_meta or META_CHANNELS not in raw_meta:
        raise LogError(f"{path}: not a run log of this software (no '{META_RUN}' and "
                       f"'{META_CHANNELS}' metadata)" + (f"; {problems[0]}" if problems else ""))
    fmt = raw_meta[META_RUN].get("format", "")
    if fmt not in READABLE_FORMATS:
        raise LogError(f"{path}: log format {fmt!r} is not one this software reads ("
                       f"{', '.join(READABLE_FORMATS)})")
    try:
        run = RunMeta.from_record(raw_meta[META_RUN], META_RUN)
        chans = parse_channels(raw_meta[META_CHANNELS])
        specimen = (SpecimenMeta.from_record(raw_meta[META_SPECIMEN], META_SPECIMEN)
                    if META_SPECIMEN in raw_meta else None)
        plan = (PlanMeta.from_record(raw_meta[META_PLAN], META_PLAN)
                if META_PLAN in raw_meta else None)
        end = EndMeta.from_record(raw_meta[META_END], META_END) if META_END in raw_meta else None
        if not run.sample_rate_hz > 0:
            raise LogError(f"metadata '{META_RUN}', key sample_rate_hz: must be > 0")
    except LogError as exc:
        raise LogError(f"{path}: {exc}") from None
    rate = run.sample_rate_hz
    names = list(chans)
    proto = LogMessages()
    if on_demand and all(at[0] >= 0 for at in chunks):
        ids = {topic: cid for cid, topic in channels.items()}
        store = SampleStore.on_file(
            len(names), path,
            heads[TOPIC_RAW].table(chunks, ids.get(TOPIC_RAW, -1), len(names), problems),
            heads[TOPIC_DRIVE].table(chunks, ids.get(TOPIC_DRIVE, -1), None, problems), proto)
    elif on_demand:  # messages outside chunks (not this software's writer): read it whole
        return read(path, samples=True)
    else:
        store = SampleStore.loaded(
            len(names), *raw_arrays(proto, messages.get(TOPIC_RAW, []), len(names), problems),
            *drive_arrays(proto, messages.get(TOPIC_DRIVE, []), problems))
    messages.clear()
    decoded = {t: b.records() for t, b in builders.items()}
    events = list(decoded[TOPIC_EVENTS])
    segments = _segments(events, problems)
    complete = end is not None and ends.data_end and ends.footer
    outcome = end.outcome if end is not None else "crashed"
    if end is None:
        problems.insert(0, f"no end record: the run crashed (or is still being written); "
                        f"{store.columns / rate:.1f} s of data are readable")
    elif not complete:
        problems.insert(0, "the end record is there but the file's index and summary are cut "
                        "off (the run was killed while its log was being finished): rig recover "
                        "LOG makes a complete copy")
    if end is not None and end.metadata_digest and \
            end.metadata_digest != metadata_digest(raw_meta):
        problems.append("the metadata records differ from those the run wrote (their digest "
                        "in the end record does not match): the log was changed after the run")
    metadata = {name: {k: _decode(v) for k, v in rec.items()} for name, rec in raw_meta.items()}
    return Recording(path, metadata, run, chans, specimen, plan, end, rate, names, store,
                     decoded[TOPIC_CONTROL], decoded[TOPIC_RESPONSE], events, segments, outcome,
                     complete, problems, attachments)


def _segments(events: list[dict], problems: list[str]) -> list[SegmentEvent]:
    out = []
    for e in events:
        if e.get("kind") != EVENT_SEGMENT:
            continue
        try:
            out.append(SegmentEvent.model_validate(e))
        except ValueError:
            problems.append(f"a segment event at sample {e.get('index')} is damaged; left out")
    return _played(out, events)


def _played(segments: list[SegmentEvent], events: list[dict]) -> list[SegmentEvent]:
    """Each segment as it was played: a ``segment_done`` event ends it early, the operator's
    holds (``resume`` events; one cut by the run's end lasts to the end) lengthen it, and the
    level steps of its step (``level`` events: an offset holds to the step's end) go with it
    (see :mod:`rig.run.operator_requests`)."""
    holds: dict[int, list] = {}
    levels: dict[int, list] = {}
    ended: dict[int, int] = {}
    open_hold = None
    for e in events:
        kind = e.get("kind")
        if kind not in ("hold", "resume", "level", "segment_done"):
            continue
        try:
            at = int(e["drive_index"])
            seg = next((i for i, s in reversed(list(enumerate(segments)))
                        if s.drive_index < at or (s.drive_index == at and kind != "segment_done")),
                       None)
            if seg is None:
                continue
            if kind == "segment_done":
                ended[seg] = int(e["samples"])
            elif kind == "hold":
                open_hold = (seg, at)
            elif kind == "resume":
                holds.setdefault(seg, []).append((int(e["held_from"]), int(e["held_samples"])))
                open_hold = None
            else:
                levels.setdefault(segments[seg].step, []).append(
                    (at, float(e["offset_db"]), int(e["ramp_samples"])))
        except (KeyError, TypeError, ValueError):
            continue
    if open_hold is not None:  # the run ended while held: the hold lasts to its end
        holds.setdefault(open_hold[0], []).append((open_hold[1], 1 << 62))
    out = []
    for i, s in enumerate(segments):
        if i in ended:  # it ended early (a phase lock that had settled)
            s = s.model_copy(update={"samples": ended[i]})
        if i in holds or s.step in levels:
            h = tuple(holds.get(i, ()))
            s = s.model_copy(update={"holds": h, "levels": tuple(levels.get(s.step, ())),
                                     "samples": s.samples + sum(n for _, n in h)})
        out.append(s)
    return out
