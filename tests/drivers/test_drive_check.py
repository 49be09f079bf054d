"""The one drive check of every backend, on the edge cases of its single compiled pass."""

from __future__ import annotations

import numpy as np
import pytest

from drivers.base import DriveRejectedError
from drivers.drive_check import check_drive

R = 10.0


@pytest.mark.parametrize("value", [R, -R, R * (1 + 5e-10), 0.0, -0.0])
def test_samples_on_the_range_pass(value):
    out = check_drive(np.array([0.1, value, -0.2]), R)
    assert out[1] == value


@pytest.mark.parametrize("value", [R * (1 + 2e-9), -R * 1.0001, 1e300])
def test_a_sample_beyond_the_range_is_refused(value):
    with pytest.raises(DriveRejectedError, match="AO range"):
        check_drive(np.array([0.0, value, 0.0]), R)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("where", [0, 7, -1])
def test_nan_and_inf_are_named_wherever_they_are(bad, where):
    drive = np.zeros(16)
    drive[3] = 2 * R  # a sample beyond the range before it does not hide it
    drive[where] = bad
    with pytest.raises(DriveRejectedError, match="NaN or inf"):
        check_drive(drive, R)


def test_the_block_is_copied_contiguous_and_float64():
    src = np.arange(20, dtype=np.float32)[::2] / 4
    out = check_drive(src, R)
    assert out.dtype == np.float64 and out.flags.c_contiguous and out.flags.writeable
    assert np.array_equal(out, src.astype(np.float64))
    src[0] = 99.0  # the caller reuses its buffer: the checked block does not change
    assert out[0] == 0.0
    assert np.array_equal(check_drive([0.5, -0.5], R), [0.5, -0.5])


@pytest.mark.parametrize("shape", [(0,), (2, 4), ()])
def test_wrong_shapes_are_refused(shape):
    with pytest.raises(DriveRejectedError, match="1-D"):
        check_drive(np.zeros(shape), R)
