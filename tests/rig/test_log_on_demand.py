"""Reading a log's samples on demand (``read(path, samples=ON_DEMAND)``) against loading them
whole, and the level sweep analysed a piece at a time against the whole records: the same
numbers, in memory that follows the piece, not the log."""

import tracemalloc

import numpy as np
import pytest

from analysis import sweep
from analysis.json_records import JsonRecords
from analysis.log_messages import LogMessages
from analysis.recording import ON_DEMAND, read
from analysis.sample_store import message_head
from rig.offline.analyze import analyze, step_data
from tests.rig.helpers import crash, make_run, protocol_text

SWEEP = """\
    - level_sweep: {frequency: 16 Hz, excitation: {from: 0 mN, to: 30 mN},
                    modulation: triangle, modulation_frequency: 0.02 Hz, cycles: 1}
    """


@pytest.fixture(scope="module")
def sweep_log(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sweep")
    runner, _, log = make_run(tmp, protocol_text(SWEEP))
    runner.run()
    return log


def test_on_demand_samples_equal_the_loaded_ones(sweep_log):
    whole, lazy = read(sweep_log), read(sweep_log, samples=ON_DEMAND)
    assert lazy.samples.on_demand and not whole.samples.on_demand
    n = whole.index.size
    assert lazy.samples.columns == n and lazy.duration_s == whole.duration_s
    rng = np.random.default_rng(3)
    for c0, c1 in [(0, 1), (0, 300), (n - 7, n + 50), *rng.integers(0, n, (20, 2))]:
        c0, c1 = sorted((int(c0), int(c1)))
        i_l, d_l = lazy.samples.read(c0, c1)
        assert np.array_equal(i_l, whole.index[c0:c1])
        assert np.array_equal(d_l, whole.data[:, c0:c1])
    for x in (0, 1, 12345, n - 1, n + 10):
        assert lazy.samples.span(x, x + 999) == whole.samples.span(x, x + 999)
    drive = np.arange(1000, 60000)
    assert np.array_equal(lazy.samples.drive_at(drive), whole.samples.drive_at(drive))
    assert np.any(lazy.samples.drive_at(drive))
    # loading the lazy one whole gives the same arrays, flags among them
    for k in ("index", "data", "flags", "block_index", "drive", "drive_index"):
        assert np.array_equal(getattr(lazy, k), getattr(whole, k)), k
    assert lazy.control == whole.control and lazy.problems == whole.problems == []


def test_a_crashed_log_reads_the_same_on_demand(tmp_path):
    runner, _, log = make_run(tmp_path, protocol_text(SWEEP))
    crash(runner, log, 80)
    whole, lazy = read(log), read(log, samples=ON_DEMAND)
    assert lazy.outcome == whole.outcome == "crashed"
    assert lazy.problems == whole.problems and whole.index.size > 0
    i_l, d_l = lazy.samples.read(0, lazy.samples.columns)
    assert np.array_equal(i_l, whole.index) and np.array_equal(d_l, whole.data)


def test_a_blocks_first_fields_are_read_as_protobuf_reads_them():
    proto = LogMessages()
    for first, n in [(0, 0), (0, 256), (1, 1), (2**40 + 3, 4096)]:
        m = proto.raw_block(first_index=first, samples=n)
        for k in range(3):
            m.channels.add(name=f"c{k}", flags=k, resolution=1e-6, codes=list(range(-5, 5)))
        assert message_head(m.SerializeToString()) == (first, n, 3)
        d = proto.drive_block(first_index=first, samples=n, volts=[0.5] * 3)
        assert message_head(d.SerializeToString()) == (first, n, 1)
    with pytest.raises(ValueError):
        message_head(m.SerializeToString()[:-3])


def test_json_records_read_as_the_list_they_were():
    rows = [{"t": 0.0, "step": 1, "x": [1, 2]}, {"t": 0.1}, {"t": 0.2, "step": 2},
            {"t": 0.3, "step": 1, "s": "a"}]
    r = JsonRecords.of(rows)
    assert r == rows and len(r) == 4 and r[-1] == rows[-1] and list(r[1:3]) == rows[1:3]
    assert list(r.of_step(1)) == [rows[0], rows[3]] and not r.of_step(7)
    r[0]["x"].append(3)  # a record read is the reader's own copy
    assert r[0] == rows[0]


def _piece_reader(seg, data):
    def read_piece(c0, c1):
        p = seg.pieces(c0, c1)
        return ((p["acceleration"], p["velocity"], p["displacement"]),
                seg.target(data.latency, data.rate, t=p["t"]))
    return read_piece


def test_the_sweep_analysed_by_pieces_equals_the_whole_records(sweep_log):
    rec = read(sweep_log, samples=ON_DEMAND)
    data = next(d for d, _ in step_data(rec) if d.kind == "level_sweep")
    seg = data.segments[0]
    kw = dict(frame=data.frame, ac_coupling_hz=data.ac_coupling_hz,
              first_index=seg.first_index, displacement_reference=data.rest_displacement)
    whole = sweep.sweep_curve(seg.acceleration, seg.velocity, seg.displacement, data.rate,
                              seg.frequency_hz, data.participation,
                              target=seg.target(data.latency, data.rate), **kw)
    pieces = sweep.sweep_curve_of(_piece_reader(seg, data), seg.columns, data.rate,
                                  seg.frequency_hz, data.participation, by_target=True,
                                  piece_windows=5, **kw)
    assert len(whole) == len(pieces) > 80
    for k in ("excitation", "velocity_amplitude", "offset", "displacement_amplitude",
              "velocity_harmonics"):
        a, b = getattr(whole, k), getattr(pieces, k)
        assert np.max(np.abs(a - b)) <= 1e-10 * np.max(np.abs(a)), k
    assert np.array_equal(whole.time_s, pieces.time_s)
    assert list(whole.direction) == list(pieces.direction)
    assert {*whole.direction} == {"up", "down"}
    for a, b in [*zip(whole.jumps, pieces.jumps, strict=True),
                 *zip(whole.aperiodic, pieces.aperiodic, strict=True)]:
        assert a.direction == b.direction
        assert np.allclose(
            [v for v in a.__dict__.values() if isinstance(v, float | int)],
            [v for v in b.__dict__.values() if isinstance(v, float | int)], rtol=1e-10, atol=0)


def test_analysis_holds_a_piece_of_the_samples_not_the_whole(sweep_log, monkeypatch):
    """With pieces of 16 windows (4 s), analysing the 50 s sweep's log on demand never holds
    as much as its samples as arrays (an analysis that loaded them whole would)."""
    monkeypatch.setattr(sweep, "PIECE_WINDOWS", 16)
    whole = read(sweep_log)
    samples_bytes = whole.data.nbytes + whole.index.nbytes
    rec = read(sweep_log, samples=ON_DEMAND)
    data = next(d for d, _ in step_data(rec) if d.kind == "level_sweep")
    analyze(rec)  # everything it imports and caches is in place before the measurement
    tracemalloc.start()
    try:
        results = analyze(read(sweep_log, samples=ON_DEMAND))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert len(next(r for r in results if r.kind == "level_sweep").windows) > 80
    assert peak < 0.5 * samples_bytes, (peak, samples_bytes)
    assert data.segments[0].columns > 0.9 * whole.index.size


def test_a_block_that_does_not_decode_when_read_is_a_log_error_naming_it(sweep_log,
                                                                        monkeypatch):
    """Damage inside a block's samples is found when the block is read on demand: a LogError
    naming the log and the block, not a library's traceback; other ranges still read."""
    from analysis import sample_store
    from analysis.logformat import LogError

    rec = read(sweep_log, samples=ON_DEMAND)
    real = sample_store.decode_block

    def damaged(proto, msg):
        first, *rest = real(proto, msg)
        if first == 256 * 40:
            raise ValueError("undecodable block: truncated")
        return (first, *rest)

    monkeypatch.setattr(sample_store, "decode_block", damaged)
    with pytest.raises(LogError, match=rf"{sweep_log}.*block 40 does not decode"):
        rec.samples.read(256 * 39, 256 * 41)
    index, _ = rec.samples.read(0, 256 * 39)
    assert index.size == 256 * 39
