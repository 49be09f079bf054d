"""A log's JSON records (``/control``, ``/response``, ``/events``) held as their bytes.

A 3336 s run logs 55,600 control records; as Python dicts they take about 60 MB, as their JSON
bytes a third of that. :class:`JsonRecords` keeps the bytes, one buffer and an offset per
record, and decodes a record each time it is read, so that reading a long log does not hold its
records as objects: a consumer that goes through them once (a validity check, a figure) holds
one at a time. It is a read-only sequence of dicts (``len``, indexing, slicing, iteration,
``==`` against a list); :meth:`JsonRecords.of_step` is the records of one step, found from a
column kept at load.
"""

from __future__ import annotations

import json
from array import array
from collections.abc import Iterator, Sequence

import numpy as np
import orjson


def decode(raw: bytes):
    """One record's value (orjson: a third of json's time; json reads the NaN an older writer
    wrote); None where it is not JSON."""
    try:
        return orjson.loads(raw)
    except orjson.JSONDecodeError:
        try:
            return json.loads(raw)
        except (ValueError, RecursionError):
            return None


class JsonRecords(Sequence):
    """Read-only records, decoded when read. ``buffer`` holds them end to end, record ``i``
    in ``buffer[ends[i - 1]:ends[i]]``; ``steps`` is each record's ``step`` (-1 where it has
    none); ``select`` (optional) the positions of a subset (:meth:`of_step`)."""

    def __init__(self, buffer: bytes | bytearray, ends: np.ndarray, steps: np.ndarray,
                 select: np.ndarray | None = None) -> None:
        self._buffer, self._ends, self._steps = buffer, ends, steps
        self._select = np.arange(ends.size) if select is None else select

    @classmethod
    def of(cls, records: list[dict]) -> JsonRecords:
        """Records given as dicts (what a test builds)."""
        b = Builder()
        for r in records:
            b.add(orjson.dumps(r, option=orjson.OPT_SERIALIZE_NUMPY), r)
        return b.records()

    def __len__(self) -> int:
        return int(self._select.size)

    def _at(self, pos: int) -> dict:
        hi = int(self._ends[pos])
        lo = int(self._ends[pos - 1]) if pos else 0
        return decode(self._buffer[lo:hi])

    def __getitem__(self, key):
        if isinstance(key, slice):
            return JsonRecords(self._buffer, self._ends, self._steps, self._select[key])
        return self._at(int(self._select[key]))

    def __iter__(self) -> Iterator[dict]:
        for pos in self._select:
            yield self._at(int(pos))

    def __eq__(self, other) -> bool:
        if isinstance(other, JsonRecords | list | tuple):
            return len(self) == len(other) and all(a == b for a, b in zip(self, other,
                                                                          strict=True))
        return NotImplemented

    __hash__ = None  # mutable-looking sequence semantics, as a list's

    def __repr__(self) -> str:
        return f"JsonRecords({len(self)} records)"

    def of_step(self, step: int) -> JsonRecords:
        """The records whose ``step`` is ``step``, in order."""
        keep = self._select[self._steps[self._select] == step]
        return JsonRecords(self._buffer, self._ends, self._steps, keep)


class Builder:
    """Collects records as they are read: each record's bytes and its step."""

    def __init__(self) -> None:
        self._buffer = bytearray()
        self._ends = array("q")
        self._steps = array("q")

    def add(self, raw: bytes, value: dict) -> None:
        """Keep one record (``value``: its decoded dict, for its step)."""
        self._buffer += raw
        self._ends.append(len(self._buffer))
        step = value.get("step")
        self._steps.append(step if isinstance(step, int) and not isinstance(step, bool) and
                           -(1 << 62) < step < 1 << 62 else -1)

    def records(self) -> JsonRecords:
        return JsonRecords(self._buffer, np.frombuffer(self._ends, np.int64),
                           np.frombuffer(self._steps, np.int64))
