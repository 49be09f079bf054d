"""The records of one decompressed MCAP chunk, with the messages of unwanted channels skipped
unread.

A run's log is mostly ``/signals`` (16 of a block's 19 messages), which the analysis never
reads, and mcap's ``breakup_chunk`` makes a Python object of every record: about 0.35 s of
the 0.6 s it takes to read a 336 s sweep's log. Here a compiled loop walks the chunk's record
framing (an opcode byte and a little-endian u64 length per record, then the record; a
Message record starts with its u16 channel id; https://mcap.dev/spec), and only the wanted
messages, and the Schema and Channel records, become the library's record objects (Schema and
Channel read by the library itself; a Message's fixed fields as its own ``Message.read``
lays them out). A record that runs past the chunk's end is damage: the records before it are
given, then :class:`~analysis.logformat.LogError`.
"""

from __future__ import annotations

import io
import struct
from collections.abc import Callable, Iterator

import numba
import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Message, Schema

from analysis.logformat import LogError

_MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time


def chunk_records(data: bytes, wanted: Callable[[int], bool]) -> Iterator:
    """The Schema and Channel records of the chunk's ``data``, and its Message records whose
    channel id ``wanted`` accepts (asked as each message comes, so a Channel record given
    earlier counts), in the chunk's order."""
    table, count, damaged = _scan(np.frombuffer(data, np.uint8))
    for op, start, length, channel in table[:count].tolist():
        if op == Opcode.MESSAGE:
            if wanted(channel):
                _, sequence, log_time, publish_time = _MESSAGE_HEAD.unpack_from(data, start)
                yield Message(channel_id=channel, log_time=log_time,
                              data=data[start + 22:start + length],
                              publish_time=publish_time, sequence=sequence)
        elif op in (Opcode.SCHEMA, Opcode.CHANNEL):
            stream = ReadDataStream(io.BytesIO(data[start:start + length]))
            yield (Schema if op == Opcode.SCHEMA else Channel).read(stream)
    if damaged:
        raise LogError(f"a chunk's record at byte {table[count, 1]} runs past the chunk's end")


@numba.njit(cache=True)
def _scan(buf):  # pragma: no cover - compiled
    """One row per record (opcode, first byte of its content, its length, a Message's channel
    id or -1), the number of whole records, and 1 if the record after them is cut off or too
    short for a Message (its start in the row after the last), else 0. Two walks: the table
    is sized to the records found, not to the most a chunk could hold."""
    size = buf.shape[0]
    count = 0
    damaged = 0
    pos = 0
    while pos < size:  # count
        length = _length(buf, pos)
        if length < 0 or (buf[pos] == 5 and length < 22):
            damaged = 1
            break
        count += 1
        pos += 9 + length
    table = np.empty((count + 1, 4), np.int64)
    table[count, 1] = pos
    pos = 0
    for k in range(count):  # fill
        length = _length(buf, pos)
        start = pos + 9
        op = buf[pos]
        table[k, 0] = op
        table[k, 1] = start
        table[k, 2] = length
        table[k, 3] = np.int64(buf[start]) | (np.int64(buf[start + 1]) << 8) if op == 5 else -1
        pos = start + length
    return table, count, damaged


@numba.njit(cache=True, inline="always")
def _length(buf, pos):  # pragma: no cover - compiled
    """The length of the record at ``pos`` (little-endian u64 after its opcode), or -1 where
    its header or its content would run past the end."""
    size = buf.shape[0]
    if pos + 9 > size:
        return np.int64(-1)
    length = np.int64(0)
    for b in range(8):
        length |= np.int64(buf[pos + 1 + b]) << (8 * b)
    if length < 0 or length > size - pos - 9:
        return np.int64(-1)
    return length
