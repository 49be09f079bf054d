"""The live view's front door: who may connect, who may command, and an end in bounded time.

Foxglove's SDK serves the live view (and ``rig serve``) but checks no ``Origin`` and knows no
token, and its ``stop()`` waits, with Python's handlers unable to run, for every client to take
its close: one viewer whose TCP window has closed kept a run from ever exiting. So the SDK's
server listens on a port of 127.0.0.1 chosen by the system, and the address people connect to
is this gate's, a relay written with the ``websockets`` package:

- **Origin**: a handshake is accepted only without an ``Origin`` header (Foxglove's desktop
  app, scripts) or from Foxglove's web app (:data:`FOXGLOVE_ORIGINS`); a page on any other site,
  which a browser would let reach loopback, is refused with 403 before it sees anything.
- **Commands need the run's token**: the address printed on the operator's console carries
  ``?token=...`` (new for each run). Without it a client may watch, not command: its service
  calls are answered with a failure and never reach the run. Every command, accepted or not,
  is handed to ``on_command`` with the client's address (the live view logs it).
- **Bounds**: at most ``max_clients`` clients (more get 503); a client with more than
  ``max_queued_bytes`` waiting to be sent loses data messages (the newest are dropped, as the
  SDK drops the oldest), and one that does not take even its control messages is dropped.
- **Latching**: a client that subscribes to a topic the view latches (``latched()``: its last
  message by topic) gets that message at once, sent by the gate for its subscription, so a
  viewer that connects late sees the status, the metadata and a prompt waiting without waiting
  for the next one (the SDK has no latching of its own).
- **Bounded end**: :meth:`close` drops every connection at once, without waiting for any close
  handshake, so the SDK's server has no client left to wait for.

What the gate cannot close: the SDK's own port (127.0.0.1, ephemeral) is reachable by another
process of this computer that finds it; such a client sees the data but cannot command (the
SDK's own service handler refuses every call that did not come through the gate).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import secrets
import struct
import threading
import time
from collections.abc import Callable
from urllib.parse import parse_qs, urlsplit

#: Origins of Foxglove's web app; a handshake without an Origin header is accepted too.
FOXGLOVE_ORIGINS = ("https://app.foxglove.dev", "https://studio.foxglove.dev",
                    "https://embed.foxglove.dev")
SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")
OP_MESSAGE_DATA, OP_SERVICE_CALL, OP_SERVICE_RESPONSE = 0x01, 0x02, 0x03
MAX_CLIENTS = 16
MAX_QUEUED_BYTES = 4 * 1024 * 1024
#: The largest message a client may send (commands and subscriptions are small).
MAX_CLIENT_MESSAGE = 1024 * 1024
CLOSE_WAIT_S = 2.0
#: The websockets package's logger for the gate: silent. What it would log (a client's handshake
#: gone wrong, a connection lost) is the client's business, not the run's terminal; and a
#: traceback formatted on this thread runs ``ast.parse`` (Python 3.11's caret lines) beside the
#: main thread's, which CPython 3.11's AST module does not bear (SystemError).
_QUIET = logging.Logger("rig.live_gate", level=logging.CRITICAL + 1)

#: What a command handler answers: ``(ok, message)``.
Command = Callable[[str, str, bool], tuple[bool, str]]
#: The latched messages: ``{topic: (payload, log time ns or None)}``.
Latched = Callable[[], dict]


def quiet_sdk_logs() -> None:
    """The SDK's server logs each malformed message and each slow client it drops at ERROR,
    through Python's logging; with no handler configured those reach the run's terminal, one
    line a frame (a client can flood it). A null handler on its logger keeps them there, for
    a program that configures logging, and off the terminal otherwise."""
    sdk = logging.getLogger("foxglove")
    if not any(isinstance(h, logging.NullHandler) for h in sdk.handlers):
        sdk.addHandler(logging.NullHandler())


class SdkLogRelay(logging.Handler):
    """The SDK's own log messages into the run's log (as ``live_view_sdk`` events, through
    the engine's thread-safe note), not onto the operator's terminal: at most :attr:`LIMIT`
    of them, then one event that counts what was left out (a client can flood them)."""

    LIMIT = 20

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.note = None  # the engine's note, once bound
        self.sent = self.dropped = 0

    def emit(self, record: logging.LogRecord) -> None:
        note = self.note
        if note is None:
            return
        if self.sent < self.LIMIT:
            self.sent += 1
            note("live_view_sdk", f"{record.levelname.lower()}: {record.getMessage()[:300]}")
        else:
            self.dropped += 1

    def close(self) -> None:
        if self.dropped and self.note is not None:
            self.note("live_view_sdk", f"{self.dropped} more messages of the SDK not logged")
        super().close()


def new_token() -> str:
    return secrets.token_urlsafe(12)


class LiveGate:
    """Relays clients on ``host:port`` to the SDK server on ``127.0.0.1:upstream_port``.

    ``on_command(address, service, authorised)`` is called for each service call a client
    makes (from the gate's thread) and answers ``(ok, message)``; the gate sends that answer
    itself: no call goes on to the SDK's server.
    """

    def __init__(self, host: str, port: int, upstream_port: int, *, token: str | None,
                 on_command: Command | None = None, latched: Latched | None = None,
                 max_clients: int = MAX_CLIENTS,
                 max_queued_bytes: int = MAX_QUEUED_BYTES,
                 origins: tuple[str, ...] = FOXGLOVE_ORIGINS):
        self.host, self.port, self.upstream_port = host, port, upstream_port
        self.token = token
        self.on_command = on_command
        self.latched = latched
        self.max_clients, self.max_queued_bytes = max_clients, max_queued_bytes
        self.origins = origins
        self.refused = 0  # handshakes refused (origin, client cap)
        self.dropped_messages = 0
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._server = None
        self._clients: set = set()
        self._ready = threading.Event()
        self._error: BaseException | None = None

    # ---- life ------------------------------------------------------------------------------

    def start(self) -> LiveGate:
        self._thread = threading.Thread(target=self._main, name="live-gate", daemon=True)
        self._thread.start()
        self._ready.wait(10)
        if self._error is not None:
            raise self._error
        if not self._ready.is_set():
            raise OSError("the live view's gate did not start within 10 s")
        return self

    def _main(self) -> None:
        loop = self._loop = asyncio.new_event_loop()
        try:
            loop.run_until_complete(self._open())
        except BaseException as exc:  # noqa: BLE001 - handed to start()
            self._error = exc
            self._ready.set()
            loop.close()
            return
        self._ready.set()
        try:
            loop.run_forever()
        finally:
            loop.close()

    async def _open(self) -> None:
        from websockets.asyncio.server import serve

        self._server = await serve(
            self._serve, self.host, self.port, origins=[None, *self.origins],
            subprotocols=list(SUBPROTOCOLS), process_request=self._admit,
            max_size=MAX_CLIENT_MESSAGE, max_queue=16,
            # above the data cap, so a send never waits for a slow client to drain: data is
            # dropped at the cap (_downstream) before the transport would push back
            write_limit=2 * self.max_queued_bytes, close_timeout=1.0, ping_interval=None,
            compression=None, logger=_QUIET)
        self.port = self._server.sockets[0].getsockname()[1]

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    @property
    def command_url(self) -> str:
        return f"{self.url}/?token={self.token}" if self.token else self.url

    def close(self, timeout: float = CLOSE_WAIT_S) -> bool:
        """Drop every connection and stop listening, within ``timeout``; False if the gate's
        thread had not finished by then (it is a daemon: it cannot keep the process alive)."""
        loop, thread = self._loop, self._thread
        if loop is None or thread is None or not thread.is_alive():
            return True
        with contextlib.suppress(RuntimeError):  # the loop closed already
            asyncio.run_coroutine_threadsafe(self._shutdown(), loop)
        thread.join(timeout)
        return not thread.is_alive()

    async def _shutdown(self) -> None:
        if self._server is not None:
            # the listening socket closes now (websockets' own close() defers it to a task,
            # which the cancellation below would cut short, leaving the port listening)
            self._server.server.close()
        for conn in list(self._clients):
            conn.transport.abort()  # no close handshake: a stalled client cannot hold us
        self._clients.clear()
        tasks = [t for t in asyncio.all_tasks() if t is not asyncio.current_task()]
        for task in tasks:
            task.cancel()
        if tasks:  # each client's relay ends at once: its transports are gone
            await asyncio.wait(tasks, timeout=CLOSE_WAIT_S / 2)
        asyncio.get_running_loop().stop()

    # ---- one client ------------------------------------------------------------------------

    def _admit(self, conn, request):
        if len(self._clients) >= self.max_clients:
            self.refused += 1
            return conn.respond(503, f"at most {self.max_clients} viewers at a time\n")
        return None

    def _authorised(self, conn) -> bool:
        if self.token is None:
            return True
        query = parse_qs(urlsplit(conn.request.path).query)
        given = query.get("token", [""])[0]
        return secrets.compare_digest(given.encode(), self.token.encode())

    async def _serve(self, conn) -> None:
        from websockets.asyncio.client import connect

        address = "{}:{}".format(*conn.remote_address[:2])
        authorised = self._authorised(conn)
        self._clients.add(conn)
        services: dict[int, str] = {}
        topics: dict[int, str] = {}  # channel id -> topic, as the SDK advertised them
        try:
            async with connect(f"ws://127.0.0.1:{self.upstream_port}",
                               subprotocols=[conn.subprotocol] if conn.subprotocol else None,
                               max_size=None, max_queue=None, ping_interval=None,
                               compression=None, close_timeout=1.0, logger=_QUIET) as up:
                down = asyncio.create_task(self._downstream(up, conn, services, topics))
                try:
                    await self._upstream(conn, up, services, topics, address, authorised)
                finally:
                    down.cancel()
                    with contextlib.suppress(asyncio.CancelledError, Exception):
                        await down
        except Exception:  # noqa: BLE001 - one client's end, whatever it is, is not the run's
            pass
        finally:
            self._clients.discard(conn)
            conn.transport.abort()

    async def _downstream(self, up, conn, services: dict[int, str],
                          topics: dict[int, str]) -> None:
        """The SDK's messages to the client; data messages are dropped while too many bytes
        wait for it, and a client that cannot take a control message in time is dropped."""
        try:
            async for msg in up:
                if isinstance(msg, str):
                    _note_services(msg, services, topics)
                    await asyncio.wait_for(conn.send(msg), timeout=5.0)
                elif conn.transport.get_write_buffer_size() > self.max_queued_bytes:
                    self.dropped_messages += 1
                else:
                    await asyncio.wait_for(conn.send(msg), timeout=5.0)
        finally:  # the server or this client is gone: so is the connection
            conn.transport.abort()

    async def _upstream(self, conn, up, services, topics, address: str,
                        authorised: bool) -> None:
        """The client's messages to the SDK; service calls are answered here, and a new
        subscription to a latched topic gets its last message."""
        async for msg in conn:
            if isinstance(msg, bytes) and msg[:1] == bytes([OP_SERVICE_CALL]):
                await conn.send(self._call(msg, services, address, authorised))
                continue
            await up.send(msg)
            if isinstance(msg, str) and self.latched is not None and '"subscribe"' in msg:
                for frame in _latched_frames(msg, topics, self.latched()):
                    await asyncio.wait_for(conn.send(frame), timeout=5.0)

    def _call(self, msg: bytes, services: dict[int, str], address: str, authorised: bool):
        try:
            service_id, call_id, n = struct.unpack_from("<III", msg, 1)
        except struct.error:
            return json.dumps({"op": "status", "level": 2, "message": "malformed service call"})
        name = services.get(service_id, f"service {service_id}")
        if self.on_command is None:
            ok, text = False, "this server takes no commands"
        else:
            ok, text = self.on_command(address, name, authorised)
        if not ok:
            return json.dumps({"op": "serviceCallFailure", "serviceId": service_id,
                               "callId": call_id, "message": text})
        body = json.dumps({"ok": True, "message": text}).encode()
        return (bytes([OP_SERVICE_RESPONSE]) + struct.pack("<III", service_id, call_id, 4)
                + b"json" + body)


def _note_services(text: str, services: dict[int, str], topics: dict[int, str]) -> None:
    """Keep the names of the services and the topics of the channels the SDK advertises (to
    name a client's calls, and to know what it subscribes to)."""
    if '"advertise' not in text:
        return
    with contextlib.suppress(ValueError, TypeError, KeyError, AttributeError):
        op = json.loads(text)
        if op["op"] == "advertiseServices":
            for s in op["services"]:
                services[int(s["id"])] = str(s["name"])
        elif op["op"] == "advertise":
            for c in op["channels"]:
                topics[int(c["id"])] = str(c["topic"])


def _latched_frames(text: str, topics: dict[int, str], latched: dict) -> list[bytes]:
    """The message-data frames a ``subscribe`` earns: the last message of each latched topic,
    for the client's subscription id."""
    frames = []
    with contextlib.suppress(ValueError, TypeError, KeyError, AttributeError):
        op = json.loads(text)
        if op.get("op") != "subscribe":
            return []
        for sub in op["subscriptions"]:
            last = latched.get(topics.get(int(sub["channelId"]), ""))
            if last is not None:
                payload, log_time = last
                frames.append(bytes([OP_MESSAGE_DATA]) + struct.pack(
                    "<IQ", int(sub["id"]), log_time if log_time is not None else time.time_ns())
                    + payload)
    return frames
