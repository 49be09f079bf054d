"""The live view: a run served to Foxglove over its WebSocket protocol while it goes.

A subscriber (not essential: if it fails, the run goes on) that publishes the messages of
:class:`rig.subscribers.log_encoder.LogEncoder`, the same as the log, on the same topics, plus
``/status`` (the step, the segment, the time elapsed and remaining, the control values, a hold,
the operator's level offset, a prompt waiting, the outcome at the end), ``/metadata`` (the
protocol, the specimen, the plan, the audit trail and the rig file's revision) and ``/prompt``
(the protocol's prompt while it waits, and how it was answered). These three are **latched**:
a viewer that connects late gets the last of each at once. The server is the Foxglove SDK's
(``foxglove-sdk``): it keeps a bounded queue per client and drops a slow client's oldest
messages when it fills, so no client can slow or stop the control loop; publishing is a
non-blocking hand-over to the server's own threads.

The viewer commands the run through services (Foxglove's Service Call panel, any request):

- ``abort`` asks the engine to ramp down and end as interrupted, as Ctrl-C does; an abort that
  comes before the engine exists (during start-up) is kept and stops the run before anything
  is driven;
- ``confirm`` and ``decline`` answer the prompt waiting (``rig.subscribers.live_prompt``; the
  log says ``by: remote`` with the client's address);
- ``hold``, ``resume``, ``level_up`` and ``level_down`` (:mod:`rig.run.operator_requests`).

A command after the run's end is answered that it came too late, one that cannot apply now
with the reason (never "ok" without effect). Clients connect through
:class:`rig.subscribers.live_gate.LiveGate` (Foxglove's origins only; commands need the run's
token; bounded clients, queues and end); every command, accepted or refused, is noted with the
client's address in the run's events (``live_command``).

Nothing listens unless asked (``rig run --live``); the default address is 127.0.0.1, and any
other must be given explicitly and is warned about by the command.
"""

from __future__ import annotations

import json
import logging
import threading
from collections.abc import Callable

from drivers.base import STANDARD_GRAVITY
from rig.run.operator_requests import REQUESTS
from rig.run.records import Event, RunEnd, RunStart
from rig.subscribers.console import ProgressTracker
from rig.subscribers.live_prompt import PROMPT_SCHEMA, TOPIC_PROMPT, RemotePrompter
from rig.subscribers.log_encoder import LogEncoder, topic_specs

TOPIC_STATUS = "/status"
STATUS_SCHEMA = {
    "type": "object",
    "properties": {
        "step": {"type": "integer"}, "steps": {"type": "integer"},
        "kind": {"type": "string"}, "segment": {"type": "string"},
        "elapsed_s": {"type": "number"}, "remaining_s": {"type": "number"},
        "frequency_hz": {"type": "number"}, "target_g": {"type": "number"},
        "measured_g": {"type": "number"}, "drive_v": {"type": "number"},
        "held": {"type": "boolean", "description": "the operator holds the schedule"},
        "level_db": {"type": "number", "description": "the operator's level offset"},
        "prompt": {"type": "string", "description": "the prompt waiting (empty: none)"},
        "outcome": {"type": "string", "description": "empty while the run goes"},
    },
}
TOPIC_METADATA = "/metadata"
METADATA_SCHEMA = {"type": "object", "description": "the run's metadata, as the log's records"}
#: Topics whose last message a viewer that connects late gets at once.
LATCHED = (TOPIC_STATUS, TOPIC_METADATA, TOPIC_PROMPT)
ABORT_SERVICE = "abort"
PROMPT_SERVICES = ("confirm", "decline")
SERVICES = (ABORT_SERVICE, *PROMPT_SERVICES, *REQUESTS)
#: Messages buffered per client before its oldest are dropped.
BACKLOG = 1024
DEFAULT_PORT = 8765


def parse_address(text: str | None) -> tuple[str, int]:
    """``HOST:PORT``, ``PORT`` or nothing (127.0.0.1:8765)."""
    if not text:
        return "127.0.0.1", DEFAULT_PORT
    host, _, port = text.rpartition(":")
    try:
        number = int(port)
    except ValueError:
        raise ValueError(f"--live {text!r}: expected HOST:PORT, e.g. 127.0.0.1:8765") from None
    if not 0 <= number < 65536:
        raise ValueError(f"--live {text!r}: port {number} is not 0-65535")
    return host or "127.0.0.1", number


class LiveView:
    """Serves one run. ``start()`` opens the server (before the run, so a viewer can connect
    first); records then flow in as for any subscriber; ``close()`` stops the server."""

    name = "live view"
    essential = False

    def __init__(self, host: str = "127.0.0.1", port: int = DEFAULT_PORT, *,
                 on_abort: Callable[[str], None] | None = None, backlog: int = BACKLOG,
                 token: str | None = "new", max_clients: int | None = None):
        from rig.subscribers.live_gate import MAX_CLIENTS, new_token

        self.host, self.port = host, port
        self.backlog = backlog
        self.token = new_token() if token == "new" else token
        self.max_clients = max_clients or MAX_CLIENTS
        self.aborts = 0
        #: the commands clients sent: (address, service, accepted, answer)
        self.commands: list[tuple[str, str, bool, str]] = []
        self._lock = threading.Lock()
        self._stop_fn = on_abort
        self._note_fn: Callable[..., None] | None = None
        self._request_fn: Callable[[str, str], tuple[bool, str]] | None = None
        self._pending: str | None = None
        self._ended: str | None = None
        self._latched: dict[str, tuple[bytes, int | None]] = {}
        self._held, self._level_db, self._prompt = False, 0.0, ""
        self._relay = None  # the SDK's log messages into the run's log, while serving
        #: answers the protocol's prompts from the live view (asked beside the terminal)
        self.remote = RemotePrompter(self._publish_prompt)
        self._encoder = LogEncoder()
        self._tracker = ProgressTracker(self._status, every_s=0.25)
        self._server = None
        self._gate = None
        self._channels: dict = {}
        self._ctx = None

    @property
    def address(self) -> str:
        """Where to watch (``ws://HOST:PORT``)."""
        return f"ws://{self.host}:{self.port}"

    @property
    def command_address(self) -> str:
        """Where to watch and command: the address with the run's token."""
        return self._gate.command_url if self._gate is not None else self.address

    def bind(self, stop: Callable[[str], None], note: Callable[..., None] | None = None,
             request: Callable[[str, str], tuple[bool, str]] | None = None) -> None:
        """The engine's stop, its thread-safe event note and its operator requests
        (``Engine.requests.ask``) from now on; an abort that came before (during start-up) is
        passed on at once."""
        with self._lock:
            self._stop_fn, self._note_fn, self._request_fn = stop, note, request
            if self._relay is not None:
                self._relay.note = note
            pending, self._pending = self._pending, None
            noted = list(self.commands)
        if note is not None:
            for address, service, accepted, answer in noted:
                note("live_command", f"{service} from {address}: {answer}", client=address,
                     service=service, accepted=accepted)
        if pending is not None:
            stop(pending)

    def prompter(self, local=None):
        """The prompter of a run with this view: ``local`` (the terminal, ``--yes``; None: no
        terminal) and this view's :attr:`remote`; the first to answer answers."""
        from rig.run.prompts import FirstAnswer

        return FirstAnswer(*([local] if local is not None else []), self.remote)

    def start(self) -> LiveView:
        import foxglove
        from foxglove import Capability, Channel, Context, Schema, Service, ServiceSchema

        from rig.subscribers.live_gate import LiveGate, SdkLogRelay, quiet_sdk_logs

        quiet_sdk_logs()
        self._relay = SdkLogRelay()
        logging.getLogger("foxglove").addHandler(self._relay)
        ctx = self._ctx = Context()  # this run's own: nothing process-wide (kept alive)
        self._open(topic_specs(self._encoder.proto))
        for topic, name, schema in ((TOPIC_STATUS, "rig.Status", STATUS_SCHEMA),
                                    (TOPIC_METADATA, "rig.Metadata", METADATA_SCHEMA),
                                    (TOPIC_PROMPT, "rig.Prompt", PROMPT_SCHEMA)):
            self._channels[topic] = Channel(
                topic, message_encoding="json", context=ctx,
                schema=Schema(name=name, encoding="jsonschema", data=json.dumps(schema).encode()))
        # advertised so the viewer's panel offers them; the gate answers every call itself
        services = [Service(name, schema=ServiceSchema(name), handler=_around_the_gate)
                    for name in SERVICES]
        self._server = foxglove.start_server(
            name="shaker rig", host="127.0.0.1", port=0, context=ctx,
            capabilities=[Capability.Services], services=services,
            supported_encodings=["json"], message_backlog_size=self.backlog)
        try:
            self._gate = LiveGate(self.host, self.port, self._server.port, token=self.token,
                                  on_command=self._command, latched=self.latched,
                                  max_clients=self.max_clients).start()
        except BaseException:
            self._server.stop()
            self._server = None
            raise
        self.port = self._gate.port  # the one bound, when 0 asked for any
        return self

    def _open(self, specs) -> None:
        from foxglove import Channel, Schema

        for spec in specs:
            old = self._channels.pop(spec.topic, None)
            if old is not None:
                old.close()
            self._channels[spec.topic] = Channel(
                spec.topic, message_encoding=spec.message_encoding, context=self._ctx,
                schema=Schema(name=spec.schema_name, encoding=spec.schema_encoding,
                              data=spec.schema))

    def _command(self, address: str, service: str, authorised: bool) -> tuple[bool, str]:
        """A client's service call (from the gate's thread): ``(accepted, answer)``."""
        with self._lock:
            ok, answer = False, ""
            if service not in SERVICES:
                answer = f"no service {service!r}"
            elif not authorised:
                answer = ("commands need the run's token: connect with the address printed on "
                          "the operator's console")
            elif self._ended is not None:
                answer = f"the run has already ended ({self._ended})"
            elif service == ABORT_SERVICE:
                ok, self.aborts = True, self.aborts + 1
                answer = ("ramping down" if self._stop_fn is not None else
                          "the run will stop before it drives")
            stop, note, request = self._stop_fn, self._note_fn, self._request_fn
        if not answer:  # the prompt's and the engine's own answers, outside the view's lock
            if service in PROMPT_SERVICES:
                ok, answer = self.remote.reply(address, service == "confirm")
            elif request is None:
                answer = "the run has not started yet"
            else:
                ok, answer = request(service, address)
        reason = f"an abort from the live view (client {address})"
        with self._lock:
            self.commands.append((address, service, ok, answer))
            if ok and service == ABORT_SERVICE and stop is None and self._pending is None:
                self._pending = reason
        if note is not None:
            note("live_command", f"{service} from {address}: {answer}", client=address,
                 service=service, accepted=ok)
        if ok and service == ABORT_SERVICE and stop is not None:
            stop(reason)
        return ok, answer

    # ---- latched topics ------------------------------------------------------------------

    def _log_latched(self, topic: str, data: bytes, log_time: int | None) -> None:
        with self._lock:
            self._latched[topic] = (data, log_time)
        self._channels[topic].log(data, log_time=log_time)

    def latched(self) -> dict[str, tuple[bytes, int | None]]:
        """The last message of each latched topic (the gate sends them to a new subscriber)."""
        with self._lock:
            return dict(self._latched)

    def _publish_prompt(self, state: dict) -> None:
        self._prompt = state["text"] if state["waiting"] else ""
        if self._server is not None:
            self._log_latched(TOPIC_PROMPT, json.dumps(state).encode(), None)
            self._status_again()

    def __call__(self, record) -> None:
        if self._server is None:
            return
        if isinstance(record, RunStart):  # the run's channels may widen /signals' schema
            before = self._encoder.proto
            self._encoder.prepare(record)
            if self._encoder.proto is not before:
                self._open([t for t in topic_specs(self._encoder.proto)
                            if t.message_encoding == "protobuf"])
            self._log_latched(TOPIC_METADATA, metadata_json(record), None)
        for m in self._encoder.encode(record):
            self._channels[m.topic].log(m.data, log_time=m.log_time)
        self._tracker(record)
        if isinstance(record, Event) and record.kind in ("hold", "resume", "level",
                                                         "step_start"):
            if record.kind == "level":
                self._level_db = float(record.fields.get("offset_db", 0.0))
            elif record.kind != "step_start":
                self._held = record.kind == "hold"
            self._status_again()
        if isinstance(record, RunEnd):
            from foxglove import StatusLevel

            with self._lock:
                self._ended = record.outcome

            level = StatusLevel.Info if record.outcome == "completed" else StatusLevel.Warning
            self._server.publish_status(f"run {record.outcome}: {record.reason}", level)

    def _status(self, p) -> None:
        rate = self._encoder.rate
        self._log_latched(TOPIC_STATUS, json.dumps({
            "step": p.step, "steps": p.steps, "kind": p.kind, "segment": p.segment,
            "elapsed_s": p.elapsed_s, "remaining_s": p.remaining_s,
            "frequency_hz": p.frequency_hz, "target_g": p.target / STANDARD_GRAVITY,
            "measured_g": p.measured / STANDARD_GRAVITY, "drive_v": p.drive,
            "held": self._held, "level_db": self._level_db, "prompt": self._prompt,
            "outcome": p.outcome,
        }).encode(), self._encoder.time_ns(int(p.elapsed_s * rate)) if rate else None)

    def _status_again(self) -> None:
        """The status at once (a hold, a level step, a prompt: no control update comes while
        a prompt waits)."""
        if self._server is not None and self._encoder.rate:
            self._status(self._tracker.now())

    def close(self) -> bool:
        """Stop serving within a bounded time, whatever the clients do: the gate drops every
        connection first, so the SDK's server has none to wait for. False if a part did not
        end in time (its threads cannot keep the process alive)."""
        done = True
        if self._gate is not None:
            done = self._gate.close()
            self._gate = None
        if self._server is not None:
            done = stop_within(self._server.stop) and done
            self._server = None
        relay = self._relay
        if relay is not None:  # what the SDK logged is the run's; its logger is left as found
            logging.getLogger("foxglove").removeHandler(relay)
            relay.close()
            self._relay = None
        return done


def stop_within(stop: Callable[[], None], timeout: float = 2.0) -> bool:
    """Call ``stop`` in a daemon thread and wait at most ``timeout``: the SDK's ``stop()`` waits
    with the GIL released, where no signal handler of this process could run."""
    t = threading.Thread(target=stop, name="live-stop", daemon=True)
    t.start()
    t.join(timeout)
    return not t.is_alive()


def metadata_json(start: RunStart) -> bytes:
    """``/metadata``: what the log's metadata records say of the run, as one JSON message."""
    m = start.metadata
    return json.dumps({
        "run": m.run.model_dump(mode="json"), "specimen": m.specimen.model_dump(mode="json"),
        "plan": [{"step": s.index + 1, "kind": s.kind, "summary": s.summary,
                  "duration_s": s.duration_s} for s in m.plan.steps],
        "channels": {k: c.model_dump(mode="json") for k, c in m.channels.items()},
        **{name: dict(rec) for name, rec in m.records.items()
           if name in ("audit", "rig", "safety")},
    }, default=str).encode()


def _around_the_gate(_request) -> bytes:
    """A call that reached the SDK's own port without the gate: refused."""
    raise PermissionError("commands go through the live view's published address")
