"""The live view: a run served to Foxglove over its WebSocket protocol while it goes.

A subscriber (not essential: if it fails, the run goes on) that publishes the messages of
:class:`rig.subscribers.log_encoder.LogEncoder`, the same as the log, on the same topics, plus
``/status``
(the step, the segment, the time elapsed and remaining, the control values, the outcome at the
end). The server is the Foxglove SDK's (``foxglove-sdk``): it keeps a bounded queue per client
and drops a slow client's oldest messages when it fills, so no client can slow or stop the
control loop; publishing is a non-blocking hand-over to the server's own threads.

The viewer can abort the run: the service ``abort`` (Foxglove's Service Call panel, any request)
asks the engine to ramp down and end as interrupted, as Ctrl-C does.

Nothing listens unless asked (``rig run --live``); the default address is 127.0.0.1, and any
other must be given explicitly and is warned about by the command.
"""

from __future__ import annotations

import json
from collections.abc import Callable

from drivers.base import STANDARD_GRAVITY
from rig.run.records import RunEnd, RunStart
from rig.subscribers.console import ProgressTracker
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
        "outcome": {"type": "string", "description": "empty while the run goes"},
    },
}
ABORT_SERVICE = "abort"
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
                 on_abort: Callable[[str], None] | None = None, backlog: int = BACKLOG):
        self.host, self.port = host, port
        self.on_abort = on_abort
        self.backlog = backlog
        self.aborts = 0
        self._encoder = LogEncoder()
        self._tracker = ProgressTracker(self._status, every_s=0.25)
        self._server = None
        self._channels: dict = {}
        self._ctx = None

    @property
    def address(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def start(self) -> LiveView:
        import foxglove
        from foxglove import Capability, Channel, Context, Schema, Service, ServiceSchema

        ctx = self._ctx = Context()  # this run's own: nothing process-wide (kept alive)
        self._open(topic_specs(self._encoder.proto))
        self._channels[TOPIC_STATUS] = Channel(
            TOPIC_STATUS, message_encoding="json", context=ctx,
            schema=Schema(name="rig.Status", encoding="jsonschema",
                          data=json.dumps(STATUS_SCHEMA).encode()))
        abort = Service(ABORT_SERVICE, schema=ServiceSchema(ABORT_SERVICE),
                        handler=self._abort)
        self._server = foxglove.start_server(
            name="shaker rig", host=self.host, port=self.port, context=ctx,
            capabilities=[Capability.Services], services=[abort],
            supported_encodings=["json"], message_backlog_size=self.backlog)
        self.port = self._server.port  # the one bound, when 0 asked for any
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

    def _abort(self, _request) -> bytes:
        self.aborts += 1
        if self.on_abort is not None:
            self.on_abort("an abort from the live view")
        return b'{"ok": true, "message": "ramping down"}'

    def __call__(self, record) -> None:
        if self._server is None:
            return
        if isinstance(record, RunStart):  # the run's channels may widen /signals' schema
            before = self._encoder.proto
            self._encoder.prepare(record)
            if self._encoder.proto is not before:
                self._open([t for t in topic_specs(self._encoder.proto)
                            if t.message_encoding == "protobuf"])
        for m in self._encoder.encode(record):
            self._channels[m.topic].log(m.data, log_time=m.log_time)
        self._tracker(record)
        if isinstance(record, RunEnd):
            from foxglove import StatusLevel

            level = StatusLevel.Info if record.outcome == "completed" else StatusLevel.Warning
            self._server.publish_status(f"run {record.outcome}: {record.reason}", level)

    def _status(self, p) -> None:
        rate = self._encoder.rate
        self._channels[TOPIC_STATUS].log(json.dumps({
            "step": p.step, "steps": p.steps, "kind": p.kind, "segment": p.segment,
            "elapsed_s": p.elapsed_s, "remaining_s": p.remaining_s,
            "frequency_hz": p.frequency_hz, "target_g": p.target / STANDARD_GRAVITY,
            "measured_g": p.measured / STANDARD_GRAVITY, "drive_v": p.drive,
            "outcome": p.outcome,
        }).encode(), log_time=self._encoder.time_ns(int(p.elapsed_s * rate)) if rate else None)

    def close(self) -> None:
        if self._server is not None:
            self._server.stop()
            self._server = None
