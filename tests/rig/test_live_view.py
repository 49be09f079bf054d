"""The live view: ``rig run --live`` served over Foxglove's WebSocket protocol, seen by a real
client (the ``websockets`` package speaking the protocol: JSON control messages, binary message
data and service calls), and a flood by a client that never reads.

Servers bind 127.0.0.1 only; every wait is bounded; the runs are paced by the simulated rig.
"""

from __future__ import annotations

import json
import struct
import subprocess
import sys
import time

import numpy as np
import pytest
from websockets.exceptions import WebSocketException

from analysis.log_messages import LogMessages
from analysis.recording import read
from rig.subscribers.live_view import LiveView
from tests.foxglove_client import (
    OP_MESSAGE_DATA,
    OP_SERVICE_CALL,
    OP_SERVICE_RESPONSE,
    client,
    live_address,
)
from tests.rig.helpers import WrappedBackend, make_run, protocol_text

TOPICS = {"/raw", "/drive", "/signals", "/control", "/response", "/events", "/log", "/status",
          "/metadata"}  # (/prompt: only while a prompt waits; this run has none)
_connect = client


def _decode(topic: str, encoding: str, payload: bytes, proto: LogMessages):
    if encoding == "json":
        return json.loads(payload)
    cls = {"/raw": proto.raw_block, "/drive": proto.drive_block, "/signals": proto.signals}
    return cls[topic].FromString(payload)


@pytest.mark.slow
def test_run_live_serves_every_topic_and_its_abort_ramps_down(tmp_path):
    proto_path = tmp_path / "dwell.yaml"
    proto_path.write_text(protocol_text("""\
        - dwell: {frequency: 26 Hz, excitation: 10 mN, settle: 2 s, record: 40 s}
        """))
    log = tmp_path / "live.mcap"
    run = subprocess.Popen(
        [sys.executable, "-m", "rig.cli", "run", str(proto_path), "--backend", "sim:pace=1",
         "--yes", "--quiet", "--supervisor", "off", "--out", str(log),
         "--live", "127.0.0.1:0"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True)
    try:
        port, token, line = live_address(run.stderr)
        decoded = _watch_then_abort(port, token)
        out, rest = run.communicate(timeout=60)
        err = line + rest
    finally:
        if run.poll() is None:
            run.kill()
            run.communicate()
    assert set(decoded) == TOPICS, sorted(set(TOPICS) - set(decoded))
    assert len(decoded["/raw"].channels) == 3
    assert {"elapsed_s", "remaining_s", "step"} <= set(decoded["/status"])
    assert run.returncode == 130, err
    assert "live view: ws://127.0.0.1" in err
    rec = read(log)
    assert rec.outcome == "interrupted" and "live view" in rec.end["reason"]
    assert rec.duration_s < 30  # stopped long before the 44 s planned
    # the command is in the log with the client who sent it
    commands = [e for e in rec.events if e["kind"] == "live_command"]
    assert len(commands) == 1 and commands[0]["accepted"], commands
    assert commands[0]["client"].startswith("127.0.0.1:") and commands[0]["service"] == "abort"
    assert commands[0]["client"] in rec.end["reason"]
    ramp = [e for e in rec.events if e["kind"] == "ramp_down"]
    assert ramp, [e["kind"] for e in rec.events]
    assert rec.drive[-1] == 0.0 and np.max(np.abs(rec.drive[-64:])) < np.max(np.abs(rec.drive))


def _watch_then_abort(port: int, token: str) -> dict:
    """Subscribe to everything, decode a message of every topic, then call the abort."""
    proto = LogMessages()
    with _connect(port, token=token) as ws:
        channels, services, decoded = {}, {}, {}
        deadline = time.monotonic() + 30
        while set(decoded) != TOPICS and time.monotonic() < deadline:
            msg = ws.recv(timeout=10)
            if isinstance(msg, str):
                op = json.loads(msg)
                if op["op"] == "advertise":
                    new = {c["id"]: c for c in op["channels"]}
                    channels.update(new)
                    ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                        {"id": i, "channelId": i} for i in new]}))
                elif op["op"] == "advertiseServices":
                    services.update({s["name"]: s["id"] for s in op["services"]})
            elif msg[0] == OP_MESSAGE_DATA:
                sub, _t = struct.unpack_from("<IQ", msg, 1)
                ch = channels[sub]
                decoded.setdefault(ch["topic"], _decode(ch["topic"], ch["encoding"], msg[13:],
                                                        proto))
        # the viewer's abort: a service call, as Foxglove's Service Call panel makes it
        ws.send(bytes([OP_SERVICE_CALL]) + struct.pack("<III", services["abort"], 7, 4)
                + b"json" + b"{}")
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            msg = ws.recv(timeout=10)
            if isinstance(msg, bytes) and msg[0] == OP_SERVICE_RESPONSE:
                assert struct.unpack_from("<II", msg, 1) == (services["abort"], 7)
                return decoded
    pytest.fail("no answer to the abort")


class Timed(WrappedBackend):
    """Measures the engine's time per block: from a read's return to the next read."""

    def __init__(self, inner):
        super().__init__(inner)
        self.busy: list[float] = []
        self._returned = None

    def read(self, n, timeout=10.0):
        if self._returned is not None:
            self.busy.append(time.perf_counter() - self._returned)
        blk = super().read(n, timeout)
        self._returned = time.perf_counter()
        return blk


@pytest.mark.slow
def test_a_client_that_never_reads_cannot_slow_the_control_loop(tmp_path):
    live = LiveView("127.0.0.1", 0, backlog=64).start()
    try:
        with _connect(live.port, slow=True) as ws:
            op = json.loads(ws.recv(timeout=5))
            while op["op"] != "advertise":
                op = json.loads(ws.recv(timeout=5))
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": c["id"], "channelId": c["id"]} for c in op["channels"]]}))
            # from here on the client reads nothing: its socket and the server's queue fill
            runner, backend, _ = make_run(tmp_path, protocol_text("""\
                - dwell: {frequency: 26 Hz, excitation: 10 mN, settle: 1 s, record: 5 s}
                """), spec="sim:pace=1", subscribers=[live], wrap=Timed)
            result = runner.run()
            received = 0  # now drain what reached it
            try:
                while True:
                    ws.recv(timeout=1.0)
                    received += 1
            except (TimeoutError, WebSocketException):
                pass
    finally:
        live.close()
    assert result.outcome == "completed"
    busy = np.array(backend.busy)
    period = 256 / backend.info.sample_rate_hz
    print(f"per-block time with a client that never reads: median {np.median(busy) * 1e3:.2f} "
          f"ms, max {busy.max() * 1e3:.2f} ms, of a {period * 1e3:.1f} ms block; it received "
          f"{received} messages")
    assert busy.size > 80
    assert busy.max() < 0.5 * period
    # the client got messages (it was subscribed and served) and no more than was published
    assert 0 < received <= busy.size * (1 + 16 + 1 + 1 + 2) + 100


def test_the_sdks_own_messages_go_to_the_runs_log_not_the_terminal(capsys):
    import logging

    from rig.subscribers.live_gate import SdkLogRelay

    live = LiveView("127.0.0.1", 0).start()
    noted = []
    try:
        live.bind(lambda reason: None, lambda kind, message, **f: noted.append((kind, message)))
        sdk = logging.getLogger("foxglove.websocket")  # the SDK's server logs under foxglove
        sdk.error("client 1.2.3.4 sent a malformed message")
        for k in range(SdkLogRelay.LIMIT + 5):  # a flood is capped
            sdk.warning("slow client dropped %d", k)
    finally:
        live.close()
    assert noted[0] == ("live_view_sdk", "error: client 1.2.3.4 sent a malformed message")
    assert len([n for n in noted if n[0] == "live_view_sdk"]) == SdkLogRelay.LIMIT + 1
    assert noted[-1][1] == "6 more messages of the SDK not logged"
    captured = capsys.readouterr()
    assert "malformed" not in captured.err and "slow client" not in captured.err
    assert not any(isinstance(h, SdkLogRelay) for h in logging.getLogger("foxglove").handlers)
