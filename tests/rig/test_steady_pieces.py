"""A long dwell's record analysed a piece at a time (``analysis.steady_pieces``, used by the
steady step types for records over ``PIECES_OVER_S``) against the same record analysed whole:
the same item, and memory that follows the piece, not the record."""

from __future__ import annotations

import math
import tracemalloc

import numpy as np
import pytest

from analysis import steady_pieces
from analysis.recording import ON_DEMAND, read
from rig.offline.analyze import analyze
from rig.planning.steps import steady
from tests.rig.helpers import RIG, make_run, protocol_text

ROOT_RIGS = RIG.parent
DWELL = "- dwell: {{frequency: 26 Hz, excitation: 30.4 mN, settle: 2 s, record: {record}}}\n"


def _log(tmp_path, record: str, rig=None):
    text = protocol_text(DWELL.format(record=record))
    if rig is not None:
        text = text.replace(f"rig: {RIG}", f"rig: {rig}")
    runner, _, log = make_run(tmp_path, text)
    runner.run()
    return log


def _dwell(log):
    [r] = [r for r in analyze(read(log, samples=ON_DEMAND)) if r.kind == "dwell"]
    return r


@pytest.mark.slow
@pytest.mark.parametrize("rig", [None, "harne-wang-2015-force-gauge.yaml"],
                         ids=["lab frame", "with a force gauge"])
def test_a_dwell_by_pieces_is_the_dwell_analysed_whole(tmp_path, monkeypatch, rig):
    log = _log(tmp_path, "20 s", None if rig is None else ROOT_RIGS / rig)
    whole = _dwell(log)
    monkeypatch.setattr(steady, "PIECES_OVER_S", 1.0)
    monkeypatch.setattr(steady_pieces, "PIECE_S", 3.0)
    monkeypatch.setattr(steady_pieces, "KEEP_S", 4.0)
    pieces = _dwell(log)
    [a], [b] = whole.results, pieces.results
    assert a.keys() == b.keys()
    numbers = [k for k, v in a.items() if isinstance(v, float) and not isinstance(v, bool)]
    assert {"excitation_mN", "velocity_amplitude_mm_s", "offset_mm", "phase_deg",
            "harmonic_power_share"} <= set(numbers)
    if rig is not None:
        assert any(k.startswith("force_") for k in numbers)
    for k in numbers:
        if math.isnan(a[k]):
            assert math.isnan(b[k]), k
        else:
            # the offset is near 0 on a symmetric orbit: its scale is the displacement's
            scale = abs(a["displacement_amplitude_mm"]) if k == "offset_mm" else abs(a[k])
            assert abs(a[k] - b[k]) <= 1e-9 * max(scale, 1e-12), (k, a[k], b[k])
    for k in a:
        if k not in numbers and k != "orbit":
            assert a[k] == b[k], k
    assert a["periodic"] and a.get("orbit", {}).get("on_orbit") == b.get("orbit", {}).get(
        "on_orbit")
    # the figures' series: the record's last KEEP_S seconds
    keep = int(round(4.0 * 4266.67))
    for k in ("t", "velocity", "displacement"):
        np.testing.assert_allclose(pieces.series[k], whole.series[k][-keep:], rtol=0,
                                   atol=1e-12 * np.max(np.abs(whole.series[k])))


@pytest.mark.slow
def test_a_long_dwell_is_analysed_in_memory_that_follows_the_piece(tmp_path, monkeypatch):
    """A 120 s record (over PIECES_OVER_S) analysed on demand in pieces of 4 s holds less
    than half its samples as arrays at any time; analysed whole, it holds more than them."""
    log = _log(tmp_path, "120 s")
    whole = read(log)
    samples_bytes = whole.data.nbytes + whole.index.nbytes
    monkeypatch.setattr(steady_pieces, "PIECE_S", 4.0)
    _dwell(log)  # everything it imports and caches is in place before the measurement

    def peak():
        tracemalloc.start()
        try:
            r = _dwell(log)
            return r, tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()

    r, by_pieces = peak()
    assert r.results[0]["t_end_s"] - r.results[0]["t_start_s"] > 119
    assert r.series["t"].size == int(round(steady_pieces.KEEP_S * 4266.67))
    assert by_pieces < 0.5 * samples_bytes, (by_pieces, samples_bytes)
    monkeypatch.setattr(steady, "PIECES_OVER_S", 1e9)
    _, at_once = peak()
    assert at_once > samples_bytes, (at_once, samples_bytes)
