"""What an operator may ask of a running test besides stopping it: hold the schedule, resume it,
and step the level up or down in dB (from the live view's services; any thread may ask).

- **hold**: the segment's schedule stops where it is: the controller holds the frequency and
  the level it had reached (a ramp or a triangle stops climbing), for as long as the hold lasts;
  **resume** goes on from that point. A sweep holds its frequency where it is, phase continuous,
  and goes on along its law from there (the analysis reads the law with the log's holds taken
  out). Any closed-loop sine segment can be held, but a resonance search's sweep.
- **level up / down**: the target of closed-loop sine control is scaled by ``step_db`` (1 dB),
  reached by a ramp over :data:`LEVEL_RAMP_S` so the loop is not kicked, within
  ``-max_down_db .. +max_up_db`` of the schedule. The offset holds to the step's end and is
  cleared there; the next step runs as planned. The safety monitor's drive, acceleration and
  distortion limits hold whatever the offset.

Every request is answered at once (refused with the reason when it cannot apply now) and
applied at the engine's next block, logged there as an event with the drive index it took effect
at and the wall-clock time (UTC) it was asked at: ``hold``, ``resume`` (with the samples held)
and ``level`` (with the offset in dB). The
reader (:mod:`analysis.recording`) extends a held segment by its holds and hands the analysis the
schedule as it was played.
"""

from __future__ import annotations

import collections
import math
import threading
from dataclasses import dataclass

import numpy as np

HOLD, RESUME, LEVEL_UP, LEVEL_DOWN = "hold", "resume", "level_up", "level_down"
REQUESTS = (HOLD, RESUME, LEVEL_UP, LEVEL_DOWN)
#: How long a level step takes to reach the new target.
LEVEL_RAMP_S = 0.5


@dataclass(frozen=True)
class LevelLimits:
    step_db: float = 1.0
    max_up_db: float = 6.0
    max_down_db: float = 20.0


class LevelOffset:
    """The operator's level offset (dB) against the drive index, ramped between values."""

    def __init__(self) -> None:
        self.db = 0.0  # the value asked last
        self._from_db, self._at, self._ramp = 0.0, 0, 1

    def set(self, db: float, at_index: int, ramp_samples: int) -> None:
        self._from_db = self.db_at(at_index)
        self.db, self._at, self._ramp = db, at_index, max(1, ramp_samples)

    def db_at(self, index: int) -> float:
        x = min(max((index - self._at) / self._ramp, 0.0), 1.0)
        return self._from_db + (self.db - self._from_db) * x

    def factor(self, index: int) -> float:
        return 10.0 ** (self.db_at(index) / 20.0)

    def db_over(self, index: np.ndarray) -> np.ndarray:
        """:meth:`db_at` for an array of drive indices (the analysis' form; the engine asks
        two a block, where numpy's call costs more than the arithmetic)."""
        x = np.clip((np.asarray(index, dtype=float) - self._at) / self._ramp, 0.0, 1.0)
        return self._from_db + (self.db - self._from_db) * x


def offset_db(index: np.ndarray, levels) -> np.ndarray:
    """The offset (dB) at each drive index, replaying a log's ``level`` events
    ``(drive index, offset dB, ramp samples)`` as :class:`LevelOffset` played them."""
    index = np.asarray(index, dtype=float)
    out = np.zeros(index.shape)
    off = LevelOffset()
    ends = [at for at, _, _ in levels[1:]] + [math.inf]
    for (at, db, ramp), end in zip(levels, ends, strict=True):
        off.set(db, at, ramp)
        m = (index >= at) & (index < end)
        out[m] = off.db_over(index[m])
    return out


class Requests:
    """The queue between whoever asks (another thread) and the engine, which applies them at
    its next block through :meth:`apply`. :meth:`ask` answers a request's feasibility at once
    (from what the engine last said it plays, :meth:`playing`: a snapshot, re-checked when
    applied)."""

    def __init__(self, limits: LevelLimits = LevelLimits()) -> None:
        self.limits = limits
        self.offset = LevelOffset()
        self.held_since: int | None = None  # drive index the hold began at
        self._queue: collections.deque = collections.deque()
        self._lock = threading.Lock()
        self._can_hold = self._can_level = False
        self._where = "no segment is playing"

    # ---- from any thread --------------------------------------------------------------------

    def ask(self, name: str, who: str) -> tuple[bool, str]:
        """Queue ``name`` (one of :data:`REQUESTS`) from ``who``; ``(accepted, answer)``."""
        with self._lock:
            why = self._refusal(name)
            if why:
                return False, why
            self._queue.append((name, who, _utc()))  # when it was asked, wall clock
        return True, {HOLD: "holding at the next block", RESUME: "resuming at the next block",
                      LEVEL_UP: f"level +{self.limits.step_db:g} dB at the next block",
                      LEVEL_DOWN: f"level -{self.limits.step_db:g} dB at the next block"}[name]

    def _refusal(self, name: str) -> str:
        if name not in REQUESTS:
            return f"no request {name!r} (known: {', '.join(REQUESTS)})"
        if name == HOLD:
            if self.held_since is not None:
                return "already held"
            return "" if self._can_hold else f"cannot hold: {self._where}"
        if name == RESUME:
            return "" if self.held_since is not None else "nothing is held"
        if not self._can_level:
            return f"cannot change the level: {self._where}"
        lim, db = self.limits, self.offset.db
        if name == LEVEL_UP and db + lim.step_db > lim.max_up_db + 1e-9:
            return f"the level is already {db:+g} dB; at most {lim.max_up_db:+g} dB"
        if name == LEVEL_DOWN and db - lim.step_db < -lim.max_down_db - 1e-9:
            return f"the level is already {db:+g} dB; at least {-lim.max_down_db:+g} dB"
        return ""

    # ---- from the engine's thread -----------------------------------------------------------

    def playing(self, program, in_segment: bool) -> None:
        """What plays now (None: nothing), so that requests are answered truly."""
        with self._lock:
            kind = getattr(program, "kind", "")
            control = in_segment and kind == "control"
            self._can_level = control
            search = getattr(program, "search", False)
            self._can_hold = control and not search
            self._where = ("no segment is playing" if not in_segment else
                           "a resonance search's sweep is not held (abort, or wait for its end)"
                           if search else
                           f"the {kind} segment playing is not closed-loop sine control")

    def apply(self, at_index: int, rate: float, event) -> None:
        """Apply what was asked since the last block, logging each through ``event``."""
        while True:
            with self._lock:
                if not self._queue:
                    return
                name, who, asked = self._queue.popleft()
                why = self._refusal(name)  # what plays may have changed since it was asked
            if why:
                event("request_refused", f"{name} from {who} refused: {why}", request=name,
                      client=who, wall_utc=asked)
            elif name == HOLD:
                self.held_since = at_index
                event("hold", f"held by {who}: the schedule stops here", drive_index=at_index,
                      client=who, wall_utc=asked)
            elif name == RESUME:
                self._resume(at_index, who, event, asked)
            else:
                sign = 1 if name == LEVEL_UP else -1
                db = round(self.offset.db + sign * self.limits.step_db, 6)
                ramp = math.ceil(LEVEL_RAMP_S * rate)
                self.offset.set(db, at_index, ramp)
                event("level", f"level {db:+g} dB of the schedule, asked by {who}",
                      drive_index=at_index, offset_db=db, ramp_samples=ramp, client=who,
                      wall_utc=asked)

    def _resume(self, at_index: int, who: str, event, asked: str = "") -> None:
        since, self.held_since = self.held_since, None
        held = at_index - since
        event("resume", f"resumed by {who} after {held} samples held", drive_index=at_index,
              held_from=since, held_samples=held, client=who,
              **({"wall_utc": asked} if asked else {}))

    def segment_end(self, at_index: int, event) -> None:
        """A segment ends (or is cut): a hold still on ends with it."""
        if self.held_since is not None:
            self._resume(at_index, "the segment's end", event)

    def step_end(self, at_index: int, event) -> None:
        """A step ends: the level offset is cleared (the next step runs as planned)."""
        if self.offset.db != 0.0:
            event("level", "level offset cleared at the step's end", drive_index=at_index,
                  offset_db=0.0, ramp_samples=0, client="")
        self.offset = LevelOffset()


def _utc() -> str:
    """Now, wall clock, UTC (ISO 8601): when an operator asked."""
    import time
    from datetime import UTC, datetime

    return datetime.fromtimestamp(time.time(), UTC).strftime("%Y-%m-%dT%H:%M:%S.%fZ")
