"""analysis.chunk_records against the mcap library's own chunk splitting (breakup_chunk), on
chunks the library's writer made, and on damaged chunks."""

from __future__ import annotations

import io

import pytest
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType, Writer

from analysis.chunk_records import chunk_records
from analysis.logformat import LogError


def library_chunks():
    """Chunks of three channels (two with a schema), messages interleaved, made by mcap."""
    out = io.BytesIO()
    w = Writer(out, chunk_size=2000, compression=CompressionType.NONE)
    w.start()
    schema = w.register_schema("s", "jsonschema", b"{}")
    ids = [w.register_channel(t, "json", schema if t != "/c" else 0) for t in ("/a", "/b", "/c")]
    for k in range(300):
        cid = ids[k % 3]
        w.add_message(cid, log_time=10 * k, publish_time=10 * k + 1, sequence=k,
                      data=b'{"k": %d}' % k * (1 + k % 7))
    w.finish()
    out.seek(0)
    return [r for r in StreamReader(out, emit_chunks=True).records if isinstance(r, Chunk)]


def test_every_record_as_the_library_splits_it():
    chunks = library_chunks()
    assert len(chunks) > 5
    for chunk in chunks:
        assert list(chunk_records(chunk.data, lambda cid: True)) == breakup_chunk(chunk)


def test_unwanted_messages_are_left_out_and_the_rest_kept_in_order():
    for chunk in library_chunks():
        asked = []

        def wanted(cid, asked=asked):
            asked.append(cid)
            return cid != 2

        got = list(chunk_records(chunk.data, wanted))
        want = [r for r in breakup_chunk(chunk)
                if not (isinstance(r, Message) and r.channel_id == 2)]
        assert got == want
        assert asked == [r.channel_id for r in breakup_chunk(chunk) if isinstance(r, Message)]


def test_where_gives_each_messages_place_in_the_chunk():
    # what the on-demand sample store slices a chunk read again by; against the library's
    # own split of the chunk (the data is not found by searching: messages repeat)
    for chunk in library_chunks():
        where = [None]
        places = []
        for rec in chunk_records(chunk.data, lambda cid: cid != 2, where):
            if isinstance(rec, Message):
                places.append(where[0])
        messages = [r for r in breakup_chunk(chunk)
                    if isinstance(r, Message) and r.channel_id != 2]
        assert len(places) == len(messages) > 0
        for (first, length), m in zip(places, messages, strict=True):
            assert chunk.data[first:first + length] == m.data
        ends = [first + length for first, length in places]
        assert ends == sorted(ends) and len(set(ends)) == len(ends)


@pytest.mark.parametrize("damage", ["cut", "long", "short message"])
def test_a_damaged_chunk_gives_its_records_up_to_the_damage_then_an_error(damage):
    chunk = max(library_chunks(), key=lambda c: len(c.data))
    data = bytearray(chunk.data)
    whole = breakup_chunk(chunk)
    # the last record's header: walk the framing as the spec lays it out
    pos, starts = 0, []
    while pos < len(data):
        starts.append(pos)
        pos += 9 + int.from_bytes(data[pos + 1:pos + 9], "little")
    last = starts[-1]
    if damage == "cut":
        data = data[:-3]
    elif damage == "long":
        data[last + 1:last + 9] = (2**64 - 1).to_bytes(8, "little")  # a negative int64 too
    else:
        data[last] = 0x05  # a Message record 5 bytes long
        data[last + 1:last + 9] = (5).to_bytes(8, "little")
        data = data[:last + 14]
    got = []
    with pytest.raises(LogError, match=f"record at byte {last} runs past"):
        for rec in chunk_records(bytes(data), lambda cid: True):
            got.append(rec)
    assert got == whole[:len(starts) - 1]


def test_the_log_reader_leaves_the_index_records_out_and_every_other_in():
    """analysis.logstream.records against the library's own stream reader on a file of its
    writer: the same records, in order, less the Message and Chunk Index records."""
    from mcap.records import ChunkIndex, MessageIndex

    from analysis.logstream import records

    out = io.BytesIO()
    w = Writer(out, chunk_size=2000, compression=CompressionType.ZSTD)
    w.start()
    ids = [w.register_channel(t, "json", 0) for t in ("/a", "/b")]
    for k in range(200):
        w.add_message(ids[k % 2], log_time=k, publish_time=k, sequence=k, data=b"x" * (k % 9))
    w.add_metadata("run", {"k": "v"})
    w.finish()
    every = list(StreamReader(io.BytesIO(out.getvalue())).records)
    indexes = [r for r in every if isinstance(r, (MessageIndex, ChunkIndex))]
    assert len(indexes) > 10
    assert list(records(io.BytesIO(out.getvalue()))) == [
        r for r in every if not isinstance(r, (MessageIndex, ChunkIndex))]
