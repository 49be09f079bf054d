"""The ``/signals`` stream's one compiled call per block against the parts it is made of: the
streaming low-pass (tested against scipy's sosfilt) and the ``Signals`` wire records (tested
against protobuf), with the log times of the encoder's integer rule, computed here with
Python's integers."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.filters import StreamingLowpass
from analysis.logformat import SIGNALS_DECIMATION
from analysis.wire import SignalsWire
from drivers.base import STANDARD_GRAVITY
from rig.subscribers.plot_signals import PlotSignals

RATE = 51200 / 12
START_NS = 1_765_000_000_123_456_789
ROLES = ["base_acceleration", "beam_velocity", "beam_displacement"]


def parts(roles):
    """The reference's parts: the fields in the message's order (row, name, scale), the wire
    records, and one streaming low-pass for the rows and the drive."""
    scale = {"base_acceleration": ("base_acceleration_g", 1 / STANDARD_GRAVITY),
             "beam_velocity": ("beam_velocity_mm_s", 1e3),
             "beam_displacement": ("beam_displacement_mm", 1e3)}
    wire = SignalsWire([scale[r][0] for r in roles] + ["drive_v"])
    by_name = {name: (roles.index(r), name, s) for r, (name, s) in scale.items() if r in roles}
    fields = [by_name[n] for n in wire.names if n != "drive_v"]
    return fields, wire, StreamingLowpass(RATE, channels=len(fields) + 1)


@pytest.mark.parametrize("roles", [ROLES, ["beam_velocity", "base_acceleration"],
                                   ["beam_displacement", "beam_velocity", "base_acceleration"]])
def test_one_compiled_call_equals_the_lowpass_and_the_wire_records(roles):
    """The reference: each block's rows scaled to people's units, the drive written for each
    sample (the first write wins; never written: 0 V), one streaming low-pass, every 16th
    sample of the run, the log time of its own sample."""
    rng = np.random.default_rng(7)
    sig = PlotSignals(RATE, roles, START_NS)
    fields, wire, lowpass = parts(roles)
    written: dict[int, float] = {}
    got_t, got_m, want_t, want_m = [], [], [], []
    index, drive_at = 0, 5  # the drive starts within the first block
    sizes = [256, 256, 1, 17, 256, 100, 3, 256, 512, 15, 16, 256]
    for k, n in enumerate(sizes):
        # drive written ahead, sometimes with a gap (0 V) or overlapping what was written
        for _ in range(2 if k % 3 == 0 else 1):
            gap = 40 if k == 4 else (-30 if k == 7 else 0)
            m = int(rng.integers(1, 400))
            at = max(drive_at + gap, 0)
            d = rng.normal(0, 2.0, m)
            sig.drive(at, d)
            for j, v in enumerate(d.astype(np.float32)):
                written.setdefault(at + j, float(v))
            drive_at = max(drive_at, at + m)
        data = rng.normal(0, [[20.0], [0.2], [0.001]], (3, n))[:len(roles)]
        if k == 5:
            data = np.asfortranarray(data)  # any layout
        times, messages = sig.block(index, data)
        got_t += times
        got_m += messages
        # the reference
        x = np.empty((len(fields) + 1, n))
        for row, (src, _, s) in enumerate(fields):
            x[row] = data[src] * s
        x[-1] = [written.get(index + j, 0.0) for j in range(n)]
        y = lowpass.filter(x)
        keep = [j for j in range(n) if (index + j) % SIGNALS_DECIMATION == 0]
        values = y[:, keep]
        want_m += wire.encode(np.array([index + j for j in keep]) / RATE, values)
        want_t += [START_NS + round((index + j) * 1e9 / RATE) for j in keep]
        index += n + (5 if k == 8 else 0)  # and a gap in the inputs (samples lost)
    assert got_t == want_t
    assert len(got_m) == len(want_m) > 100
    assert got_m == want_m


def test_a_drive_never_written_is_plotted_as_zero_volts():
    from analysis.log_messages import LogMessages

    sig = PlotSignals(RATE, ROLES)
    sig.drive(100, np.ones(50))
    _, messages = sig.block(0, np.ones((3, 64)))
    decoded = [LogMessages().signals.FromString(m) for m in messages]
    assert [m.t_s * RATE for m in decoded] == pytest.approx([0, 16, 32, 48])
    assert [m.drive_v for m in decoded] == [0.0] * 4
    assert decoded[-1].beam_velocity_mm_s > 0
