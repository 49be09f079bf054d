"""The samples of a run log (``/raw`` and ``/drive``), held in memory or read from the file by
the piece.

A 3336 s run's samples take 340 MB as arrays (and their messages as much again while they are
decoded), so a reader that loads them whole needs memory in proportion to the log. A
:class:`SampleStore` gives the same samples either way:

- :meth:`SampleStore.loaded`: the arrays, decoded as the log was read;
- :meth:`SampleStore.on_file`: where each block lies (its chunk in the file, its first sample
  and its length, read from the messages' first fields while the log was walked); a range of
  columns is decoded from its chunks when it is asked for, so memory follows the range.

Columns are the samples in the order they were logged; ``index`` gives each one's sample index
(a gap shows where samples were lost). :meth:`span` turns sample indices into columns without
reading anything.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from analysis.logformat import LogError, decode_block, decode_drive
from analysis.logstream import chunk_data, open_log


def message_head(msg: bytes) -> tuple[int, int, int]:
    """(first index, samples, count of field 3) of a ``RawBlock`` or ``DriveBlock`` message,
    from its protobuf framing alone (fields 1 and 2 are varints; 3 is the channels, or the
    packed volts); ``ValueError`` where the framing is broken."""
    first = n = repeats = 0
    pos, size = 0, len(msg)
    while pos < size:
        tag, pos = _varint(msg, pos)
        field, wire = tag >> 3, tag & 7
        if wire == 0:
            value, pos = _varint(msg, pos)
            if field == 1:
                first = value
            elif field == 2:
                n = value
        elif wire == 2:
            length, pos = _varint(msg, pos)
            pos += length
            repeats += field == 3
        elif wire in (1, 5):
            pos += 8 if wire == 1 else 4
        else:
            raise ValueError(f"wire type {wire} at byte {pos}")
    if pos != size:
        raise ValueError("a field runs past the message's end")
    return first, n, repeats


def _varint(msg: bytes, pos: int) -> tuple[int, int]:
    value = shift = 0
    while True:
        if pos >= len(msg) or shift > 63:
            raise ValueError("a varint runs past the message's end")
        b = msg[pos]
        pos += 1
        value |= (b & 0x7F) << shift
        if b < 0x80:
            return value, pos
        shift += 7


def assembled(blocks: list, channels: int):
    """(index, data, block_index, flags) of decoded raw blocks ``(first, n, flags, values)``,
    laid end to end."""
    total = sum(n for _, n, _, _ in blocks)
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


def drive_of(blocks: list) -> tuple[np.ndarray, np.ndarray]:
    """(drive index, volts as float64) of decoded drive blocks ``(first, volts)``."""
    if not blocks:
        return np.zeros(0, np.int64), np.zeros(0)
    return (np.concatenate([np.arange(f, f + v.size) for f, v in blocks]),
            np.concatenate([v.astype(np.float64) for _, v in blocks]))


@dataclass
class BlockTable:
    """Where each logged block lies: its first sample index, its samples, its chunk (the row
    of ``chunks``, as (first byte, length) in the file), and its message's first byte and
    length in that chunk's decompressed records (``offset``, ``size``): a chunk read again
    is sliced there, not walked record by record."""

    first: np.ndarray
    count: np.ndarray
    chunk: np.ndarray
    offset: np.ndarray
    size: np.ndarray
    chunks: np.ndarray
    channel_id: int

    @property
    def columns(self) -> int:
        return int(self.count.sum())


class SampleStore:
    """The run's samples: ``channels`` rows; see the module's text."""

    def __init__(self, channels: int, *, index=None, data=None, block_index=None, flags=None,
                 drive_index=None, drive=None, path: str = "", raw: BlockTable | None = None,
                 drives: BlockTable | None = None, proto=None) -> None:
        self.channels = channels
        self.path, self._raw, self._drives, self._proto = path, raw, drives, proto
        self._arrays = None if raw is not None else (index, data, block_index, flags)
        self._drive = None if drives is not None else (drive_index, drive)
        if raw is not None:
            self._starts = np.concatenate([[0], np.cumsum(raw.count)])
        self._cached: tuple[tuple[int, int] | None, bytes] = (None, b"")

    @classmethod
    def loaded(cls, channels: int, index, data, block_index, flags, drive_index, drive):
        return cls(channels, index=index, data=data, block_index=block_index, flags=flags,
                   drive_index=drive_index, drive=drive)

    @classmethod
    def on_file(cls, channels: int, path: str, raw: BlockTable, drives: BlockTable, proto):
        return cls(channels, path=path, raw=raw, drives=drives, proto=proto)

    @property
    def on_demand(self) -> bool:
        return self._raw is not None

    @property
    def columns(self) -> int:
        return self._raw.columns if self._raw is not None else int(self._arrays[0].size)

    @property
    def end_index(self) -> int:
        """One past the last column's sample index (0 with no samples)."""
        if self._raw is None:
            index = self._arrays[0]
            return int(index[-1]) + 1 if index.size else 0
        t = self._raw
        return int(t.first[-1] + t.count[-1]) if t.first.size else 0

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(index, data, block_index, flags), all of them (decoded once, then kept)."""
        if self._arrays is None:
            self._arrays = self._decode_all()
        return self._arrays

    def drive_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(drive index, volts), all of them (decoded once, then kept)."""
        if self._drive is None:
            t = self._drives
            self._drive = drive_of(self._blocks(t, 0, t.first.size, decode_drive))
        return self._drive

    def span(self, first: int, last: int) -> tuple[int, int]:
        """The columns whose sample index lies in [first, last)."""
        return self._before(first), self._before(last)

    def _before(self, x: int) -> int:
        """How many columns have a sample index below ``x``."""
        if self._raw is None:
            return int(np.searchsorted(self._arrays[0], x, side="left"))
        t = self._raw
        b = int(np.searchsorted(t.first, x, side="right")) - 1
        if b < 0:
            return 0
        return int(self._starts[b] + min(max(x - int(t.first[b]), 0), int(t.count[b])))

    def read(self, c0: int, c1: int) -> tuple[np.ndarray, np.ndarray]:
        """(index (n,), data (channels, n)) of columns [c0, c1)."""
        c0, c1 = max(c0, 0), min(c1, self.columns)
        if c1 <= c0:
            return np.zeros(0, np.int64), np.zeros((self.channels, 0))
        if self._arrays is not None:
            return self._arrays[0][c0:c1], self._arrays[1][:, c0:c1]
        b0 = int(np.searchsorted(self._starts, c0, side="right")) - 1
        b1 = int(np.searchsorted(self._starts, c1, side="left"))
        index = np.empty(c1 - c0, np.int64)
        data = np.empty((self.channels, c1 - c0))
        for k, (first, _, _, vals) in enumerate(self._blocks(self._raw, b0, b1, self._block)):
            s = int(self._starts[b0 + k])
            lo, hi = max(c0, s), min(c1, s + vals.shape[1])
            index[lo - c0:hi - c0] = np.arange(first + lo - s, first + hi - s)
            data[:, lo - c0:hi - c0] = vals[:, lo - s:hi - s]
        return index, data

    def drive_at(self, drive_index: np.ndarray) -> np.ndarray:
        """The logged drive (V) at each of these (increasing) drive indices; 0 where none was
        logged."""
        drive_index = np.asarray(drive_index, np.int64)
        if drive_index.size == 0:
            return np.zeros(0)
        if self._drive is not None:
            didx, vals = self._drive
        else:
            t = self._drives
            b0 = max(int(np.searchsorted(t.first, drive_index[0], side="right")) - 1, 0)
            b1 = int(np.searchsorted(t.first, drive_index[-1], side="right"))
            didx, vals = drive_of(self._blocks(t, b0, b1, decode_drive))
        if didx.size == 0:
            return np.zeros(drive_index.size)
        pos = np.minimum(np.searchsorted(didx, drive_index), didx.size - 1)
        return np.where(didx[pos] == drive_index, vals[pos], 0.0)

    def _block(self, proto, msg):
        first, n, fl, vals = decode_block(proto, msg)
        if fl.size != self.channels:
            raise ValueError(f"{fl.size} channels, expected {self.channels}")
        return first, n, fl, vals

    def _blocks(self, table: BlockTable, b0: int, b1: int, decode: Callable) -> list:
        """The decoded blocks b0 .. b1 - 1 of ``table``, each sliced from its chunk's records
        where the log's walk found it."""
        out = []
        with open_log(self.path) as fh:
            for b in range(b0, b1):
                try:
                    data = self._chunk(fh, table, int(table.chunk[b]))
                except LogError as exc:  # the file changed since it was walked
                    raise LogError(f"{self.path}: {exc}") from None
                at = int(table.offset[b])
                try:
                    out.append(decode(self._proto, data[at:at + int(table.size[b])]))
                except (ValueError, IndexError) as exc:
                    raise LogError(f"{self.path}: logged block {b} does not decode "
                                   f"({exc})") from None
        return out

    def _chunk(self, fh, table: BlockTable, c: int) -> bytes:
        """The decompressed records of chunk ``c`` of ``table`` (the last one kept for the
        next block and the next call)."""
        key = (id(table), c)
        if self._cached[0] != key:
            self._cached = (key, chunk_data(fh, (int(table.chunks[c, 0]),
                                                 int(table.chunks[c, 1]))))
        return self._cached[1]

    def _decode_all(self):
        t = self._raw
        return assembled(self._blocks(t, 0, t.first.size, self._block), self.channels)
