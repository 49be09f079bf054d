"""A fuzz of Foxglove's WebSocket client protocol against ``rig run --live`` and ``rig serve``:
random and malformed operations (every JSON op of the protocol with wrong, missing, huge and
non-finite fields; binary frames of every opcode, truncated and oversized; invalid UTF-8,
invalid JSON, deep nesting; service calls of unknown ids; playback requests of any speed and
time), from clients that come and go. Bounded in count (RIG_FUZZ_FRAMES, 400 by default) and
time. The run's timing and outcome must not change, the server's memory must stay bounded, and
the server must still serve a well-behaved client and stop in bounded time."""

from __future__ import annotations

import json
import os
import random
import struct
import threading
import time

import numpy as np
import psutil
import pytest
from websockets.exceptions import WebSocketException

from rig.offline.replay import Replay
from rig.subscribers.live_view import LiveView
from tests.foxglove_client import client, subscribe_all
from tests.rig.helpers import make_run, protocol_text
from tests.rig.test_live_view import Timed

FRAMES = int(os.environ.get("RIG_FUZZ_FRAMES", "400"))
SPECIALS = [0, -1, 1, 2**31, 2**32 - 1, 2**32, 2**63, -(2**63), 1e308, -1e308, "NaN",
            "Infinity", None, True, "", "x" * 1000, [], {}, [1, 2, 3], {"a": 1}]
OPS = ["subscribe", "unsubscribe", "advertise", "unadvertise", "getParameters",
       "setParameters", "subscribeParameterUpdates", "unsubscribeParameterUpdates",
       "subscribeConnectionGraph", "unsubscribeConnectionGraph", "fetchAsset",
       "playbackControlRequest", "serviceCallRequest", "nonsense", "", None, 7]


def _value(rng: random.Random):
    return rng.choice(SPECIALS) if rng.random() < 0.7 else rng.randint(-5, 50)


def _json_frame(rng: random.Random) -> str:
    op = {"op": rng.choice(OPS)}
    for key in rng.sample(["subscriptions", "subscriptionIds", "channels", "channelIds",
                           "names", "parameters", "id", "uri", "requestId", "playbackCommand",
                           "playbackSpeed", "seekTime", "channelId", "topic", "encoding",
                           "schemaName"], rng.randint(0, 5)):
        op[key] = _value(rng)
    if op["op"] == "subscribe" and rng.random() < 0.5:
        op["subscriptions"] = [{"id": _value(rng), "channelId": _value(rng)}
                               for _ in range(rng.randint(0, 300))]
    text = json.dumps(op)
    if rng.random() < 0.1:
        text = text.replace("Infinity", "1e99999")
    return text


def _binary_frame(rng: random.Random, size_cap: int) -> bytes:
    opcode = rng.choice([0x01, 0x02, 0x03, 0x04, 0x00, 0xFF, rng.randint(0, 255)])
    kind = rng.random()
    if opcode == 0x02 and kind < 0.5:  # a service call: any id, any encoding, any length
        enc = rng.choice([b"json", b"", b"x" * 300, bytes(rng.randrange(256) for _ in
                                                           range(8))])
        declared = rng.choice([len(enc), 0, 2**32 - 1, len(enc) + 5])
        body = struct.pack("<III", rng.choice([0, 1, 2, 99, 2**32 - 1]), rng.randrange(2**32),
                           declared) + enc + rng.randbytes(rng.randint(0, 64))
    elif opcode == 0x03 and kind < 0.5:  # a playback control request: any speed, any time
        body = struct.pack("<BfBQ", rng.randint(0, 9), rng.choice(
            [float("inf"), float("-inf"), float("nan"), 3.4e38, -1.0, 0.0, 2.0]),
            rng.randint(0, 2), rng.randrange(2**64)) + rng.randbytes(rng.randint(0, 16))
    else:
        body = rng.randbytes(rng.choice([0, 1, 3, 12, 100, 5000, size_cap]))
    return bytes([opcode]) + body[: rng.randint(0, len(body))] if rng.random() < 0.2 \
        else bytes([opcode]) + body


def _frame(rng: random.Random, size_cap: int):
    r = rng.random()
    if r < 0.45:
        return _json_frame(rng)
    if r < 0.85:
        return _binary_frame(rng, size_cap)
    if r < 0.9:
        return "[" * rng.randint(1, 100_000)  # deep nesting
    if r < 0.95:
        return "{" + "x" * rng.randint(0, 2000)  # not JSON
    return "\ud800" if rng.random() < 0.5 else "x" * (size_cap + 1)  # lone surrogate, too big


def fuzz(port: int, frames: int, seed: int, *, token: str | None = None,
         deadline_s: float = 60.0) -> dict:
    """Send ``frames`` random frames from clients that reconnect whenever they are dropped;
    returns counts. Never a valid, authorised abort: the run must go on."""
    rng = random.Random(seed)
    sent = connections = dropped = 0
    end = time.monotonic() + deadline_s
    ws = None
    while sent < frames and time.monotonic() < end:
        if ws is None:
            try:
                ws = client(port, token=token if rng.random() < 0.3 else None)
                connections += 1
            except (OSError, WebSocketException):
                dropped += 1
                continue
        frame = _frame(rng, 1 << 20)
        if isinstance(frame, bytes) and frame[:1] == b"\x02" and token is not None:
            frame = frame[:9]  # with the token, only truncated calls: no abort can be whole
        try:
            if isinstance(frame, str) and frame == "\ud800":
                ws.socket.sendall(b"\x81\x02\xed\xa0")  # invalid UTF-8 in a text frame
            else:
                ws.send(frame)
            sent += 1
            if rng.random() < 0.3:
                ws.recv(timeout=0.01)
        except TimeoutError:
            pass
        except (OSError, WebSocketException):
            dropped += 1
            ws.socket.close()
            ws = None
        if ws is not None and rng.random() < 0.03:  # a client that just goes
            ws.socket.close()
            ws = None
    if ws is not None:
        ws.socket.close()
    return {"sent": sent, "connections": connections, "dropped": dropped}


def _rss_mb() -> float:
    return psutil.Process().memory_info().rss / 2**20


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:connect\\(\\) must be used as a context manager")
def test_fuzzing_the_live_view_changes_neither_the_runs_timing_nor_its_outcome(tmp_path):
    live = LiveView("127.0.0.1", 0).start()
    results = {}
    try:
        runner, backend, _ = make_run(tmp_path, protocol_text("""\
            - dwell: {frequency: 26 Hz, excitation: 10 mN, settle: 1 s, record: 7 s}
            """), spec="sim:pace=1", subscribers=[live], wrap=Timed)
        live.bind(runner.request_stop, runner.note)
        before = _rss_mb()
        fuzzer = threading.Thread(target=lambda: results.update(
            fuzz(live.port, FRAMES, seed=29, token=live.token, deadline_s=30)), daemon=True)
        fuzzer.start()
        result = runner.run()
        fuzzer.join(40)
        grown = _rss_mb() - before
        # still serving: a well-behaved viewer gets its channels
        with client(live.port) as ws:
            assert subscribe_all(ws, services=False)[0]
    finally:
        t0 = time.monotonic()
        assert live.close()
        closing = time.monotonic() - t0
    busy = np.array(backend.busy)
    period = 256 / backend.info.sample_rate_hz
    print(f"live view fuzz: {results}; per-block time median {np.median(busy) * 1e3:.2f} ms, "
          f"max {busy.max() * 1e3:.2f} ms of {period * 1e3:.1f}; memory +{grown:.0f} MB; "
          f"closed in {closing:.2f} s")
    assert not fuzzer.is_alive()
    assert results["sent"] >= min(FRAMES, 100), results
    assert result.outcome == "completed", result.reason
    assert busy.max() < 0.5 * period
    assert grown < 150, grown
    assert closing < 3
    refused = [c for c in live.commands if not c[2]]
    assert len(refused) == len(live.commands)  # no command was ever accepted


@pytest.mark.filterwarnings("ignore:connect\\(\\) must be used as a context manager")
def test_fuzzing_rig_serve_leaves_it_serving_and_stopping_in_bounded_time(tmp_path):
    runner, _, log = make_run(tmp_path, protocol_text("""\
        - dwell: {frequency: 26 Hz, excitation: 10 mN, settle: 1 s, record: 5 s}
        """))
    runner.run()
    replay = Replay(log, "127.0.0.1", 0, speed=5.0).start()
    stop = threading.Event()
    ticks = []
    server = threading.Thread(target=lambda: replay.serve(
        tick_s=0.01, until=lambda: ticks.append(1) or stop.is_set()), daemon=True)
    server.start()
    try:
        before = _rss_mb()
        results = fuzz(replay.port, FRAMES, seed=30, deadline_s=30)
        grown = _rss_mb() - before
        assert server.is_alive()  # no request stopped the replay
        n = len(ticks)
        with client(replay.port) as ws:
            assert subscribe_all(ws, services=False)[0]
        assert 0.1 <= replay.speed <= 1000  # whatever speed was asked
    finally:
        stop.set()
        server.join(5)
        t0 = time.monotonic()
        assert replay.close()
        closing = time.monotonic() - t0
    print(f"rig serve fuzz: {results}; memory +{grown:.0f} MB; closed in {closing:.2f} s")
    assert results["sent"] >= min(FRAMES, 100), results
    assert len(ticks) > n
    assert grown < 150, grown
    assert closing < 3
