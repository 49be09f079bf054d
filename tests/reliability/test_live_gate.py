"""The live view and ``rig serve`` as part of the run's safety (the fault matrix's live rows):
an abort during start-up, commands without the run's token, a foreign ``Origin``, too many
clients, a client that stops reading while a run ends or is interrupted, and ``rig serve``'s
own bad inputs. Servers bind 127.0.0.1; every wait is bounded; runs are paced by the
simulated rig's clock (``sim:pace=N`` is N times real time)."""

from __future__ import annotations

import contextlib
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from websockets.exceptions import InvalidStatus

from analysis.recording import read
from rig.cli import main as rig_main
from rig.offline.replay import Replay
from rig.subscribers.live_view import LiveView
from tests.foxglove_client import call_and_wait, client, subscribe_all
from tests.rig.helpers import make_run, protocol_text

DWELL = "- dwell: {{frequency: 26 Hz, excitation: 10 mN, settle: 1 s, record: {record}}}\n"


def _protocol(tmp_path, record="4 s"):
    path = tmp_path / "dwell.yaml"
    path.write_text(protocol_text(DWELL.format(record=record)))
    return path


def _rig_run(tmp_path, protocol, *extra, pace=1):
    log = tmp_path / "live.mcap"
    proc = subprocess.Popen(
        [sys.executable, "-m", "rig.cli", "run", str(protocol), "--backend",
         f"sim:pace={pace}", "--yes", "--quiet", "--supervisor", "off", "--out", str(log),
         "--live", "127.0.0.1:0", *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True)
    return proc, log


def _live_line(proc) -> tuple[int, str, str]:
    """The port and the token from the line the operator's console shows."""
    for line in proc.stderr:
        if "live view: ws://" in line:
            port = int(line.split("ws://127.0.0.1:", 1)[1].split()[0])
            token = line.rsplit("?token=", 1)[1].split()[0] if "?token=" in line else ""
            return port, token, line
    pytest.fail("rig run never said where the live view is")


def _finish(proc, timeout: float):
    try:
        return proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


def test_an_abort_during_start_up_stops_the_run_before_it_drives(tmp_path):
    """The engine does not exist yet when the abort comes: it is kept, not answered "ok" and
    forgotten; the run ends interrupted with nothing driven."""
    live = LiveView("127.0.0.1", 0).start()
    try:
        with client(live.port, token=live.token) as ws:
            _, services = subscribe_all(ws)
            ok, answer = call_and_wait(ws, services["abort"])
        assert ok and answer["message"] == "the run will stop before it drives", answer
        runner, backend, log = make_run(tmp_path, protocol_text(DWELL.format(record="4 s")),
                                        subscribers=[live])
        live.bind(runner.request_stop, runner.note)
        result = runner.run()
    finally:
        assert live.close()
    rec = read(log)
    assert result.outcome == rec.outcome == "interrupted"
    assert "live view" in rec.end["reason"]
    assert rec.drive.size == 0 or not np.any(rec.drive)
    commands = [e for e in rec.events if e["kind"] == "live_command"]
    assert [c["accepted"] for c in commands] == [True]
    assert commands[0]["client"].startswith("127.0.0.1:")


@pytest.mark.slow
def test_an_abort_as_soon_as_the_port_accepts_ends_the_run_interrupted(tmp_path):
    """End to end, as the operator's console gives it: whatever the engine was doing when the
    abort came, the run ends interrupted (130), and if it had not started, nothing was
    driven."""
    proc, log = _rig_run(tmp_path, _protocol(tmp_path, "30 s"))
    try:
        port, token, line = _live_line(proc)
        with client(port, token=token) as ws:
            _, services = subscribe_all(ws)
            for junk in ("{", '{"op": "nonsense"}', b"\x07garbage"):  # logged by the SDK
                ws.send(junk)
            ok, answer = call_and_wait(ws, services["abort"])
        _out, err = _finish(proc, 60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert ok, answer
    assert proc.returncode == 130, line + err
    assert "Invalid message" not in err  # the SDK's complaints stay off the terminal
    rec = read(log)
    assert rec.outcome == "interrupted" and "live view" in rec.end["reason"]
    assert rec.duration_s < 20
    if answer["message"] == "the run will stop before it drives":
        assert rec.drive.size == 0 or not np.any(rec.drive)


def test_a_command_without_the_token_is_refused_and_logged(tmp_path):
    stops, notes = [], []
    live = LiveView("127.0.0.1", 0).start()
    try:
        live.bind(stops.append, lambda kind, message, **f: notes.append((kind, f)))
        with client(live.port) as ws:  # watching needs no token
            channels, services = subscribe_all(ws)
            ok, answer = call_and_wait(ws, services["abort"])
        with client(live.port, token="not-the-token") as ws:
            _, services = subscribe_all(ws)
            ok_wrong, _ = call_and_wait(ws, services["abort"])
    finally:
        assert live.close()
    assert channels
    assert not ok and not ok_wrong and "token" in answer, answer
    assert stops == []
    assert [(k, f["accepted"], f["service"]) for k, f in notes] == [
        ("live_command", False, "abort")] * 2
    assert all(f["client"].startswith("127.0.0.1:") for _, f in notes)


@pytest.mark.parametrize("origin", ["http://evil.example.com", "null", "http://127.0.0.1:8000",
                                    "https://app.foxglove.dev.evil.example.com"])
def test_a_foreign_origin_is_refused_before_it_sees_anything(origin):
    live = LiveView("127.0.0.1", 0).start()
    try:
        with pytest.raises(InvalidStatus) as refused:
            client(live.port, token=live.token, origin=origin)
        assert refused.value.response.status_code == 403
        for good in (None, "https://app.foxglove.dev"):  # none, or Foxglove's web app
            with client(live.port, origin=good) as ws:
                assert subscribe_all(ws)[0]
    finally:
        assert live.close()


def test_clients_beyond_the_cap_are_refused():
    live = LiveView("127.0.0.1", 0, max_clients=2).start()
    try:
        with client(live.port) as a, client(live.port) as b:
            assert subscribe_all(a)[0] and subscribe_all(b)[0]
            with pytest.raises(InvalidStatus) as refused:
                client(live.port)
            assert refused.value.response.status_code == 503
        deadline = time.monotonic() + 5  # a place is free again once one has gone
        while True:
            try:
                with client(live.port) as c:
                    assert subscribe_all(c)[0]
                break
            except InvalidStatus:
                assert time.monotonic() < deadline
    finally:
        assert live.close()


@contextlib.contextmanager
def _stalled(port):
    """A client that subscribes to everything, then never reads again (its socket is shut
    without a close handshake when the test is done with it)."""
    with client(port, slow=True) as ws:
        subscribe_all(ws, services=False)
        try:
            yield ws
        finally:
            ws.socket.close()


@pytest.mark.slow
def test_a_stalled_viewer_neither_holds_the_run_at_its_end_nor_blocks_ctrl_c(tmp_path):
    """Two runs, each with a viewer that stopped reading: one ends by itself, one is
    interrupted with SIGINT (Ctrl-C); each prints its outcome and exits with its status
    within seconds."""
    results = {}
    for name, record, interrupt in (("end", "40 s", False), ("ctrl-c", "400 s", True)):
        (tmp_path / name).mkdir()
        proc, log = _rig_run(tmp_path / name, _protocol(tmp_path / name, record), pace=8)
        try:
            port, _token, _ = _live_line(proc)
            with _stalled(port):
                if interrupt:  # once the run has driven long enough to fill the viewer's
                    _wait_for(lambda log=log: log.exists() and log.stat().st_size > 3e6,
                              proc)  # buffers: 3 MB of log
                    proc.send_signal(signal.SIGINT)
                sent = time.monotonic()
                _out, err = _finish(proc, 60)
                results[name] = (proc.returncode, time.monotonic() - sent, err,
                                 read(log).outcome)
        finally:
            if proc.poll() is None:
                proc.kill()
    code, took, err, outcome = results["end"]
    assert (code, outcome) == (0, "completed"), err
    assert "completed:" in err
    code, took, err, outcome = results["ctrl-c"]
    assert (code, outcome) == (130, "interrupted"), err
    assert "interrupted:" in err and took < 15, (took, err)
    assert "Dropping client" not in err  # the SDK's own complaint never reaches the terminal


def _wait_for(condition, proc, timeout: float = 60) -> None:
    """Until ``condition()`` holds (polled; bounded), while ``proc`` runs."""
    deadline = time.monotonic() + timeout
    while not condition():
        assert proc.poll() is None, "the run ended before the condition held"
        assert time.monotonic() < deadline, "the condition never held"
        time.sleep(0.05)


def test_rig_serve_with_a_stalled_viewer_stops_in_bounded_time(tmp_path):
    """The replay publishing to a viewer that stopped reading, until far more was published
    than its buffers hold: the server stops within its bound all the same."""
    runner, _, log = make_run(tmp_path, protocol_text(DWELL.format(record="20 s")))
    runner.run()
    now = [0.0]  # the replay's clock, driven by the test: 0.1 s of log a tick
    replay = Replay(log, "127.0.0.1", 0, speed=1.0, clock=lambda: now[0]).start()
    try:
        with _stalled(replay.port):
            assert replay.wait_subscriptions(4, timeout=10)
            published = 0
            for _ in range(400):
                published += replay.tick()
                now[0] += 0.1
    finally:
        t0 = time.monotonic()
        closed = replay.close()
        took = time.monotonic() - t0
    print(f"published {published} messages to a viewer that never read; closed in {took:.2f} s")
    assert published == len(replay.times) > 5000  # the whole log, none of it read
    assert closed and took < 3, took


def test_a_clients_playback_speed_out_of_range_is_ignored(tmp_path):
    runner, _, log = make_run(tmp_path, protocol_text(DWELL.format(record="2 s")))
    runner.run()
    replay = Replay(log, "127.0.0.1", 0, speed=2.0)
    for speed in (math.inf, -math.inf, math.nan, 1e308, 0.0, -1.0):
        replay.set_playing(True, speed)
        assert replay.speed == 2.0, speed
    replay.set_playing(True, 5.0)
    assert replay.speed == 5.0


@pytest.mark.parametrize("speed", ["inf", "nan", "0", "-2", "1e308"])
def test_rig_serve_refuses_a_speed_it_cannot_play(tmp_path, capsys, speed):
    runner, _, log = make_run(tmp_path, protocol_text(DWELL.format(record="2 s")))
    runner.run()
    assert rig_main(["serve", str(log), "--speed", speed]) == 2
    assert "--speed" in capsys.readouterr().err


def test_rig_serve_on_a_busy_port_is_a_clean_error(tmp_path, capsys):
    runner, _, log = make_run(tmp_path, protocol_text(DWELL.format(record="2 s")))
    runner.run()
    live = LiveView("127.0.0.1", 0).start()
    try:
        assert rig_main(["serve", str(log), "--live", f"127.0.0.1:{live.port}"]) == 2
    finally:
        assert live.close()
    err = capsys.readouterr().err
    assert "cannot listen" in err and "Traceback" not in err, err


def test_rig_serve_reads_a_log_as_every_reader_does_bomb_and_fifo(tmp_path, capsys):
    """A 6 GiB compression bomb, a chunk that inflates past its declared size and a FIFO are
    refused by rig serve as by rig info: at once, no memory taken, nothing served."""
    import resource

    from tests.reliability.test_fuzz_logs import _bomb_chunk

    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    for name, (declared, real) in {"bomb": (6 << 30, 1 << 20),
                                   "liar": (1000, 200 << 20)}.items():
        path = tmp_path / f"{name}.mcap"
        path.write_bytes(_bomb_chunk(declared, real))
        t0 = time.monotonic()
        assert rig_main(["serve", str(path), "--live", "127.0.0.1:0"]) == 2
        assert time.monotonic() - t0 < 10
    grown_mb = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) / 1024
    fifo = tmp_path / "pipe.mcap"
    os.mkfifo(fifo)
    assert rig_main(["serve", str(fifo), "--live", "127.0.0.1:0"]) == 2  # would hang if opened
    err = capsys.readouterr().err
    assert "refused" in err and "not a regular file" in err and "Traceback" not in err, err
    assert grown_mb < 300, grown_mb


def test_once_closed_the_live_view_listens_on_no_port():
    # a port left listening after the run (in rig serve, in a campaign's process) would serve
    # stale data to whoever connects: both the gate's and the SDK's must be gone
    import psutil

    me = psutil.Process()

    def listening():
        return {c.laddr.port for c in me.net_connections(kind="inet")
                if c.status == psutil.CONN_LISTEN}

    live = LiveView("127.0.0.1", 0).start()
    ours = {live.port, live._server.port}  # the gate's and the SDK server's behind it
    with client(live.port) as ws:
        subscribe_all(ws)
        assert ours <= listening()
        assert live.close()  # within its bounded time
    # only the live view's own ports: another test's server in this process (xdist runs many
    # tests in one) may open one of its own meanwhile, which is not the live view's to close
    assert not ours & listening(), ours & listening()
