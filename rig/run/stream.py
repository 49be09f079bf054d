"""The engine's record stream and its subscribers.

A subscriber is any callable taking one record (:mod:`rig.run.records`); it may have

- ``name``: how failures and the log name it (default: its class or function name);
- ``essential``: True (the default) when the run must not go on without it: the log, a live
  analysis whose results are logged. A failing essential subscriber stops the run: the engine
  ramps down and the run ends as ``error`` naming it. False for views (the console, a live
  viewer): the run goes on without them;
- ``attach(publish)``: called once when subscribed, with a function that publishes records of
  its own into the stream (the live response analysis publishes :class:`ResponseWindow`).

Whatever a subscriber raises, it is detached, the failure is kept (:attr:`Stream.failures`)
and an :class:`~rig.run.records.Event` of kind ``subscriber_failed`` goes to every remaining
subscriber, so the log says which one failed and why. A subscriber can never stop the engine's
ramp-down: the engine owns the output, the stream only calls back.

Records published while a record is being delivered are queued and delivered after it, in
order, to every subscriber.
"""

from __future__ import annotations

import weakref
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from rig.run.records import Event, Record

Subscriber = Callable[[Record], None]


@dataclass(frozen=True)
class Failure:
    name: str
    essential: bool
    error: str

    def __str__(self) -> str:
        return f"subscriber {self.name!r} failed: {self.error}"


def subscriber_name(sub) -> str:
    name = getattr(sub, "name", None)
    if isinstance(name, str) and name:
        return name
    return getattr(sub, "__name__", type(sub).__name__)


def weak_call(method: Callable) -> Callable:
    """A callable that calls the bound ``method`` through a weak reference to its object.

    What a run's parts hand each other as callbacks (the stream's ``publish`` to a subscriber,
    the engine's ``event`` to the players' context): with strong references, the engine,
    its stream and its subscribers are reference cycles, which only Python's rare full
    collection frees, and the backend's and the subscribers' buffers wait with them (a
    campaign's worker grew with every run it made)."""
    ref, name = weakref.WeakMethod(method), method.__qualname__

    def call(*args, **kwargs):
        bound = ref()
        if bound is None:  # called after its run was freed: say so, not 'NoneType'
            raise ReferenceError(f"{name}: the run it belongs to has ended")
        return bound(*args, **kwargs)

    return call


class Stream:
    """Delivers every record to every attached subscriber, in the order subscribed."""

    def __init__(self, subscribers=()) -> None:
        self._subs: list[tuple[Subscriber, str, bool]] = []
        self._pending: deque[Record] = deque()
        self._delivering = False
        self.failures: list[Failure] = []
        self.last_index = 0
        for s in subscribers:
            self.subscribe(s)

    def subscribe(self, sub: Subscriber) -> None:
        essential = bool(getattr(sub, "essential", True))
        self._subs.append((sub, subscriber_name(sub), essential))
        attach = getattr(sub, "attach", None)
        if callable(attach):  # a subscriber and the stream are no cycle
            attach(weak_call(self.publish))

    @property
    def names(self) -> list[str]:
        return [n for _, n, _ in self._subs]

    @property
    def subscribers(self) -> list[Subscriber]:
        """The subscribers still attached, in order."""
        return [s for s, _, _ in self._subs]

    @property
    def fatal(self) -> Failure | None:
        """The first failure of an essential subscriber, if any."""
        return next((f for f in self.failures if f.essential), None)

    def publish(self, record: Record) -> None:
        """Deliver ``record`` to every subscriber (queued if a delivery is under way)."""
        self._pending.append(record)
        if self._delivering:
            return
        self._delivering = True
        try:
            while self._pending:
                self._deliver(self._pending.popleft())
        finally:
            self._delivering = False

    def _deliver(self, record: Record) -> None:
        self.last_index = getattr(record, "index", self.last_index)
        for entry in list(self._subs):
            sub, name, essential = entry
            try:
                sub(record)
            except (Exception, SystemExit) as exc:  # noqa: BLE001 - isolate every subscriber
                self._subs.remove(entry)
                failure = Failure(name, essential, f"{type(exc).__name__}: {exc}")
                self.failures.append(failure)
                what = ("the run stops" if essential else "detached; the run goes on")
                self._pending.append(Event(
                    self.last_index, "subscriber_failed", f"{failure}; {what}",
                    {"subscriber": name, "essential": essential, "error": failure.error}))
