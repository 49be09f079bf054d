"""The live view's operator column seen by real clients (the ``websockets`` package speaking
Foxglove's protocol): the prompt answered from the live view, hold, resume and a level step,
each logged with the client; the latched status, metadata and prompt that a late joiner gets
at once; a watcher without the token refused. Servers bind 127.0.0.1; every wait is bounded.

The run waits for its prompt on the simulated rig's virtual clock (nothing runs), then plays
its dwell paced to real time so that the clients can act while it goes."""

from __future__ import annotations

import json
import struct
import subprocess
import sys
import time

import pytest

from analysis.recording import read
from tests.foxglove_client import OP_MESSAGE_DATA, client, live_address
from tests.rig.helpers import protocol_text

PROMPT = "mount the 42.1 kN/m spring, then confirm"


class Viewer:
    """A client subscribed to every JSON topic, keeping the last message of each."""

    def __init__(self, port: int, token: str | None = None):
        self.ws = client(port, token=token).__enter__()
        self.channels: dict[int, dict] = {}
        self.services: dict[str, int] = {}
        self.last: dict[str, dict] = {}
        self.seen: dict[str, list[dict]] = {}
        self._call = 100

    def close(self):
        self.ws.__exit__(None, None, None)

    def _take(self, msg) -> None:
        if isinstance(msg, str):
            op = json.loads(msg)
            if op["op"] == "advertise":
                new = {c["id"]: c for c in op["channels"] if c["encoding"] == "json"}
                self.channels.update(new)
                if new:
                    self.ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                        {"id": i, "channelId": i} for i in new]}))
            elif op["op"] == "advertiseServices":
                self.services.update({s["name"]: s["id"] for s in op["services"]})
        elif msg[0] == OP_MESSAGE_DATA:
            sub, _ = struct.unpack_from("<IQ", msg, 1)
            topic = self.channels[sub]["topic"]
            self.last[topic] = json.loads(msg[13:])
            self.seen.setdefault(topic, []).append(self.last[topic])

    def wait(self, topic: str, ok=lambda m: True, timeout: float = 30) -> dict:
        deadline = time.monotonic() + timeout
        while not (topic in self.last and ok(self.last[topic])):
            if time.monotonic() > deadline:
                pytest.fail(f"no {topic} message as expected; last: {self.last.get(topic)}")
            self._take(self.ws.recv(timeout=timeout))
        return self.last[topic]

    def call(self, service: str):
        deadline = time.monotonic() + 10
        while service not in self.services and time.monotonic() < deadline:
            self._take(self.ws.recv(timeout=10))
        self._call += 1
        self.ws.send(_call_bytes(self.services[service], self._call))
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            msg = self.ws.recv(timeout=20)
            if isinstance(msg, bytes) and msg[0] == 0x03:
                sid, cid, n = struct.unpack_from("<III", msg, 1)
                if cid == self._call:
                    return True, json.loads(msg[13 + n:])["message"]
            elif isinstance(msg, str) and json.loads(msg).get("op") == "serviceCallFailure":
                op = json.loads(msg)
                if op["callId"] == self._call:
                    return False, op["message"]
            self._take(msg)
        pytest.fail(f"no answer to {service}")


def _call_bytes(service_id: int, call_id: int) -> bytes:
    return bytes([0x02]) + struct.pack("<III", service_id, call_id, 4) + b"json" + b"{}"


@pytest.mark.slow
def test_prompt_hold_resume_and_level_from_the_live_view_and_latching(tmp_path):
    proto = tmp_path / "dwell.yaml"
    proto.write_text(protocol_text(f"""\
        - prompt: {PROMPT}
        - dwell: {{frequency: 26 Hz, excitation: 10 mN, settle: 4 s, record: 60 s}}
        """))
    log = tmp_path / "live.mcap"
    run = subprocess.Popen(
        [sys.executable, "-m", "rig.cli", "run", str(proto), "--backend", "sim:pace=1",
         "--quiet", "--supervisor", "off", "--out", str(log), "--live", "127.0.0.1:0",
         "--operator", "Ada"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True)
    viewers = []
    try:
        port, token, _ = live_address(run.stderr)
        a = Viewer(port, token)
        viewers.append(a)
        # the prompt waits (nothing runs): it is on /prompt, in /status, and the metadata too
        waiting = a.wait("/prompt", lambda m: m["waiting"])
        assert waiting["text"] == PROMPT and waiting["asked_utc"].endswith("UTC")
        meta = a.wait("/metadata")
        assert meta["run"]["protocol"] == "test" and meta["audit"]["operator"] == "Ada"
        assert a.wait("/status", lambda m: m["prompt"] == PROMPT)["step"] == 1
        assert a.call("confirm") == (True, f"confirmed: {PROMPT}")
        assert a.call("confirm") == (False, "no prompt waits for an answer")
        # the dwell: hold once it controls at its level (not during the loop check)
        a.wait("/status", lambda m: m["segment"] in ("settle", "record"), timeout=40)
        ok, answer = a.call("hold")
        assert ok, answer
        a.wait("/status", lambda m: m["held"])
        assert a.call("level_up") == (True, "level +1 dB at the next block")
        a.wait("/status", lambda m: m["level_db"] == 1.0)
        assert a.call("resume")[0]
        a.wait("/status", lambda m: not m["held"])
        # a late joiner without the token: everything latched at once, and no command
        b = Viewer(port)
        viewers.append(b)
        late = b.wait("/status", timeout=10)
        assert late["level_db"] == 1.0 and late["held"] is False and late["step"] == 2
        assert b.wait("/metadata", timeout=10)["audit"]["operator"] == "Ada"
        assert b.wait("/prompt", timeout=10)["answer"].startswith("confirmed from the live "
                                                                   "view (127.0.0.1:")
        ok, refused = b.call("hold")
        assert not ok and "token" in refused
        assert a.call("abort") == (True, "ramping down")
        out, err = run.communicate(timeout=60)
    finally:
        for v in viewers:
            v.close()
        if run.poll() is None:
            run.kill()
            run.communicate()
    assert run.returncode == 130, err
    rec = read(log)
    assert rec.outcome == "interrupted"
    confirmed = next(e for e in rec.events if e["kind"] == "prompt_confirmed")
    assert confirmed["by"] == "remote" and confirmed["client"].startswith("127.0.0.1:")
    kinds = [e["kind"] for e in rec.events]
    for kind in ("hold", "level", "resume"):
        assert kind in kinds, kinds
    hold = next(e for e in rec.events if e["kind"] == "hold")
    assert hold["client"] == confirmed["client"]
    commands = [(e["service"], e["accepted"]) for e in rec.events if e["kind"] == "live_command"]
    assert commands == [("confirm", True), ("confirm", False), ("hold", True),
                        ("level_up", True), ("resume", True), ("hold", False),
                        ("abort", True)], commands
