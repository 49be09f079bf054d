"""Readers that cannot be crashed: ``rig info``, ``rig analyze`` (plain, ``--json``, ``--plot``)
and ``rig recover`` on bit-flipped, truncated and crafted logs, special files and bombs: a
clean error or a result, never a traceback, with bounded memory.

``RIG_FUZZ_EXAMPLES`` sets the examples per property (CI: a few dozen; the benchmark run:
10,000, see tests/bench/bench_fuzz_logs.py).
"""

import io
import json
import os
import random
import stat
import sys
import zlib

import numpy as np
import pytest
import zstandard
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.records import Metadata
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from analysis.recording import ON_DEMAND, LogError, read
from rig.cli import main as rig_main
from rig.offline.analyze import analyze
from tests.rig.helpers import make_run, protocol_text

EXAMPLES = int(os.environ.get("RIG_FUZZ_EXAMPLES", "40"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=EXAMPLES <= 100,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])


@pytest.fixture(scope="module")
def good_log(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("log")
    runner, _, log = make_run(tmp, protocol_text(
        "    - dwell: {frequency: 26 Hz, excitation: 10 mN, settle: 0.5 s, record: 1.5 s}\n"
        "    - level_sweep: {frequency: 16 Hz, excitation: {from: 0 mN, to: 10 mN}, "
        "modulation_frequency: 0.2 Hz}\n"))
    runner.run()
    return log.read_bytes()


def every_reader(path, tmp_path, capsys, *, plot=False) -> None:
    """info, analyze (plain and --json, --plot if asked) and recover: exit codes of the
    project, and no traceback."""
    codes = [rig_main(["info", str(path), "--events"]),
             rig_main(["analyze", str(path)]),
             rig_main(["analyze", str(path), "--json"])]
    if plot:
        codes.append(rig_main(["analyze", str(path), "--plot", str(tmp_path / "plots")]))
    out = tmp_path / f"rec-{random.random()}.mcap"
    codes.append(rig_main(["recover", str(path), "--out", str(out)]))
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    assert set(codes) <= {0, 2, 4}, (codes, captured.err[-2000:])


def mutated(good: bytes, cut: float, flips) -> bytes:
    data = bytearray(good[: max(0, int(len(good) * cut))])
    for where, value in flips:
        if data:
            data[min(len(data) - 1, int(where * len(data)))] = value
    return bytes(data)


@pytest.mark.slow
@FUZZ
@given(cut=st.floats(0.5, 1), flips=st.lists(st.tuples(st.floats(0, 1), st.integers(0, 255)),
                                              min_size=1, max_size=8))
def test_bit_flips_and_truncation_never_crash_a_reader(tmp_path, capsys, good_log, cut, flips):
    path = tmp_path / "x.mcap"
    path.write_bytes(mutated(good_log, cut, flips))
    every_reader(path, tmp_path, capsys, plot=flips[0][1] % 8 == 0)


def rewrite(good: bytes, change, *, messages: bool = True,
            compression: CompressionType = CompressionType.ZSTD) -> bytes:
    """The good log written again with ``change(name, record) -> record or None`` applied to
    its metadata records (None drops one); ``messages=False`` leaves every message out."""
    out = io.BytesIO()
    w = Writer(out, compression=compression)
    w.start(profile="", library="test")
    schemas, channels = {0: 0}, {}
    for rec in StreamReader(io.BytesIO(good)).records:
        kind = type(rec).__name__
        if kind == "Schema" and rec.id not in schemas:
            schemas[rec.id] = w.register_schema(rec.name, rec.encoding, rec.data)
        elif kind == "Channel" and rec.id not in channels:
            channels[rec.id] = w.register_channel(rec.topic, rec.message_encoding,
                                                  schemas[rec.schema_id], dict(rec.metadata))
        elif kind == "Message" and messages:
            w.add_message(channels[rec.channel_id], rec.log_time, rec.data, rec.publish_time)
        elif isinstance(rec, Metadata):
            new = change(rec.name, dict(rec.metadata))
            if new is not None:
                w.add_metadata(rec.name, new)
        elif kind == "Attachment":
            w.add_attachment(rec.log_time, rec.create_time, rec.name, rec.media_type, rec.data)
    w.finish()
    return out.getvalue()


def _set(name, key, value):
    def change(n, rec):
        if n == name:
            rec = {**rec, key: value}
        return rec
    return change


def _drop(name, key=None):
    def change(n, rec):
        if n != name:
            return rec
        if key is None:
            return None
        return {k: v for k, v in rec.items() if k != key}
    return change


def test_a_damaged_channel_record_in_a_chunk_keeps_the_blocks_before_it(tmp_path, capsys,
                                                                       good_log):
    """A Channel record inside a chunk whose topic is not UTF-8 (CI's fuzzing met one: a
    byte flipped in a chunk zstd had stored raw). The first reading keeps the blocks before
    it and says where it stopped; reading the samples on demand reads that chunk again and
    must give the same blocks, not the mcap library's UnicodeDecodeError."""
    data = bytearray(rewrite(good_log, lambda name, rec: rec, compression=CompressionType.NONE))
    at = data.index(b"/response")  # registered mid-run, after /raw messages in its chunk
    data[at + 1] = 0x97  # a UTF-8 continuation byte with no lead: the topic does not decode
    path = tmp_path / "x.mcap"
    path.write_bytes(bytes(data))
    whole, lazy = read(path), read(path, samples=ON_DEMAND)
    assert any("Channel record" in p and "UnicodeDecodeError" in p for p in whole.problems)
    assert lazy.problems == whole.problems and whole.index.size > 0
    assert np.array_equal(lazy.index, whole.index) and np.array_equal(lazy.data, whole.data)
    every_reader(path, tmp_path, capsys, plot=True)


@pytest.mark.slow
def test_a_crashed_log_that_holds_no_samples_is_described(tmp_path, capsys, good_log):
    # no end record (a crash) and no message: rig info read the whole log and found nothing
    path = tmp_path / "x.mcap"
    path.write_bytes(rewrite(good_log, _drop("end"), messages=False))
    assert rig_main(["info", str(path)]) in (0, 4)  # described, not a traceback
    out = capsys.readouterr().out
    assert "0 samples" in out and "CRASHED" in out
    every_reader(path, tmp_path, capsys)


CRAFTED = {
    "a list where the channel object belongs": (_set("channels", "acceleration", "[1, 2]"),
                                                "channels"),
    "deep nesting in the plan": (_set("plan", "steps", "[" * 100_000 + "]" * 100_000), "plan"),
    "1e999 sample rate": (_set("run", "sample_rate_hz", "1e999"), "sample_rate_hz"),
    "negative sample rate": (_set("run", "sample_rate_hz", "-5"), "sample_rate_hz"),
    "missing sample rate": (_drop("run", "sample_rate_hz"), "sample_rate_hz"),
    "no run record": (_drop("run"), "not a run log"),
    "a step without fields": (_set("plan", "steps", "[{}]"), "plan"),
    "an old log format": (_set("run", "format", "rig-log-1"), "rig-log-1"),
    "not JSON at all": (_set("specimen", "kappa", "{{{"), "specimen"),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CRAFTED))
def test_crafted_metadata_is_a_clean_error_naming_what_is_damaged(tmp_path, capsys, good_log,
                                                                  name):
    change, words = CRAFTED[name]
    path = tmp_path / "x.mcap"
    path.write_bytes(rewrite(good_log, change))
    with pytest.raises(LogError) as err:
        read(path)
    assert words in str(err.value) and str(path) in str(err.value)
    every_reader(path, tmp_path, capsys)


def test_changed_metadata_is_detected_by_the_end_records_digest(tmp_path, good_log):
    path = tmp_path / "x.mcap"
    path.write_bytes(rewrite(good_log, _set("specimen", "preload_ratio", "0.5")))
    rec = read(path)
    assert any("changed after the run" in p for p in rec.problems)
    clean = tmp_path / "y.mcap"
    clean.write_bytes(rewrite(good_log, lambda n, r: r))
    assert not read(clean).problems


def test_a_log_cut_while_it_was_finished_is_not_complete(tmp_path, good_log, capsys):
    # the end record is there (in the data section), the footer and the closing magic are not
    path = tmp_path / "x.mcap"
    path.write_bytes(good_log[:-30])
    rec = read(path)
    assert rec.end_meta is not None and not rec.complete
    assert rig_main(["info", str(path)]) == 4
    assert "cut off" in capsys.readouterr().out


def _bomb_chunk(declared: int, real: int) -> bytes:
    """A valid MCAP header then one zstd chunk of ``real`` zero bytes declaring ``declared``."""
    payload = zstandard.ZstdCompressor().compress(b"\0" * real)
    body = (b"\0" * 16 + declared.to_bytes(8, "little") + zlib.crc32(b"").to_bytes(4, "little")
            + (4).to_bytes(4, "little") + b"zstd" + len(payload).to_bytes(8, "little") + payload)
    header = b"\x01" + (8).to_bytes(8, "little") + (0).to_bytes(4, "little") * 2
    return b"\x89MCAP0\r\n" + header + b"\x06" + len(body).to_bytes(8, "little") + body


@pytest.mark.parametrize("declared, real", [(6 << 30, 1 << 20), (1000, 200 << 20)])
def test_a_compression_bomb_is_refused_without_inflating_it(tmp_path, capsys, declared, real):
    import resource

    path = tmp_path / "bomb.mcap"
    path.write_bytes(_bomb_chunk(declared, real))
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    with pytest.raises(LogError):
        read(path)
    every_reader(path, tmp_path, capsys)
    grown_mb = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) / 1024
    assert grown_mb < 200


@pytest.mark.skipif(sys.platform == "win32", reason="FIFOs are POSIX")
def test_special_files_are_refused_before_they_are_opened(tmp_path, capsys):
    fifo = tmp_path / "pipe.mcap"
    os.mkfifo(fifo)
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    for verb in (["info"], ["analyze"], ["recover"]):
        assert rig_main([*verb, str(fifo)]) == 2  # would hang forever if it were opened
    assert rig_main(["info", str(tmp_path)]) == 2
    assert rig_main(["recover", str(tmp_path / "missing.mcap")]) == 2
    err = capsys.readouterr().err
    assert "not a regular file" in err and "a folder" in err and "Traceback" not in err


def test_recover_refuses_junk_and_unwritable_outputs(tmp_path, good_log, capsys):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"\x89MCAP0\r\n" + os.urandom(3000))
    assert rig_main(["recover", str(junk), "--out", str(tmp_path / "j.mcap")]) == 2
    assert not (tmp_path / "j.mcap").exists()
    good = tmp_path / "good.mcap"
    good.write_bytes(good_log)
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        # root writes anywhere: then a path under a file stands in for an unwritable folder
        target = tmp_path / "good.mcap" / "x.mcap" if os.access(ro, os.W_OK) else ro / "x.mcap"
        assert rig_main(["recover", str(good), "--out", str(target)]) == 2
    finally:
        ro.chmod(0o700)
    err = capsys.readouterr().err
    assert "not a run log" in err and "cannot create" in err and "Traceback" not in err


@pytest.mark.slow
def test_rig_info_of_a_good_log_is_json_consistent(tmp_path, good_log, capsys):
    path = tmp_path / "g.mcap"
    path.write_bytes(good_log)
    assert rig_main(["analyze", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["complete"] and [s["kind"] for s in out["steps"]] == ["dwell", "level_sweep"]
    assert analyze(read(path))[0].results
