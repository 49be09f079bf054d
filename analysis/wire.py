"""The log's protobuf messages written straight in protobuf's wire form, a block at a time.

protobuf's Python API builds a message field by field: a ``/raw`` block (3 channels of 256
integer codes) cost about 56 us that way (4.6 us here), a ``/drive`` block 7.5 us (2.4 here)
and a ``/signals`` message 3 us, most of the recorder's time. The wire form of these messages
is simple and fixed (https://protobuf.dev/programming-guides/encoding/): a field is its tag
(``number << 3 | wire type``: 0 varint, 1 64-bit, 2 length-delimited, 5 32-bit) and its value;
a packed repeated field is one length-delimited run of its values; ``sint32`` is zigzag-coded
(``(n << 1) ^ (n >> 31)``) so that small negative codes stay short. The functions here write
the bytes protobuf's own encoder writes (fields in number order, proto3's zero scalars and
empty repeated fields left out; ``Signals`` writes its zeros too), for whole arrays at once;
the tests compare them with protobuf's encoder and decoder. Decoding stays with protobuf
(``analysis.logformat``): it has to survive damaged input, and the reader's time is elsewhere.
The compiled loops a run uses are loaded when its encoders are made, before its output starts.
"""

from __future__ import annotations

import numba
import numpy as np

from analysis.log_messages import SIGNALS_FIELDS, field_numbers

VARINT, FIXED64, LENGTH, FIXED32 = 0, 1, 2, 5


_CHANNEL, _DRIVE = field_numbers("RawChannel"), field_numbers("DriveBlock")


def _tag(number: int, wire_type: int) -> bytes:
    return varint(number << 3 | wire_type)


def varint(n: int) -> bytes:
    """Base-128 varint of an unsigned integer, least significant group first."""
    out = bytearray()
    while n >= 0x80:
        out.append(n & 0x7F | 0x80)
        n >>= 7
    out.append(n)
    return bytes(out)


def _scalar(number: int, n: int) -> bytes:
    """A varint field, left out when zero (proto3)."""
    return _tag(number, VARINT) + varint(n) if n else b""


def _length_delimited(number: int, payload: bytes) -> bytes:
    return _tag(number, LENGTH) + varint(len(payload)) + payload


class RawBlockWire:
    """``RawBlock`` messages for one run's channels (their names are written once, here)."""

    def __init__(self, names: list[str], resolution: np.ndarray | None) -> None:
        c = len(names)
        res = np.zeros(c) if resolution is None else np.asarray(resolution, dtype=np.float64)
        if res.shape != (c,):
            raise ValueError(f"{res.size} resolutions for {c} channels")
        self._res = res
        fields = [_length_delimited(_CHANNEL["name"], n.encode()) if n else b"" for n in names]
        self._names = np.frombuffer(b"".join(fields) or b"\0", np.uint8)
        self._name_at = np.cumsum([0] + [len(f) for f in fields]).astype(np.int64)
        self._codes = np.empty((c, 0), np.uint8)
        self._buf = np.empty(0, np.uint8)
        # the compiled packer is loaded (or compiled) now, before a run's output starts, not
        # on its first block
        self.encode(0, np.zeros((c, 1)), np.zeros(c, np.uint8))

    def encode(self, index: int, data: np.ndarray, flags: np.ndarray) -> bytes:
        """One block: integer codes for a channel whose every value is a whole number of its
        resolution (lossless, within 1e-6 of a code), float64 values otherwise."""
        c, n = data.shape
        if c != self._res.size or len(flags) != c:
            raise ValueError(f"{c} channels and {len(flags)} flags in the block, "
                             f"{self._res.size} named")
        if index < 0:
            raise ValueError(f"a block's first index is >= 0, got {index}")
        # per channel at most: its tag and size, name, flags, resolution, and the larger of
        # the codes (a sint32 varint takes at most 5 bytes) and the values
        need = 24 + self._names.size + c * (32 + 8 * n)
        if self._buf.size < need:
            self._codes = np.empty((c, 5 * n), np.uint8)
            self._buf = np.empty(need, np.uint8)
        data = np.ascontiguousarray(data, dtype="<f8")
        # the doubles' bytes are viewed here, not in the compiled code: a view there compiles
        # numba's shape-error formatting (3 s of a fresh clone's first run)
        size = _raw_message(int(index), data, data.view(np.uint8),
                            np.asarray(flags, dtype=np.int64), self._res,
                            self._res.view(np.uint8), self._names, self._name_at, self._codes,
                            self._buf)
        return self._buf[:size].tobytes()


def drive_wire(index: int, samples: np.ndarray) -> bytes:
    """A ``DriveBlock``: the volts as packed float32."""
    volts = np.asarray(samples).astype("<f4").tobytes()
    return b"".join((_scalar(_DRIVE["first_index"], int(index)),
                     _scalar(_DRIVE["samples"], len(samples)),
                     _length_delimited(_DRIVE["volts"], volts) if volts else b""))


class SignalsWire:
    """``Signals`` messages with the given float fields, many at once. The wire form of a
    message of one double and a few floats is a fixed record: each field's tag byte and its
    little-endian value, in field order; a zero is written too (protobuf leaves it out;
    decoders read both alike). A run's ``/signals`` are written by
    :mod:`rig.subscribers.plot_signals`,
    whose compiled call writes these records itself (with ``numbers`` and ``record_size``);
    ``encode`` is the records' Python form, which the tests hold against protobuf and
    against that call. It compiles on its first use: no run calls it."""

    def __init__(self, names: list[str], fields: dict[str, int] | None = None) -> None:
        fields = SIGNALS_FIELDS if fields is None else fields  # signals_fields(extra)
        unknown = set(names) - set(fields) | ({"t_s"} & set(names))
        if unknown:
            raise ValueError(f"not float fields of Signals: {sorted(unknown)}")
        self.names = sorted(names, key=fields.__getitem__)
        #: the field numbers of ``names`` and the bytes of each message (compiled callers of
        #: ``_signals_records`` need them too)
        self.numbers = np.array([fields[n] for n in self.names], np.int64)
        if self.numbers.size and self.numbers.max() > 15:  # a tag of one byte each
            raise ValueError("Signals' fields must have numbers up to 15")
        self.record_size = 9 + 5 * len(names)
        self._out = np.empty((0, self.record_size), np.uint8)

    def encode(self, t_s: np.ndarray, values: np.ndarray) -> list[bytes]:
        """One message per element of ``t_s`` (s from the run's start); ``values``: one row
        per field, in the order of ``names``."""
        m = len(t_s)
        if np.shape(values) != (len(self.names), m):
            raise ValueError(f"values of shape {np.shape(values)} for {len(self.names)} fields "
                             f"and {m} messages")
        if self._out.shape[0] != m:
            self._out = np.empty((m, self.record_size), np.uint8)
        t = np.ascontiguousarray(t_s, "<f8")
        v = np.ascontiguousarray(values, "<f4")  # the fields are floats
        _signals_records(t.view(np.uint8), v.view(np.uint8), self.numbers, self._out)
        raw, size = self._out.tobytes(), self.record_size
        return [raw[k:k + size] for k in range(0, len(raw), size)]


@numba.njit(cache=True)
def _signals_records(t_bytes, value_bytes, numbers, out):  # pragma: no cover - compiled
    """Row j of ``out``: the ``t_s`` field (a double) and one float field per row of values
    (field ``numbers[i]``), tag byte then little-endian value each. ``t_bytes``: the times as
    little-endian doubles' bytes (8 a message); ``value_bytes``: a row of float32 bytes per
    field (4 a message)."""
    for j in range(t_bytes.shape[0] // 8):
        out[j, 0] = 1 << 3 | 1  # t_s: field 1, 64-bit
        for b in range(8):  # element by element: a slice assignment compiles numba's
            out[j, 1 + b] = t_bytes[8 * j + b]  # shape-error formatting (seconds, once)
        for i in range(value_bytes.shape[0]):
            at = 9 + 5 * i
            out[j, at] = numbers[i] << 3 | 5  # 32-bit
            for b in range(4):
                out[j, at + 1 + b] = value_bytes[i, 4 * j + b]


@numba.njit(cache=True, inline="always")
def _put_varint(buf, pos, n):  # pragma: no cover - compiled
    while n >= 0x80:
        buf[pos] = (n & 0x7F) | 0x80
        n >>= 7
        pos += 1
    buf[pos] = n
    return pos + 1


@numba.njit(cache=True, inline="always")
def _copy(dst, at, src, start, count):  # pragma: no cover - compiled
    """``dst[at:at + count] = src[start:start + count]``, element by element: numba's slice
    assignment compiles its shape-error formatting (seconds of a first run's compile)."""
    for b in range(count):
        dst[at + b] = src[start + b]


@numba.njit(cache=True, inline="always")
def _varint_size(n):  # pragma: no cover - compiled
    k = 1
    while n >= 0x80:
        n >>= 7
        k += 1
    return k


@numba.njit(cache=True)
def _pack_codes(row, step, out):  # pragma: no cover - compiled
    """The codes ``rint(value / step)`` of ``row`` as zigzag varints into ``out``; returns
    their byte count, or -1 where the row is not lossless (no resolution, a value off its code
    by more than 1e-6 of a step, not finite, or beyond int32): ``np.rint`` and the tolerance
    of the numpy form."""
    if not step > 0:
        return -1
    pos = 0
    for k in range(row.shape[0]):
        v = row[k]
        code = np.rint(v / step)
        if not (abs(v - code * step) <= 1e-6 * step and abs(code) < 2.0**31):
            return -1
        m = np.int64(code)
        pos = _put_varint(out, pos, (m << 1) ^ (m >> 63))  # zigzag (m fits in 32 bits)
    return pos


@numba.njit(cache=True)
def _raw_message(index, data, data_bytes, flags, res, res_bytes, names, name_at, codes,
                 buf):  # pragma: no cover - compiled
    """A whole ``RawBlock`` into ``buf``; returns its size. ``data_bytes`` and ``res_bytes``:
    the bytes of ``data`` (rows) and ``res`` (little-endian doubles). ``names``: the channels' name
    fields one after another, channel i's from ``name_at[i]`` to ``name_at[i + 1]``. The field
    numbers are those of ``MESSAGES`` (written out here; the tests compare with protobuf)."""
    c, n = data.shape
    pos = 0
    if index:
        buf[pos] = 1 << 3 | 0  # first_index
        pos = _put_varint(buf, pos + 1, index)
    if n:
        buf[pos] = 2 << 3 | 0  # samples
        pos = _put_varint(buf, pos + 1, n)
    for i in range(c):
        k = _pack_codes(data[i], res[i], codes[i])
        name_size = name_at[i + 1] - name_at[i]
        size = name_size
        if flags[i]:
            size += 1 + _varint_size(flags[i])
        if k >= 0:
            size += 9
            if n:
                size += 1 + _varint_size(k) + k
        elif n:
            size += 1 + _varint_size(8 * n) + 8 * n
        buf[pos] = 3 << 3 | 2  # channels
        pos = _put_varint(buf, pos + 1, size)
        _copy(buf, pos, names, name_at[i], name_size)
        pos += name_size
        if flags[i]:
            buf[pos] = 2 << 3 | 0  # flags
            pos = _put_varint(buf, pos + 1, flags[i])
        if k >= 0:
            buf[pos] = 3 << 3 | 1  # resolution, a little-endian double
            _copy(buf, pos + 1, res_bytes, 8 * i, 8)
            pos += 9
            if n:
                buf[pos] = 4 << 3 | 2  # codes
                pos = _put_varint(buf, pos + 1, k)
                _copy(buf, pos, codes[i], 0, k)
                pos += k
        elif n:
            buf[pos] = 5 << 3 | 2  # values, little-endian doubles
            pos = _put_varint(buf, pos + 1, 8 * n)
            _copy(buf, pos, data_bytes[i], 0, 8 * n)
            pos += 8 * n
    return pos
