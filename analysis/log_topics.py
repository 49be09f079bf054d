"""The messages of a log's topics as the reader collects them: the samples decoded into arrays
(``/raw``, ``/drive``), or only where each block lies (reading on demand), and the JSON
topics' records, each checked. Damage is said in ``problems`` as the log's reader reports it:
what follows a damaged block is left out, everything before it kept."""

from __future__ import annotations

from array import array

import numpy as np

from analysis.json_records import Builder, JsonRecords, decode
from analysis.logformat import TOPIC_RAW, decode_block, decode_drive
from analysis.sample_store import BlockTable, assembled, drive_of, message_head


def raw_arrays(proto, raw: list[bytes], channels: int, problems: list[str]):
    blocks = []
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
    return assembled(blocks, channels)


def drive_arrays(proto, drive: list[bytes], problems: list[str]):
    blocks = []
    for i, msg in enumerate(drive):
        try:
            blocks.append(decode_drive(proto, msg))
        except ValueError:
            problems.append(f"drive block {i} is damaged; it and those after it are left out")
            break
    return drive_of(blocks)


def jsonl(msgs: list[bytes], topic: str, problems: list[str]) -> JsonRecords:
    """The messages of one JSON topic as records; what is not a JSON object is left out and
    said in ``problems``."""
    b = TopicBuilder(topic)
    for m in msgs:
        b.add(m, problems)
    return b.records()


class TopicBuilder(Builder):
    """A JSON topic's records as they are read, each checked to be a JSON object."""

    def __init__(self, topic: str) -> None:
        super().__init__()
        self.topic, self.seen = topic, 0

    def add(self, raw: bytes, problems: list[str]) -> None:
        value = decode(raw)
        if isinstance(value, dict):
            super().add(raw, value)
        else:
            problems.append(f"{self.topic} message {self.seen} is not a JSON object; left out")
        self.seen += 1


def blocks_read(messages: dict, heads: dict) -> int:
    return max(len(messages.get(TOPIC_RAW, ())), len(heads[TOPIC_RAW]) if heads else 0)


class BlockHeads:
    """Where each block of one sample topic lies, from its messages' first fields, as the
    walk meets them (``on demand`` reading); a block whose framing is broken ends them."""

    def __init__(self) -> None:
        self.first, self.count = array("q"), array("q")
        self.repeats, self.chunk = array("q"), array("q")
        self.offset, self.size = array("q"), array("q")
        self.broken = False

    def __len__(self) -> int:
        return len(self.first)

    def add(self, msg: bytes, chunks: list, where: tuple[int, int], topic: str,
            problems: list[str]) -> None:
        """One block's message, found at ``where`` (first byte, length) in the data of the
        chunk last appended to ``chunks``."""
        if self.broken:
            return
        try:
            first, n, repeats = message_head(msg)
        except ValueError:
            kind = "raw" if topic == TOPIC_RAW else "drive"
            problems.append(f"{kind} block {len(self)} is damaged; it and those after it are "
                            "left out")
            self.broken = True
            return
        self.first.append(first)
        self.count.append(n)
        self.repeats.append(repeats)
        self.chunk.append(len(chunks) - 1)
        self.offset.append(where[0])
        self.size.append(where[1])

    def table(self, chunks: list, channel_id: int, channels: int | None,
              problems: list[str]) -> BlockTable:
        """The blocks, cut where :func:`raw_arrays` would cut them (a wrong channel count, a
        block that starts before the end of the one before)."""
        first = np.frombuffer(self.first, np.int64)
        count = np.frombuffer(self.count, np.int64)
        keep = first.size
        if channels is not None:
            wrong = np.flatnonzero(np.frombuffer(self.repeats, np.int64) != channels)
            back = np.flatnonzero(first[1:] < first[:-1] + count[:-1]) + 1
            if wrong.size and (not back.size or wrong[0] < back[0]):
                keep = int(wrong[0])
                problems.append(f"raw block {keep} has {int(self.repeats[keep])} channels, "
                                f"expected {channels}; left out")
            elif back.size:
                keep = int(back[0])
                problems.append(f"raw block {keep} starts at sample {int(first[keep])}, before "
                                "the end of the block before it: it and those after it are "
                                "left out")
        return BlockTable(first[:keep].copy(), count[:keep].copy(),
                          np.frombuffer(self.chunk, np.int64)[:keep].copy(),
                          np.frombuffer(self.offset, np.int64)[:keep].copy(),
                          np.frombuffer(self.size, np.int64)[:keep].copy(),
                          np.array(chunks, np.int64).reshape(-1, 2), channel_id)
