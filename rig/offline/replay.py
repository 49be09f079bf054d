"""``rig serve LOG``: a finished log replayed to Foxglove over its WebSocket protocol, with
playback control (play, pause, speed, seek from Foxglove's playback bar).

The log's messages are read once (its own topics, schemas and log times) and published in
log-time order as the replay clock passes them. The replay clock is the log's time: it advances
by the wall time elapsed times the speed while playing; a seek moves it and the next messages
are those from there. The server is foxglove-sdk's, as for the live view (bounded per-client
queues, 127.0.0.1 unless asked otherwise).
"""

from __future__ import annotations

import bisect
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from foxglove.websocket import ServerListener  # rig.offline.replay is imported by rig serve only

#: Largest share of messages published in one tick, so a seek far ahead does not flood.
MAX_PER_TICK = 20_000
#: The fastest playback a client or ``--speed`` may ask for (times real time).
MAX_SPEED = 1000.0


@dataclass(frozen=True)
class _Topic:
    topic: str
    message_encoding: str
    schema_name: str
    schema_encoding: str
    schema: bytes


#: The most message bytes a replay holds in memory (a 2.2 h level sweep's log is about 0.5 GB).
MAX_REPLAY_BYTES = 2 << 30


def read_messages(path: Path) -> tuple[list[_Topic], list[int], list[tuple[str, bytes]]]:
    """The log's topics and its messages in log-time order (times, (topic, data)), read as
    every log is (:mod:`analysis.logstream`: a regular file, every record and chunk bounded),
    and at most :data:`MAX_REPLAY_BYTES` of messages."""
    from mcap.records import Channel, Message, Schema

    from analysis.logformat import LogError
    from analysis.logstream import open_log, records

    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    topics: dict[str, _Topic] = {}
    rows, held = [], 0
    with open_log(str(path)) as fh:
        for rec in records(fh):
            if isinstance(rec, Schema):
                schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                channels[rec.id] = rec
            elif isinstance(rec, Message):
                channel = channels.get(rec.channel_id)
                if channel is None:
                    raise LogError(f"{path}: a message on channel {rec.channel_id}, which the "
                                   "log never declared")
                if channel.topic not in topics:
                    schema = schemas.get(channel.schema_id)
                    topics[channel.topic] = _Topic(
                        channel.topic, channel.message_encoding,
                        schema.name if schema else "", schema.encoding if schema else "",
                        bytes(schema.data) if schema else b"")
                held += len(rec.data)
                if held > MAX_REPLAY_BYTES:
                    raise LogError(f"{path}: more than {MAX_REPLAY_BYTES >> 30} GiB of "
                                   "messages: too large to replay")
                rows.append((rec.log_time, channel.topic, bytes(rec.data)))
    rows.sort(key=lambda r: r[0])  # stable: the order written where times are equal
    return list(topics.values()), [r[0] for r in rows], [(r[1], r[2]) for r in rows]


class Replay:
    """One log served for replay. ``start()`` opens the server; ``tick(now)`` publishes what
    the replay clock passed since the last tick (``serve()`` ticks until stopped)."""

    def __init__(self, path: str | Path, host: str = "127.0.0.1", port: int = 8765, *,
                 clock: Callable[[], float] = time.monotonic, speed: float = 1.0):
        self.path = Path(path)
        self.host, self.port = host, port
        self.clock = clock
        self.speed = speed
        self.topics, self.times, self.messages = read_messages(self.path)
        if not self.times:
            raise ValueError(f"{self.path}: the log holds no messages to replay")
        self.start_ns, self.end_ns = self.times[0], self.times[-1]
        self.current_ns = self.start_ns
        self.playing = True
        self.published = 0
        self._next = 0
        self._last_wall: float | None = None
        self._lock = threading.Lock()
        self._server = None
        self._gate = None
        self._channels: dict = {}
        self._ctx = None
        self._subscribed = threading.Condition()
        self.subscriptions = 0  # channel subscriptions the server has taken, for tests

    def start(self) -> Replay:
        import foxglove
        from foxglove import Capability, Channel, Context, Schema

        self._ctx = Context()
        for t in self.topics:
            schema = Schema(name=t.schema_name, encoding=t.schema_encoding, data=t.schema) \
                if t.schema_encoding else None
            self._channels[t.topic] = Channel(t.topic, message_encoding=t.message_encoding,
                                              schema=schema, context=self._ctx)
        from rig.subscribers.live_gate import LiveGate, quiet_sdk_logs

        quiet_sdk_logs()
        # the SDK's server on a private port; clients come through the gate (origins, bounds,
        # an end in bounded time: rig.subscribers.live_gate)
        self._server = foxglove.start_server(
            name=f"shaker rig replay: {self.path.name}", host="127.0.0.1", port=0,
            context=self._ctx, capabilities=[Capability.PlaybackControl, Capability.Time],
            server_listener=_Listener(self), playback_time_range=(self.start_ns, self.end_ns))
        try:
            self._gate = LiveGate(self.host, self.port, self._server.port, token=None).start()
        except BaseException:
            self.close()
            raise
        self.port = self._gate.port
        return self

    @property
    def address(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def wait_subscriptions(self, n: int, timeout: float) -> bool:
        """Wait until the server has taken ``n`` channel subscriptions (bounded)."""
        with self._subscribed:
            return self._subscribed.wait_for(lambda: self.subscriptions >= n, timeout)

    # ---- playback ------------------------------------------------------------------------

    def seek(self, time_ns: int) -> None:
        with self._lock:
            self.current_ns = min(max(int(time_ns), self.start_ns), self.end_ns)
            self._next = bisect.bisect_left(self.times, self.current_ns)

    def set_playing(self, playing: bool, speed: float | None = None) -> None:
        with self._lock:
            self.playing = playing
            if speed is not None and math.isfinite(speed) and 0 < speed <= MAX_SPEED:
                self.speed = float(speed)  # a client's +inf, NaN or 1e308 is ignored
            self._last_wall = None

    def tick(self) -> int:
        """Advance the replay clock and publish the messages it passed; returns how many."""
        with self._lock:
            now = self.clock()
            if self.playing and self._last_wall is not None:
                self.current_ns = min(self.end_ns, self.current_ns + int(
                    (now - self._last_wall) * self.speed * 1e9))
            self._last_wall = now
            stop = bisect.bisect_right(self.times, self.current_ns, lo=self._next)
            stop = min(stop, self._next + MAX_PER_TICK)
            for i in range(self._next, stop):
                topic, data = self.messages[i]
                self._channels[topic].log(data, log_time=self.times[i])
            n, self._next = stop - self._next, stop
            self.published += n
            if self._server is not None:
                self._server.broadcast_time(self.current_ns)
            return n

    @property
    def ended(self) -> bool:
        return self._next >= len(self.times)

    def serve(self, *, tick_s: float = 0.02, until: Callable[[], bool] | None = None) -> None:
        """Tick until ``until()`` says so (default: forever, until Ctrl-C)."""
        while until is None or not until():
            self.tick()
            time.sleep(tick_s)  # the replay's own pace: a tick every 20 ms of wall time

    def state(self, request_id=None, did_seek=False):
        from foxglove.websocket import PlaybackState, PlaybackStatus

        status = PlaybackStatus.Ended if self.ended else (
            PlaybackStatus.Playing if self.playing else PlaybackStatus.Paused)
        return PlaybackState(status, self.current_ns, self.speed, did_seek, request_id)

    def close(self) -> bool:
        """Stop serving within a bounded time whatever the clients do (see LiveView.close)."""
        from rig.subscribers.live_view import stop_within

        done = True
        if self._gate is not None:
            done = self._gate.close()
            self._gate = None
        if self._server is not None:
            done = stop_within(self._server.stop) and done
            self._server = None
        return done


class _Listener(ServerListener):
    """Foxglove's playback bar: play, pause, speed, seek (the other callbacks: the SDK's
    defaults)."""

    def __init__(self, replay: Replay):
        self.replay = replay

    def on_subscribe(self, _client, _channel) -> None:
        with self.replay._subscribed:
            self.replay.subscriptions += 1
            self.replay._subscribed.notify_all()

    def on_playback_control_request(self, request):
        from foxglove.websocket import PlaybackCommand

        r = self.replay
        seek = getattr(request, "seek_time", None)
        if seek is not None:
            r.seek(seek)
        r.set_playing(request.playback_command == PlaybackCommand.Play,
                      getattr(request, "playback_speed", None))
        return r.state(getattr(request, "request_id", None), did_seek=seek is not None)
