"""A test's own Foxglove WebSocket client (the ``websockets`` package speaking the protocol:
JSON control messages, binary message data and service calls), for the live view and
``rig serve``. Every wait is bounded."""

from __future__ import annotations

import json
import socket
import struct
import time

from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"  # the SDK server's protocol (Foxglove speaks it)
OP_MESSAGE_DATA, OP_SERVICE_CALL, OP_SERVICE_RESPONSE = 0x01, 0x02, 0x03


def client(port: int, *, slow: bool = False, token: str | None = None, origin=None,
           open_timeout: float = 5):
    """A client of a server that is listening; ``slow``: one that takes almost nothing off the
    network (a 4 KiB receive buffer, at most one message queued), so the server's queue for it
    fills."""
    sock = None
    if slow:
        sock = socket.socket()
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        sock.connect(("127.0.0.1", port))
    query = f"/?token={token}" if token else ""
    return connect(f"ws://127.0.0.1:{port}{query}", subprotocols=[SUBPROTOCOL], sock=sock,
                   open_timeout=open_timeout, max_size=None, max_queue=1 if slow else 16,
                   origin=origin, ping_interval=None)


def subscribe_all(ws, timeout: float = 10, services: bool = True) -> tuple[dict, dict]:
    """Wait for the channels (and, with ``services``, the services) and subscribe to every
    channel: ``(channels by id, service ids by name)``."""
    channels, names, want = {}, {}, services
    deadline = time.monotonic() + timeout
    while (not channels or (want and not names)) and time.monotonic() < deadline:
        frame = ws.recv(timeout=timeout)
        if isinstance(frame, bytes):  # a binary op (the server's time, data): not a JSON one
            continue
        op = json.loads(frame)
        if op["op"] == "advertise":
            channels.update({c["id"]: c for c in op["channels"]})
        elif op["op"] == "advertiseServices":
            names.update({s["name"]: s["id"] for s in op["services"]})
    ws.send(json.dumps({"op": "subscribe", "subscriptions": [
        {"id": i, "channelId": i} for i in channels]}))
    return channels, names


def service_call(service_id: int, call_id: int, body: bytes = b"{}") -> bytes:
    return (bytes([OP_SERVICE_CALL]) + struct.pack("<III", service_id, call_id, 4) + b"json"
            + body)


def call_and_wait(ws, service_id: int, call_id: int = 7, timeout: float = 20):
    """Call a service and return its answer: ``(True, body)`` for a response, ``(False,
    message)`` for a failure."""
    ws.send(service_call(service_id, call_id))
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        msg = ws.recv(timeout=timeout)
        if isinstance(msg, bytes) and msg[0] == OP_SERVICE_RESPONSE:
            sid, cid, n = struct.unpack_from("<III", msg, 1)
            assert (sid, cid) == (service_id, call_id)
            return True, json.loads(msg[13 + n:])
        if isinstance(msg, str):
            op = json.loads(msg)
            if op["op"] == "serviceCallFailure" and op["callId"] == call_id:
                return False, op["message"]
    raise TimeoutError("no answer to the service call")


def live_address(stderr) -> tuple[int, str, str]:
    """Wait for ``rig run --live``'s line naming its address (reading the process's stderr):
    ``(port, token, the line)``; a failure if it never comes."""
    import pytest

    for line in stderr:  # the server listens once the command says so
        if "live view: ws://" in line:
            break
    else:
        pytest.fail("rig run never said where the live view is")
    port = int(line.split("ws://127.0.0.1:", 1)[1].split()[0])
    return port, line.rsplit("?token=", 1)[1].split()[0], line
