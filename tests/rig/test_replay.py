"""``rig serve``: a log replayed over Foxglove's WebSocket protocol, its clock driven by the test
(a virtual clock: the replay publishes what the log's time passed), seen by a real client."""

from __future__ import annotations

import json
import struct
import time
from types import SimpleNamespace

import pytest
from foxglove.websocket import PlaybackCommand, PlaybackStatus

from rig.cli import main as rig_main
from rig.offline.replay import Replay
from tests.foxglove_client import client as _connect
from tests.rig.helpers import make_run, protocol_text

SHORT = """\
    - dwell: {frequency: 26 Hz, excitation: 10 mN, settle: 1 s, record: 3 s}
    """


class Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


@pytest.fixture()
def log(tmp_path):
    runner, _, path = make_run(tmp_path, protocol_text(SHORT))
    runner.run()
    return path


def _request(command, seek=None, speed=1.0):
    return SimpleNamespace(playback_command=command, playback_speed=speed, seek_time=seek,
                           request_id="r1")


@pytest.mark.slow
def test_replay_publishes_by_the_logs_time_with_pause_seek_and_end(log):
    clock = Clock()
    replay = Replay(log, "127.0.0.1", 0, clock=clock).start()
    try:
        with _connect(replay.port) as ws:
            info = json.loads(ws.recv(timeout=5))
            assert info["op"] == "serverInfo"
            assert {"playbackControl", "time"} <= set(info["capabilities"])
            op = json.loads(ws.recv(timeout=5))
            while op["op"] != "advertise":
                op = json.loads(ws.recv(timeout=5))
            topics = {c["id"]: c["topic"] for c in op["channels"]}
            assert {"/raw", "/signals", "/control", "/log"} <= set(topics.values())
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": i, "channelId": i} for i in topics]}))
            # every subscription taken before anything is published (bounded wait)
            assert replay.wait_subscriptions(len(topics), timeout=10)
            replay.tick()  # starts the clock
            clock.t += 1.0
            first = replay.tick()  # one second of the log
            assert 0 < first < len(replay.times)
            assert replay.current_ns == replay.start_ns + 1_000_000_000
            seen = set()
            deadline = time.monotonic() + 10
            while not {"/raw", "/signals", "/drive"} <= seen and time.monotonic() < deadline:
                msg = ws.recv(timeout=5)
                if isinstance(msg, bytes) and msg[0] == 0x01:
                    seen.add(topics[struct.unpack_from("<I", msg, 1)[0]])
            assert {"/raw", "/signals", "/drive"} <= seen
            # pause: the clock stops, nothing more is published
            state = _listener(replay).on_playback_control_request(_request(PlaybackCommand.Pause))
            assert state.status == PlaybackStatus.Paused
            clock.t += 5.0
            assert replay.tick() == 0 and replay.current_ns == replay.start_ns + 10**9
            # seek near the end and play: the rest comes, then the replay has ended
            end = replay.end_ns
            state = _listener(replay).on_playback_control_request(
                _request(PlaybackCommand.Play, seek=end - 500_000_000, speed=2.0))
            assert state.did_seek and replay.speed == 2.0
            replay.tick()
            clock.t += 1.0
            replay.tick()
            assert replay.ended
            assert replay.state().status == PlaybackStatus.Ended
    finally:
        replay.close()


def _listener(replay):
    from rig.offline.replay import _Listener

    return _Listener(replay)


def test_serve_refuses_what_it_cannot_replay(tmp_path, capsys):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not a log")
    assert rig_main(["serve", str(junk), "--live", "127.0.0.1:0"]) == 2
    assert "cannot replay" in capsys.readouterr().err
