"""Reading an untrusted MCAP file record by record, with every size bounded.

The mcap library's stream reader would decompress a chunk into whatever size the chunk (or its
zstd frame) declares: a 99 KB file can ask for gigabytes. Here chunks are taken whole from the
stream reader and decompressed by us into at most :data:`MAX_CHUNK_BYTES` (and never more than
the chunk record declares), then split into records by the library, or, where only some
channels' messages are wanted (the analysis's reader), by :mod:`analysis.chunk_records`. A
folder, a pipe or a device is refused before it is opened (opening a FIFO would wait for a
writer forever).
"""

from __future__ import annotations

import io
import os
import stat
from collections.abc import Callable, Iterator
from dataclasses import replace

import zstandard
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Chunk, DataEnd, Footer, Message
from mcap.stream_reader import StreamReader, breakup_chunk

from analysis.chunk_records import chunk_records
from analysis.logformat import LogError

#: The largest record read from the file, bytes.
MAX_RECORD_BYTES = 256 << 20
#: The largest chunk after decompression, bytes (the writer closes a chunk every 0.25 s of
#: rig time: a few tens of kilobytes).
MAX_CHUNK_BYTES = 64 << 20
MAGIC = b"\x89MCAP"


def open_log(path: str):
    """Open a regular file for reading; :class:`LogError` for anything else."""
    try:
        st = os.stat(path)
    except OSError as exc:
        raise LogError(f"{path}: cannot open: {exc.strerror}") from None
    if stat.S_ISDIR(st.st_mode):
        raise LogError(f"{path}: a folder, not a log")
    if not stat.S_ISREG(st.st_mode):
        raise LogError(f"{path}: not a regular file (a pipe or a device): refused")
    try:
        return open(path, "rb")  # noqa: SIM115 - the caller closes it
    except OSError as exc:
        raise LogError(f"{path}: cannot open: {exc.strerror}") from None


class Ends:
    """What the stream showed of the file's end: the data section's end and the footer."""

    def __init__(self) -> None:
        self.data_end = False
        self.footer = False


class _IndexSkippingReader(StreamReader):
    """The library's stream reader with the index records skipped unread, as it skips the
    record types it does not know: a Message Index for each chunk and channel (16 bytes a
    message) and a Chunk Index for each chunk. Nothing here reads them (they serve readers
    that seek), and parsing them was a fifth of loading a log. It overrides the reader's
    per-record method (the same from mcap 1.5 on); were that renamed, they would only be
    parsed again (a test sees it)."""

    #: where the last Chunk record's content began in the file, and its length
    chunk_at: tuple[int, int] = (0, 0)

    def __init__(self, fh, **kwargs) -> None:
        super().__init__(fh, **kwargs)
        self._fh = fh

    def _read_record(self, opcode: int, length: int):
        if opcode in _INDEXES:
            self._stream.read(length)
            return None
        if opcode == Opcode.CHUNK:
            self.chunk_at = (self._fh.tell(), length)
        return super()._read_record(opcode, length)


_INDEXES = (Opcode.MESSAGE_INDEX, Opcode.CHUNK_INDEX)


def records(fh, ends: Ends | None = None,
            wanted: Callable[[int], bool] | None = None,
            chunks: list[tuple[int, int]] | None = None, where: list | None = None
            ) -> Iterator:
    """The records of an MCAP stream, chunks opened (boundedly), index records left out.
    With ``wanted``, a chunk's Message records whose channel id it refuses are skipped
    unread (:mod:`analysis.chunk_records`). With ``chunks``, each Chunk record's place in the
    file (its content's first byte and its length, for :func:`chunk_data`) is appended
    to it before its records are given, and (-1, 0) before a message outside any chunk; with
    ``where`` too, a wanted message's place in its chunk's data (``chunk_records``).
    Raises the library's errors, ``EOFError`` or :class:`LogError` where the file is
    damaged."""
    ends = ends or Ends()
    reader = _IndexSkippingReader(fh, emit_chunks=True, record_size_limit=MAX_RECORD_BYTES)
    for rec in reader.records:
        if isinstance(rec, Chunk):
            if chunks is not None:
                chunks.append(reader.chunk_at)
            if wanted is None:
                yield from breakup_chunk(_opened(rec))
            else:
                yield from chunk_records(_opened(rec).data, wanted, where)
        else:
            if chunks is not None and isinstance(rec, Message):
                chunks.append((-1, 0))  # a message outside any chunk: it has no chunk to name
                if where is not None:
                    where[0] = (-1, 0)
            if isinstance(rec, DataEnd):
                ends.data_end = True
            elif isinstance(rec, Footer):
                ends.footer = True
            yield rec


def chunk_data(fh, at: tuple[int, int]) -> bytes:
    """The records of the chunk whose content lies at ``at`` (as :func:`records` found it) in
    the open file ``fh``, read again and decompressed."""
    offset, length = at
    fh.seek(offset)
    content = fh.read(length)
    if len(content) != length:
        raise LogError(f"the chunk at byte {offset} is cut off")
    return _opened(Chunk.read(ReadDataStream(io.BytesIO(content)))).data


def _opened(chunk: Chunk) -> Chunk:
    size = chunk.uncompressed_size
    if size > MAX_CHUNK_BYTES:
        raise LogError(f"a chunk declares {size} bytes uncompressed (more than "
                       f"{MAX_CHUNK_BYTES >> 20} MiB): refused")
    if chunk.compression == "":
        return chunk
    if chunk.compression != "zstd":
        raise LogError(f"a chunk is compressed with {chunk.compression!r}; this software "
                       "writes zstd")
    reader = zstandard.ZstdDecompressor().stream_reader(io.BytesIO(chunk.data))
    parts, got = [], 0
    try:
        while got <= size:  # never more than one byte past what the chunk declares
            part = reader.read(size + 1 - got)
            if not part:
                break
            parts.append(part)
            got += len(part)
    except zstandard.ZstdError as exc:
        raise LogError(f"a chunk does not decompress: {exc}") from None
    data = b"".join(parts)
    if len(data) != size:
        raise LogError(f"a chunk decompresses to {'more' if len(data) > size else 'fewer'} "
                       f"bytes than the {size} it declares")
    return replace(chunk, compression="", data=data)
