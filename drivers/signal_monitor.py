"""The vibrometer's signal level, polled during a hardware run.

A laser vibrometer loses its signal when the beam leaves the reflective tape or the tape goes
out of focus: the velocity output then carries noise, and the displacement counter holds. The
simulator flags that as a sensor fault; on hardware the controller's own signal-level reading
(``LEV`` over RS-232) is what tells. :class:`SignalMonitor` asks for it in a thread of its own
(so the serial link never delays the drive), no faster than the link allows: the interval is
at least :data:`LINK_SHARE` times the time one query was measured to take. The signal is *lost*
when the level stays below ``min_level`` for ``hold`` polls in a row; the DAQ backend then flags
the vibrometer's channels with the same sensor fault the simulator raises, and the safety
monitor ramps the run down. A query that fails is counted as a lost level: a dead serial link
is no proof of a good signal.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

#: The polls take at most this share of the serial link's time.
LINK_SHARE = 10


class SignalMonitor:
    """Poll ``query`` (the signal level, an int) every ``interval_s`` at least.

    ``lost`` says whether the signal is lost now; ``level`` and ``error`` are the latest
    answer and failure. :meth:`poll` runs one poll (the thread calls it; tests call it alone).
    """

    def __init__(self, query: Callable[[], int], *, min_level: int = 1, hold: int = 2,
                 interval_s: float = 0.5, clock: Callable[[], float] = time.monotonic) -> None:
        self._query = query
        self.min_level = min_level
        self.hold = max(1, hold)
        self.interval_s = interval_s
        self._clock = clock
        self._low = 0
        self.lost = False
        self.level: int | None = None
        self.error: str | None = None
        self.polls = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def poll(self) -> bool:
        """One query; returns ``lost``. Measures the query's time to pace the next ones."""
        t0 = self._clock()
        try:
            self.level = int(self._query())
            self.error = None
            low = self.level < self.min_level
        except Exception as exc:  # noqa: BLE001 - a failed query counts as a lost signal
            self.error = f"{type(exc).__name__}: {exc}"
            low = True
        took = self._clock() - t0
        self.interval_s = max(self.interval_s, LINK_SHARE * took)
        self._low = self._low + 1 if low else 0
        self.lost = self._low >= self.hold
        self.polls += 1
        return self.lost

    def start(self) -> SignalMonitor:
        self._thread = threading.Thread(target=self._run, name="vibrometer-signal",
                                        daemon=True)
        self._thread.start()
        return self

    def _run(self) -> None:
        while not self._stop.is_set():
            self.poll()
            self._stop.wait(self.interval_s)

    def stop(self, timeout: float = 2.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)

    def describe(self) -> str:
        if self.lost:
            why = self.error or f"level {self.level} below {self.min_level}"
            return f"vibrometer signal lost ({why} for {self._low} polls)"
        return f"vibrometer signal level {self.level} (polled every {self.interval_s:.2f} s)"
