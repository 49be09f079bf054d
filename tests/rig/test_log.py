"""The run log: standard readability, lossless raw data, crashes and recovery, the CLI."""

import json
import subprocess
import sys

import numpy as np
import pytest
from mcap.reader import make_reader

from analysis.log_messages import LogMessages
from analysis.logformat import decode_block, decode_drive
from analysis.recording import LogError, read
from rig.cli import main as rig_main
from rig.offline.recover import recover
from tests.rig.helpers import crash, make_run, protocol_text

SHORT = """\
    - dwell: {frequency: 26 Hz, excitation: 10 mN, settle: 1 s, record: 3 s}
    """


class Capture:
    """Wraps a backend to keep a copy of every block it delivers."""

    def __init__(self, backend):
        self._b = backend
        self.blocks = []

    def __getattr__(self, name):
        return getattr(self._b, name)

    def read(self, n, timeout=10.0):
        blk = self._b.read(n, timeout)
        self.blocks.append(blk)
        return blk


def test_standard_mcap_reader_reads_the_log(tmp_path):
    runner, _, log = make_run(tmp_path, protocol_text(SHORT))
    runner.run()
    with open(log, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        topics = {c.topic for c in summary.channels.values()}
        assert {"/raw", "/drive", "/control", "/response", "/events"} <= topics
        counts = {summary.channels[k].topic: v
                  for k, v in summary.statistics.channel_message_counts.items()}
        # the drive is written queue_blocks ahead of what is read
        assert counts["/drive"] - counts["/raw"] == runner.queue_blocks
        names = {m.name for m in reader.iter_metadata()}
        assert {"run", "rig", "protocol", "channels", "end"} <= names
        att = [a.name for a in reader.iter_attachments()]
        assert any(a.startswith("protocol/") for a in att) and any(
            a.startswith("rig/") for a in att)
        # the low-rate topics are plain JSON with a JSON schema (Foxglove plots them as is)
        for _, _channel, message in reader.iter_messages(topics=["/control"]):
            rec = json.loads(message.data)
            assert {"t", "target_g", "measured_g", "drive_v"} <= set(rec)
            break


def test_raw_samples_are_stored_losslessly(tmp_path):
    runner, backend, log = make_run(tmp_path, protocol_text(SHORT))
    cap = Capture(backend)
    runner.backend = cap
    runner.run()
    rec = read(log)
    delivered = np.concatenate([b.data for b in cap.blocks], axis=1)
    assert rec.data.shape == delivered.shape
    # ADC codes are kept: the values come back to the last bit of their float64 products
    np.testing.assert_allclose(rec.data, delivered, rtol=1e-15, atol=0)
    assert np.array_equal(rec.index, np.arange(delivered.shape[1]))


def test_timestamps_come_from_the_sample_counter(tmp_path):
    runner, _, log = make_run(tmp_path, protocol_text(SHORT))
    runner.run()
    rec = read(log)
    rate = rec.sample_rate_hz
    start = int(rec.metadata["run"]["start_unix_ns"])
    with open(log, "rb") as fh:
        for _, _ch, msg in make_reader(fh).iter_messages(topics=["/raw"]):
            index = decode_block(LogMessages(), msg.data)[0]
            assert msg.log_time == start + round(index * 1e9 / rate)


def test_a_crashed_log_reads_as_crashed_and_recovers(tmp_path):
    runner, _, log = make_run(tmp_path, protocol_text(SHORT))
    crash(runner, log, 60)  # a few blocks by hand, then the file left as a crash would
    rec = read(log)
    assert not rec.complete and rec.outcome == "crashed"
    assert rec.problems and "crashed" in rec.problems[0]
    assert rec.index.size > 0
    assert rig_main(["info", str(log)]) == 4
    out = tmp_path / "fixed.mcap"
    summary = recover(log, out)
    assert summary["recovered"] and summary["messages"] > 0
    fixed = read(out)
    assert fixed.complete and fixed.outcome == "crashed"
    assert fixed.index.size == rec.index.size
    with open(out, "rb") as fh:
        assert make_reader(fh).get_summary().statistics.message_count == summary["messages"]


@pytest.mark.parametrize("garbage", [b"", b"hello", b"\x89MCAP0\r\n" + b"\x00" * 50,
                                     bytes(range(256)) * 4])
def test_not_a_log_is_a_clear_error(tmp_path, garbage):
    p = tmp_path / "x.mcap"
    p.write_bytes(garbage)
    with pytest.raises(LogError, match=str(p)):
        read(p)


@pytest.mark.slow
def test_cli_run_check_info_analyze(tmp_path, capsys):
    proto = tmp_path / "p.yaml"
    proto.write_text(protocol_text(SHORT))
    assert rig_main(["check", str(proto)]) == 0
    assert "check passed" in capsys.readouterr().out
    assert rig_main(["run", str(proto), "--yes", "--quiet", "--out", str(tmp_path / "runs")]) == 0
    out = capsys.readouterr().out
    log = out.strip().split("log: ")[-1]
    assert log.endswith(".mcap")
    assert rig_main(["info", log]) == 0
    info = capsys.readouterr().out
    assert "4266.67 S/s actual (asked 4096)" in info and "completed" in info
    assert rig_main(["analyze", log, "--json", "--plot", str(tmp_path / "plots")]) == 0
    data = json.loads(capsys.readouterr().out)
    dwell = next(s for s in data["steps"] if s["kind"] == "dwell")
    assert dwell["results"][0]["excitation_mN"] == pytest.approx(10.0, rel=0.01)
    assert list((tmp_path / "plots").glob("*.png"))


def test_check_fails_on_a_violation(tmp_path, capsys):
    proto = tmp_path / "p.yaml"
    proto.write_text(protocol_text(SHORT.replace("10 mN", "0.5 g"), limits={
        "base_acceleration": "0.2 g", "drive": "2 V", "response_velocity": "2500 mm/s"}))
    assert rig_main(["check", str(proto)]) == 1
    assert "VIOLATION" in capsys.readouterr().out
    assert rig_main(["run", str(proto), "--yes", "--out", str(tmp_path)]) == 2
    assert not list(tmp_path.glob("*.mcap"))


def test_the_output_name_cannot_escape_the_output_folder(tmp_path, capsys):
    proto = tmp_path / "p.yaml"
    proto.write_text(protocol_text(SHORT).replace("name: test", "name: ../../etc/evil"))
    out = tmp_path / "runs"
    assert rig_main(["run", str(proto), "--yes", "--quiet", "--out", str(out)]) == 0
    log = capsys.readouterr().out.strip().split("log: ")[-1]
    assert str(out) in log and ".." not in log.replace(str(out), "")
    assert len(list(out.glob("*.mcap"))) == 1


def test_default_job_entry_point(tmp_path):
    # what the README's main command runs: the built-in protocol (shortened here by running
    # `rig check` only; the full run is the benchmark's)
    out = subprocess.run([sys.executable, "-m", "rig.cli", "check"], capture_output=True,
                         text=True)
    assert out.returncode == 0 and "level_sweep" in out.stdout


@pytest.mark.slow
def test_rig_run_on_nidaq_without_the_driver_fails_cleanly_and_touches_nothing(tmp_path):
    out = tmp_path / "runs"
    res = subprocess.run([sys.executable, "-m", "rig.cli", "run", "--yes", "--backend",
                          "nidaq:Dev1", "--out", str(out)], capture_output=True, text=True)
    assert res.returncode != 0
    assert "Traceback" not in res.stderr
    assert res.stderr.count("\n") == 1 and "NI-DAQmx driver not found" in res.stderr
    assert not out.exists()


def test_rig_devices_says_what_is_missing(capsys):
    assert rig_main(["devices"]) == 0
    out = capsys.readouterr().out
    assert "DAQ devices" in out and "VISA resources" in out and "simulated rig" in out


def test_log_times_never_decrease_and_events_reach_foxglove_log_panel(tmp_path):
    runner, _, log = make_run(tmp_path, protocol_text(SHORT))
    runner.run()
    rec = read(log)
    rate, start = rec.sample_rate_hz, rec.run.start_unix_ns
    last, per_topic, levels, signals = 0, {}, [], 0
    with open(log, "rb") as fh:
        reader = make_reader(fh)
        for schema, channel, msg in reader.iter_messages(log_time_order=False):
            assert msg.log_time >= last, channel.topic  # across the file, in file order
            assert msg.log_time >= per_topic.get(channel.topic, 0)
            last = per_topic[channel.topic] = msg.log_time
            assert msg.publish_time == msg.log_time  # foxglove-sdk's writer: one time
            if channel.topic == "/drive":  # written ahead: its own sample is past the log time
                index = decode_drive(LogMessages(), msg.data)[0]
                assert start + round(index * 1e9 / rate) >= msg.log_time
            if channel.topic == "/signals":  # logged at its own sample (16th of each block)
                index = round(LogMessages().signals.FromString(msg.data).t_s * rate)
                assert index % 16 == 0 and msg.log_time == start + round(index * 1e9 / rate)
                signals += 1
            if channel.topic == "/log":
                assert schema.name == "foxglove.Log" and schema.encoding == "jsonschema"
                entry = json.loads(msg.data)
                assert set(entry) == {"timestamp", "level", "message", "name", "file", "line"}
                assert entry["timestamp"]["nsec"] < 1_000_000_000
                levels.append((entry["name"], entry["level"]))
    names = [n for n, _ in levels]
    assert "run_end" in names and "segment" in names
    assert dict(levels)["run_end"] == 2  # info: the run completed
    assert len(levels) == len(rec.events)  # every event, once
    assert signals == rec.data.shape[1] // 16  # every 16th sample of the inputs, once


def test_signals_are_protobufs_own_wire_form():
    """The vectorised /signals encoder against protobuf's encoder and decoder."""
    from analysis.wire import SignalsWire

    proto = LogMessages()
    rng = np.random.default_rng(3)
    t = np.arange(1, 41) / 266.7
    names = ["drive_v", "base_acceleration_g", "beam_velocity_mm_s"]  # not in field order
    wire = SignalsWire(names)
    assert wire.names == ["base_acceleration_g", "beam_velocity_mm_s", "drive_v"]
    values = rng.normal(size=(3, 40)).astype(np.float32)
    values[2, 7] = 0.0  # a zero: written, read back as zero
    out = wire.encode(t, values)
    assert len(out) == 40
    for k, data in enumerate(out):
        own = proto.signals(t_s=float(t[k]), **{n: float(values[i, k])
                                                for i, n in enumerate(wire.names)})
        if k != 7:
            assert data == own.SerializeToString()
        back = proto.signals.FromString(data)
        assert back == own and back.beam_displacement_mm == 0.0
    with pytest.raises(ValueError, match="t_s"):
        SignalsWire(["t_s"])


def test_a_signalling_nan_in_a_damaged_drive_block_reads_as_nan_without_a_warning():
    """A bit flip can make a float32 a signalling NaN; numpy warns when it casts one."""
    import struct
    import warnings

    from analysis.wire import drive_wire

    proto = LogMessages()
    data = bytearray(drive_wire(0, np.ones(4, np.float32)))
    at = data.index(struct.pack("<f", 1.0))
    data[at:at + 4] = struct.pack("<I", 0x7F800001)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        first, volts = decode_drive(proto, bytes(data))
    assert first == 0 and np.isnan(volts[0]) and np.array_equal(volts[1:], np.ones(3))


def test_json_topics_read_nan_as_an_older_writer_wrote_it_and_damage_as_problems():
    import math

    from analysis.log_topics import jsonl as _jsonl

    problems = []
    out = _jsonl([b'{"a": NaN, "b": null}', b"[1]", b'{"c": 1}', b"\xff{", b"{" * 5000],
                 "/control", problems)
    assert len(out) == 2 and math.isnan(out[0]["a"]) and out[0]["b"] is None
    assert out[1] == {"c": 1}
    assert [p.split(" message ")[1] for p in problems] == [
        "1 is not a JSON object; left out", "3 is not a JSON object; left out",
        "4 is not a JSON object; left out"]
