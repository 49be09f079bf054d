"""Reading run logs (MCAP, written by ``rig.recorder``) into arrays with their metadata.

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
from mcap.stream_reader import StreamReader

HEADER = struct.Struct("<QIBB")
ENC_INT32, ENC_FLOAT32, ENC_FLOAT64 = 1, 2, 3
_DTYPES = {ENC_INT32: "<i4", ENC_FLOAT32: "<f4", ENC_FLOAT64: "<f8"}


class LogError(ValueError):
    """Not a run log, or damaged before anything useful."""


@dataclass
class Recording:
    """One run, as far as the log goes.

    Attributes
    ----------
    path, metadata : metadata records by name (values JSON-decoded where they are JSON)
    sample_rate_hz : the actual rate the run used
    channels : names in row order of ``data``
    index : (N,) sample index of each column (gaps show where samples were lost)
    data : (C, N) float64, SI units
    flags : (B, C) uint8 per raw block, with ``block_index`` (B,) their first samples
    drive_index, drive : (M,) drive samples (volts) and their indices
    control, response, events : lists of dicts as logged
    outcome : "completed", "aborted", "interrupted", "error" or "crashed" (no end record)
    complete : the end record is there
    problems : what the reader found wrong (truncation, damage)
    attachments : name -> bytes
    """

    path: str
    metadata: dict[str, dict[str, Any]]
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
    outcome: str
    complete: bool
    problems: list[str] = field(default_factory=list)
    attachments: dict[str, bytes] = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        return float(self.index[-1] + 1) / self.sample_rate_hz if self.index.size else 0.0

    @property
    def end(self) -> dict[str, Any]:
        return self.metadata.get("end", {})

    def channel(self, name: str) -> np.ndarray:
        return self.data[self.channels.index(name)]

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


def read(path: str | Path) -> Recording:
    """Load a run log. Reads crashed (truncated) logs as far as they are intact."""
    path = str(path)
    try:
        fh = open(path, "rb")  # noqa: SIM115
    except OSError as exc:
        raise LogError(f"{path}: cannot open: {exc.strerror}") from None
    with fh:
        head = fh.read(8)
        if head[:5] != b"\x89MCAP":
            raise LogError(f"{path}: not an MCAP file (no MCAP magic at the start)")
        fh.seek(0)
        channels: dict[int, str] = {}
        metadata: dict[str, dict] = {}
        attachments: dict[str, bytes] = {}
        raw: list[bytes] = []
        drive: list[bytes] = []
        jsons: dict[str, list[bytes]] = {"/control": [], "/response": [], "/events": []}
        problems: list[str] = []
        try:
            for rec in StreamReader(fh, record_size_limit=1 << 30).records:
                if isinstance(rec, Message):
                    topic = channels.get(rec.channel_id)
                    if topic == "/raw":
                        raw.append(rec.data)
                    elif topic == "/drive":
                        drive.append(rec.data)
                    elif topic in jsons:
                        jsons[topic].append(rec.data)
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec.topic
                elif isinstance(rec, Metadata):
                    metadata[rec.name] = {k: _decode(v) for k, v in rec.metadata.items()}
                elif isinstance(rec, Attachment):
                    attachments[rec.name] = bytes(rec.data)
        except (McapError, EOFError, struct.error, ValueError, OSError, MemoryError) as exc:
            problems.append(f"the log ends early or is damaged after {len(raw)} blocks "
                            f"({type(exc).__name__}: {exc}); everything before is kept")
        except Exception as exc:  # the stream reader can fail in many ways on damage
            problems.append(f"the log is damaged after {len(raw)} blocks "
                            f"({type(exc).__name__}); everything before is kept")
    if "run" not in metadata or "channels" not in metadata:
        raise LogError(f"{path}: not a run log of this software (no 'run' and 'channels' "
                       f"metadata)" + (f"; {problems[0]}" if problems else ""))
    run = metadata["run"]
    try:
        rate = float(run["sample_rate_hz"])
        names = list(metadata["channels"].keys())
        res = np.array([float(metadata["channels"][n]["resolution"]) for n in names])
        if not (rate > 0 and names):
            raise ValueError("no rate or no channels")
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise LogError(f"{path}: the log's run or channel metadata is damaged "
                       f"({type(exc).__name__}: {exc})") from None
    index, data, bidx, flags = _raw(raw, len(names), res, problems)
    didx, dval = _drive(drive, problems)
    decoded = {k: _jsonl(v, k, problems) for k, v in jsons.items()}
    complete = "end" in metadata
    outcome = str(metadata["end"].get("outcome", "unknown")) if complete else "crashed"
    if not complete:
        problems.insert(0, f"no end record: the run crashed (or is still being written); "
                        f"{index.size / rate:.1f} s of data are readable")
    return Recording(path, metadata, rate, names, index, data, bidx, flags, didx, dval,
                     decoded["/control"], decoded["/response"], decoded["/events"], outcome,
                     complete, problems, attachments)


def _raw(raw: list[bytes], channels: int, res: np.ndarray, problems: list[str]):
    if not raw:
        return (np.zeros(0, np.int64), np.zeros((channels, 0)), np.zeros(0, np.int64),
                np.zeros((0, channels), np.uint8))
    blocks = []
    total = 0
    for i, msg in enumerate(raw):
        try:
            first, n, c, enc = HEADER.unpack_from(msg)
            fl = np.frombuffer(msg, np.uint8, c, HEADER.size)
            vals = np.frombuffer(msg, _DTYPES[enc], c * n, HEADER.size + c).reshape(c, n)
        except (struct.error, KeyError, ValueError):
            problems.append(f"raw block {i} is damaged; it and those after it are left out")
            break
        if c != channels:
            problems.append(f"raw block {i} has {c} channels, expected {channels}; left out")
            break
        blocks.append((first, n, enc, fl, vals))
        total += n
    index = np.empty(total, np.int64)
    data = np.empty((channels, total))
    bidx = np.empty(len(blocks), np.int64)
    flags = np.empty((len(blocks), channels), np.uint8)
    pos = 0
    for j, (first, n, enc, fl, vals) in enumerate(blocks):
        index[pos:pos + n] = np.arange(first, first + n)
        data[:, pos:pos + n] = vals * res[:, None] if enc == ENC_INT32 else vals
        bidx[j] = first
        flags[j] = fl
        pos += n
    return index, data, bidx, flags


def _drive(drive: list[bytes], problems: list[str]):
    idx, vals = [], []
    for i, msg in enumerate(drive):
        try:
            first, n, _c, enc = HEADER.unpack_from(msg)
            v = np.frombuffer(msg, _DTYPES[enc], n, HEADER.size + 1)
        except (struct.error, KeyError, ValueError):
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
        try:
            out.append(json.loads(m))
        except ValueError:
            problems.append(f"{topic} message {i} is not valid JSON; left out")
    return out
