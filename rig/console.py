"""What `rig run` shows while it runs: a live line on a terminal, periodic lines elsewhere."""

from __future__ import annotations

import math
import sys
import time

from rich.console import Console
from rich.live import Live
from rich.table import Table

from drivers.base import STANDARD_GRAVITY
from rig.runner import Progress


def _fmt_time(s: float) -> str:
    s = max(0.0, s)
    return f"{int(s // 60):d}:{s % 60:04.1f}"


class LiveDisplay:
    """Renders :class:`~rig.runner.Progress` records; refreshes at most ``fps`` times a second
    on a terminal, and prints one line per ``every_s`` of rig time (or per step) otherwise."""

    def __init__(self, stream=sys.stderr, *, every_s: float = 30.0, fps: float = 4.0):
        self.console = Console(file=stream, highlight=False, soft_wrap=True)
        self.tty = self.console.is_terminal
        self.every_s = every_s
        self._min_dt = 1.0 / fps
        self._last_wall = 0.0
        self._last_line = -math.inf
        self._last_step = None
        self._live: Live | None = None

    def __enter__(self):
        if self.tty:
            self._live = Live(console=self.console, refresh_per_second=4, transient=False)
            self._live.__enter__()
        return self

    def __exit__(self, *exc):
        if self._live is not None:
            self._live.__exit__(*exc)
        return False

    def __call__(self, p: Progress) -> None:
        if self.tty:
            now = time.monotonic()
            if now - self._last_wall < self._min_dt:
                return
            self._last_wall = now
            self._live.update(self._table(p))
            return
        if p.step != self._last_step or p.elapsed_s - self._last_line >= self.every_s:
            self._last_step = p.step
            self._last_line = p.elapsed_s
            self.console.print(self._line(p))

    @staticmethod
    def _line(p: Progress) -> str:
        resp = "" if math.isnan(p.response) else f", response {p.response * 1e3:.1f} mm/s"
        return (f"[{_fmt_time(p.elapsed_s)} / -{_fmt_time(p.remaining_s)}] step {p.step}/"
                f"{p.steps} {p.kind} ({p.segment}) {p.frequency_hz:g} Hz: target "
                f"{p.target / STANDARD_GRAVITY:.4f} g, measured "
                f"{p.measured / STANDARD_GRAVITY:.4f} g, drive {p.drive:.3f} V{resp}")

    @staticmethod
    def _table(p: Progress) -> Table:
        t = Table(show_header=True, header_style="bold", box=None)
        for col in ("step", "segment", "elapsed", "remaining", "f", "target", "measured",
                    "drive", "response"):
            t.add_column(col)
        resp = "-" if math.isnan(p.response) else f"{p.response * 1e3:.1f} mm/s"
        t.add_row(f"{p.step}/{p.steps} {p.kind}", p.segment, _fmt_time(p.elapsed_s),
                  _fmt_time(p.remaining_s), f"{p.frequency_hz:g} Hz",
                  f"{p.target / STANDARD_GRAVITY:.4f} g", f"{p.measured / STANDARD_GRAVITY:.4f} g",
                  f"{p.drive:.3f} V", resp)
        return t
