"""The backend contract's data types, spec strings and exceptions."""

import numpy as np
import pytest

from drivers.base import (
    FLAG_FAULT,
    FLAG_OVERRANGE,
    BackendError,
    BackendRequest,
    BackendSpec,
    BackendSpecError,
    Block,
    DeviceError,
    DriveUnderflowError,
)
from drivers.registry import BackendRegistry


@pytest.mark.parametrize(
    ("text", "prefix", "target", "options"),
    [
        ("sim", "sim", "", {}),
        ("SIM", "sim", "", {}),
        ("nidaq:cDAQ1", "nidaq", "cDAQ1", {}),
        ("nidaq:Dev1,block=512", "nidaq", "Dev1", {"block": "512"}),
        ("sim:faults=accel_open@12s,seed=3", "sim", "", {"faults": "accel_open@12s", "seed": "3"}),
    ],
)
def test_spec_parsing(text, prefix, target, options):
    spec = BackendSpec.parse(text)
    assert (spec.prefix, spec.target, dict(spec.options)) == (prefix, target, options)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "empty"),
        ("1abc", "not a backend name"),
        ("sim:a=1,a=2", "given twice"),
        ("sim:a=1,,b=2", "empty field"),
        ("nidaq:Dev1,Dev2", "key=value"),
        ("sim:9x=1", "bad option name"),
    ],
)
def test_bad_specs(text, message):
    with pytest.raises(BackendSpecError, match=message):
        BackendSpec.parse(text)


def test_errors_keep_their_code_and_are_oserrors():
    err = DriveUnderflowError("drive ran dry", code=-200290, sample_index=1024)
    assert isinstance(err, BackendError) and isinstance(err, OSError)
    assert err.code == -200290 and err.sample_index == 1024
    assert "-200290" in str(err)
    assert str(DeviceError("plain")) == "plain"


def test_block_flags():
    blk = Block(index=0, data=np.zeros((3, 4)),
                flags=np.array([FLAG_OVERRANGE, FLAG_FAULT, 0], dtype=np.uint8))
    assert blk.n == 4
    assert blk.overrange(0) and not blk.fault(0)
    assert blk.fault(1) and not blk.overrange(1)
    assert not blk.overrange(2) and not blk.fault(2)


def test_registry_with_a_plain_factory():
    reg = BackendRegistry()
    seen = {}

    def factory(spec, request):
        seen["spec"] = spec
        return "backend"

    reg.register("fake", factory)
    assert reg.open("fake:X,k=v", BackendRequest()) == "backend"
    assert seen["spec"].target == "X"
