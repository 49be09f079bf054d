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
import orjson
from mcap.exceptions import McapError
from mcap.records import Attachment, Channel, Message, Metadata

from analysis.log_messages import LogMessages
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
    decode_block,
    decode_drive,
    metadata_digest,
    parse_channels,
)
from analysis.logstream import MAGIC, Ends, open_log, records

__all__ = ["LogError", "Recording", "read"]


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
    index : (N,) sample index of each column (gaps show where samples were lost)
    data : (C, N) float64, SI units
    flags : (B, C) uint8 per raw block, with ``block_index`` (B,) their first samples
    drive_index, drive : (M,) drive samples (volts) and their indices
    control, response, events : lists of dicts as logged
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
    index: np.ndarray
    data: np.ndarray
    block_index: np.ndarray
    flags: np.ndarray
    drive_index: np.ndarray
    drive: np.ndarray
    control: list[dict]
    response: list[dict]
    events: list[dict]
    segments: list[SegmentEvent]
    outcome: str
    complete: bool
    problems: list[str] = field(default_factory=list)
    attachments: dict[str, bytes] = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        return float(self.index[-1] + 1) / self.sample_rate_hz if self.index.size else 0.0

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
        lo = int(np.searchsorted(self.index, first, side="left"))
        hi = int(np.searchsorted(self.index, last, side="left"))
        return slice(lo, hi)


def _decode(value: str):
    try:
        return json.loads(value)
    except (ValueError, TypeError):
        return value


def read(path: str | Path, *, samples: bool = True) -> Recording:
    """Load a run log. Reads crashed (truncated) logs as far as they are intact. With
    ``samples=False`` the samples (``/raw``, ``/drive``) are skipped unread: the metadata, the
    events and the control and response records only (``rig info``: a third of the time)."""
    path = str(path)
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
        messages: dict[str, list[bytes]] = {
            t: [] for t in ((TOPIC_RAW, TOPIC_DRIVE) if samples else ()) + tuple(JSON_TOPICS)}
        problems: list[str] = []
        try:
            # the channels of /signals (most of the records, plotted and never read) are
            # skipped unread
            for rec in records(fh, ends, lambda cid: channels.get(cid, "") in messages):
                if isinstance(rec, Message):
                    box = messages.get(channels.get(rec.channel_id, ""))
                    if box is not None:
                        box.append(rec.data)
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec.topic
                elif isinstance(rec, Metadata):
                    raw_meta.setdefault(rec.name, dict(rec.metadata))
                elif isinstance(rec, Attachment):
                    attachments[rec.name] = bytes(rec.data)
        except (McapError, EOFError, struct.error, ValueError, OSError, MemoryError) as exc:
            blocks = len(messages.get(TOPIC_RAW, ()))
            problems.append(f"the log ends early or is damaged after {blocks} blocks "
                            f"({type(exc).__name__}: {exc}); everything before is kept")
        except Exception as exc:  # noqa: BLE001 - the stream reader fails in many ways on damage
            problems.append(f"the log is damaged after {len(messages.get(TOPIC_RAW, ()))} blocks "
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
    index, data, bidx, flags = _raw(proto, messages.get(TOPIC_RAW, []), len(names), problems)
    didx, dval = _drive(proto, messages.get(TOPIC_DRIVE, []), problems)
    decoded = {t: _jsonl(messages[t], t, problems) for t in JSON_TOPICS}
    segments = _segments(decoded[TOPIC_EVENTS], problems)
    complete = end is not None and ends.data_end and ends.footer
    outcome = end.outcome if end is not None else "crashed"
    if end is None:
        problems.insert(0, f"no end record: the run crashed (or is still being written); "
                        f"{index.size / rate:.1f} s of data are readable")
    elif not complete:
        problems.insert(0, "the end record is there but the file's index and summary are cut "
                        "off (the run was killed while its log was being finished): rig recover "
                        "LOG makes a complete copy")
    if end is not None and end.metadata_digest and \
            end.metadata_digest != metadata_digest(raw_meta):
        problems.append("the metadata records differ from those the run wrote (their digest "
                        "in the end record does not match): the log was changed after the run")
    metadata = {name: {k: _decode(v) for k, v in rec.items()} for name, rec in raw_meta.items()}
    return Recording(path, metadata, run, chans, specimen, plan, end, rate, names, index, data,
                     bidx, flags, didx, dval, decoded[TOPIC_CONTROL], decoded[TOPIC_RESPONSE],
                     decoded[TOPIC_EVENTS], segments, outcome, complete, problems, attachments)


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


def _raw(proto, raw: list[bytes], channels: int, problems: list[str]):
    if not raw:
        return (np.zeros(0, np.int64), np.zeros((channels, 0)), np.zeros(0, np.int64),
                np.zeros((0, channels), np.uint8))
    blocks = []
    total = 0
    for i, msg in enumerate(raw):
        try:
            first, n, fl, vals = decode_block(proto, msg)
            c = fl.size
        except ValueError:
            problems.append(f"raw block {i} is damaged; it and those after it are left out")
            break
        if c != channels:
            problems.append(f"raw block {i} has {c} channels, expected {channels}; left out")
            break
        if blocks and first < blocks[-1][0] + blocks[-1][1]:
            problems.append(f"raw block {i} starts at sample {first}, before the end of the "
                            "block before it: it and those after it are left out")
            break
        blocks.append((first, n, fl, vals))
        total += n
    index = np.empty(total, np.int64)
    data = np.empty((channels, total))
    bidx = np.empty(len(blocks), np.int64)
    flags = np.empty((len(blocks), channels), np.uint8)
    pos = 0
    for j, (first, n, fl, vals) in enumerate(blocks):
        index[pos:pos + n] = np.arange(first, first + n)
        data[:, pos:pos + n] = vals
        bidx[j] = first
        flags[j] = fl
        pos += n
    return index, data, bidx, flags


def _drive(proto, drive: list[bytes], problems: list[str]):
    idx, vals = [], []
    for i, msg in enumerate(drive):
        try:
            first, v = decode_drive(proto, msg)
            n = v.size
        except ValueError:
            problems.append(f"drive block {i} is damaged; it and those after it are left out")
            break
        idx.append(np.arange(first, first + n))
        vals.append(v.astype(np.float64))
    if not idx:
        return np.zeros(0, np.int64), np.zeros(0)
    return np.concatenate(idx), np.concatenate(vals)


def _jsonl(msgs: list[bytes], topic: str, problems: list[str]) -> list[dict]:
    out = []
    for i, m in enumerate(msgs):
        try:  # orjson: a third of json's time; json reads the NaN an older writer wrote
            value = orjson.loads(m)
        except orjson.JSONDecodeError:
            try:
                value = json.loads(m)
            except (ValueError, RecursionError):
                value = None
        if isinstance(value, dict):
            out.append(value)
        else:
            problems.append(f"{topic} message {i} is not a JSON object; left out")
    return out
