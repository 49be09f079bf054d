"""The log's messages in protobuf's wire form (analysis.wire) against protobuf's own encoder
(field by field, through its Python API) and decoder."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.log_messages import LogMessages
from analysis.logformat import decode_block, decode_drive
from analysis.wire import RawBlockWire, drive_wire, varint

PROTO = LogMessages()


def protobuf_block(index, data, flags, resolution, names):
    """The reference: the message built through protobuf's API, codes where lossless."""
    msg = PROTO.raw_block(first_index=index, samples=data.shape[1])
    for i, row in enumerate(data):
        ch = msg.channels.add(name=names[i], flags=int(flags[i]))
        res = resolution[i]
        with np.errstate(invalid="ignore"):
            codes = np.rint(row / res) if res > 0 else None
            lossless = res > 0 and np.all(np.abs(row - codes * res) <= 1e-6 * res) and \
                np.all(np.abs(codes) < 2**31)
        if lossless:
            ch.resolution = res
            ch.codes.extend(int(c) for c in codes)
        else:
            ch.values.extend(float(v) for v in row)
    return msg.SerializeToString()


@pytest.mark.parametrize("index", [0, 1, 300, 2**40 + 7])
def test_raw_blocks_are_protobufs_bytes(index):
    rng = np.random.default_rng(index % 97)
    res = np.array([1e-4, 2.5e-6, 3e-7, 0.0])
    codes = np.stack([rng.integers(-3000, 3000, 256), rng.integers(-2**31 + 1, 2**31, 256),
                      rng.integers(-70, 70, 256), rng.integers(0, 9, 256)]).astype(float)
    data = codes * res[:, None]
    data[3] = rng.normal(size=256)  # a float channel (no resolution)
    flags = np.array([0, 1, 2, 3], np.uint8)
    names = ["accel", "velocity", "", "other"]
    wire = RawBlockWire(names, res).encode(index, data, flags)
    assert wire == protobuf_block(index, data, flags, res, names)
    first, n, back_flags, values = decode_block(PROTO, wire)
    assert (first, n) == (index, 256) and np.array_equal(back_flags, flags)
    np.testing.assert_allclose(values[:3], data[:3], rtol=1e-12, atol=0)
    assert np.array_equal(values[3], data[3])


def test_a_row_that_is_not_whole_codes_is_stored_as_floats():
    res = np.array([1e-3, 1e-3, 1e-3, 1e-3])
    data = np.tile(np.arange(8) * 1e-3, (4, 1))
    data[0, 3] += 0.4e-3  # off its code
    data[1, 5] = np.nan
    data[2, 1] = np.inf
    data[3, 2] = 2.0**31 * 1e-3  # beyond int32
    wire = RawBlockWire(["a", "b", "c", "d"], res).encode(5, data, np.zeros(4, np.uint8))
    assert wire == protobuf_block(5, data, np.zeros(4), res, ["a", "b", "c", "d"])
    m = PROTO.raw_block.FromString(wire)
    assert all(len(ch.codes) == 0 and len(ch.values) == 8 for ch in m.channels)
    _, _, _, values = decode_block(PROTO, wire)
    assert np.array_equal(values, data, equal_nan=True)


def test_an_empty_block_keeps_its_resolution_and_a_half_code_is_floats():
    wire = RawBlockWire(["a"], np.array([0.5])).encode(0, np.zeros((1, 0)), np.zeros(1))
    assert wire == protobuf_block(0, np.zeros((1, 0)), np.zeros(1), np.array([0.5]), ["a"])
    assert PROTO.raw_block.FromString(wire).channels[0].resolution == 0.5
    data = np.array([[0.25, 0.5, -1.0]])  # a value half a code away
    wire = RawBlockWire(["a"], np.array([0.5])).encode(1, data, np.zeros(1))
    assert wire == protobuf_block(1, data, np.zeros(1), np.array([0.5]), ["a"])
    assert list(PROTO.raw_block.FromString(wire).channels[0].values) == data[0].tolist()


def test_drive_blocks_are_protobufs_bytes():
    rng = np.random.default_rng(8)
    for index, n in ((0, 256), (12345, 1), (7, 0)):
        volts = rng.normal(size=n).astype(np.float32)
        ref = PROTO.drive_block(first_index=index, samples=n)
        ref.volts.extend(volts.tolist())
        assert drive_wire(index, volts) == ref.SerializeToString()
        first, back = decode_drive(PROTO, drive_wire(index, volts))
        assert first == index and np.array_equal(back, volts.astype(float))


def test_varints_against_protobufs_uint64():
    for n in (0, 1, 127, 128, 300, 2**32 - 1, 2**63 + 5):
        ref = PROTO.raw_block(first_index=n).SerializeToString()
        assert (b"\x08" + varint(n) if n else b"") == ref


def test_shapes_that_do_not_fit_are_refused_before_the_compiled_loops_see_them():
    from analysis.wire import SignalsWire

    wire = RawBlockWire(["a", "b"], np.array([1e-3, 1e-3]))
    with pytest.raises(ValueError, match="flags"):
        wire.encode(0, np.zeros((2, 4)), np.zeros(1, np.uint8))
    with pytest.raises(ValueError, match="channels"):
        wire.encode(0, np.zeros((3, 4)), np.zeros(3, np.uint8))
    with pytest.raises(ValueError, match=">= 0"):
        wire.encode(-1, np.zeros((2, 4)), np.zeros(2, np.uint8))
    signals = SignalsWire(["drive_v"])
    with pytest.raises(ValueError, match="shape"):
        signals.encode(np.zeros(3), np.zeros((1, 4)))
    with pytest.raises(ValueError, match="shape"):
        signals.encode(np.zeros(3), np.zeros((2, 3)))
