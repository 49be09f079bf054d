"""The records of one decompressed MCAP chunk, with the messages of unwanted channels skipped
unread.

A run's log is mostly ``/signals`` (16 of a block's 19 messages), which the analysis never
reads, and mcap's ``breakup_chunk`` makes a Python object of every record: about 0.35 s of
the 0.6 s it takes to read a 336 s sweep's log. Here a loop walks the chunk's record
framing (an opcode byte and a little-endian u64 length per record, then the record; a
Message record starts with its u16 channel id; https://mcap.dev/spec), and only the wanted
messages, and the Schema and Channel records, become the library's record objects (Schema and
Channel read by the library itself; a Message's fixed fields as its own ``Message.read``
lays them out). A record that runs past the chunk's end, or a Schema or Channel record that
does not read (a topic that is not UTF-8), is damage: the records before it are given, then
:class:`~analysis.logformat.LogError`.
"""

from __future__ import annotations

import io
import struct
from collections.abc import Callable, Iterator

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Message, Schema

from analysis.logformat import LogError

_MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time


def chunk_records(data: bytes, wanted: Callable[[int], bool],
                  where: list | None = None) -> Iterator:
    """The Schema and Channel records of the chunk's ``data``, and its Message records whose
    channel id ``wanted`` accepts (asked as each message comes, so a Channel record given
    earlier counts), in the chunk's order. With ``where`` (a list of one item), each Message
    given has its data's place in ``data`` (first byte, length) put in ``where[0]`` first."""
    table, damaged = _scan(data)
    for op, start, length, channel in table:
        if op == Opcode.MESSAGE:
            if wanted(channel):
                _, sequence, log_time, publish_time = _MESSAGE_HEAD.unpack_from(data, start)
                if where is not None:
                    where[0] = (start + 22, length - 22)
                yield Message(channel_id=channel, log_time=log_time,
                              data=data[start + 22:start + length],
                              publish_time=publish_time, sequence=sequence)
        elif op in (Opcode.SCHEMA, Opcode.CHANNEL):
            kind = Schema if op == Opcode.SCHEMA else Channel
            try:
                rec = kind.read(ReadDataStream(io.BytesIO(data[start:start + length])))
            except (ValueError, EOFError, struct.error) as exc:  # UnicodeDecodeError among them
                raise LogError(f"a chunk's {kind.__name__} record at byte {start - 9} does "
                               f"not read ({type(exc).__name__}: {exc})") from None
            yield rec
    if damaged is not None:
        raise LogError(f"a chunk's record at byte {damaged} runs past the chunk's end")


_RECORD_HEAD = struct.Struct("<BQ")  # opcode, length
_MESSAGE = int(Opcode.MESSAGE)


def _scan(data: bytes) -> tuple[list[tuple[int, int, int, int]], int | None]:
    """One row per whole record (opcode, first byte of its content, its length, a Message's
    channel id or -1), and where the record after them starts if it is cut off or too short
    for a Message (else None). A walk in Python: a chunk holds about a hundred records, and
    this costs 50 ms for a 336 s log, where loading a compiled walk cost 0.3 s of import."""
    rows = []
    pos, size = 0, len(data)
    head = _RECORD_HEAD.unpack_from
    while pos < size:
        if pos + 9 > size:
            return rows, pos
        op, length = head(data, pos)
        start = pos + 9
        if length > size - start or (op == _MESSAGE and length < 22):
            return rows, pos
        rows.append((op, start, length,
                     data[start] | (data[start + 1] << 8) if op == _MESSAGE else -1))
        pos = start + length
    return rows, None
