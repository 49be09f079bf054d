"""What `rig run` shows while it runs: a live line on a terminal, periodic lines elsewhere; and
the terminal's prompter.

:class:`LiveDisplay` is a subscriber of the engine's stream (not essential: a display that
fails is detached and the run goes on). It turns the records into a :class:`Progress` every
``progress_every_s`` of rig time and renders it.
"""

from __future__ import annotations

import io
import math
import sys
import threading
import time
from dataclasses import dataclass

from rich.console import Console
from rich.live import Live
from rich.table import Table

from drivers.base import STANDARD_GRAVITY
from rig.records import (
    ControlUpdate,
    Event,
    InputBlock,
    ResponseWindow,
    RunStart,
    SegmentStart,
)


@dataclass
class Progress:
    step: int  # 1-based; 0 before the first step
    steps: int
    kind: str
    segment: str
    elapsed_s: float
    remaining_s: float
    frequency_hz: float
    target: float  # m/s^2
    measured: float  # m/s^2
    drive: float  # V
    response: float  # m/s, last response window (nan if none)


class ProgressTracker:
    """Follows the stream and calls ``show(Progress)`` every ``every_s`` of rig time."""

    def __init__(self, show, *, every_s: float = 0.5) -> None:
        self._show = show
        self.every_s = every_s
        self._rate = 1.0
        self._steps = 0
        self._duration = 0.0
        self._step = 0
        self._kind = ""
        self._segment = ""
        self._response = math.nan
        self._last = -math.inf
        self._end = 0

    def __call__(self, record) -> None:
        if isinstance(record, InputBlock):
            self._end = record.block.index + record.block.n
        elif isinstance(record, ControlUpdate):
            t = self._end / self._rate  # rig time read so far
            if t - self._last < self.every_s:
                return
            self._last = t
            st = record.state
            self._show(Progress(
                step=self._step, steps=self._steps, kind=self._kind, segment=self._segment,
                elapsed_s=t, remaining_s=max(0.0, self._duration - t),
                frequency_hz=st.frequency_hz, target=st.target, measured=st.measured,
                drive=st.drive, response=self._response))
        elif isinstance(record, ResponseWindow):
            self._response = record.velocity_amplitude
        elif isinstance(record, SegmentStart):
            self._segment = record.segment.label
        elif isinstance(record, Event) and record.kind == "step_start":
            self._step = int(record.fields["step"]) + 1
            self._kind = str(record.fields["step_kind"])
        elif isinstance(record, RunStart):
            self._rate = record.info.sample_rate_hz
            self._steps = len(record.metadata.plan.steps)
            self._duration = record.metadata.plan.duration_s


def _fmt_time(s: float) -> str:
    s = max(0.0, s)
    return f"{int(s // 60):d}:{s % 60:04.1f}"


class LiveDisplay:
    """Renders the run's progress; refreshes at most ``fps`` times a second on a terminal, and
    prints one line per ``every_s`` of rig time (or per step) otherwise."""

    name = "console"
    essential = False

    def __init__(self, stream=sys.stderr, *, every_s: float = 30.0, fps: float = 4.0):
        self._tracker = ProgressTracker(self.show)
        self.console = Console(file=stream, highlight=False, soft_wrap=True)
        self.tty = self.console.is_terminal
        self.every_s = every_s
        self._min_dt = 1.0 / fps
        self._last_wall = 0.0
        self._last_line = -math.inf
        self._last_step = None
        self._live: Live | None = None
        self._warm_up()

    def _warm_up(self) -> None:
        """Render once into memory before the run: rich imports and builds what it needs on
        its first render, which would otherwise stall the engine's loop mid-run."""
        scratch = Console(file=io.StringIO(), highlight=False, soft_wrap=True, width=100)
        p = Progress(1, 1, "dwell", "warm-up", 0.0, 0.0, 16.0, 1.0, 1.0, 0.1, 0.01)
        scratch.print(self._line(p))
        scratch.print(self._table(p))

    def __enter__(self):
        if self.tty:
            self._live = Live(console=self.console, refresh_per_second=4, transient=False)
            self._live.__enter__()
        return self

    def __exit__(self, *exc):
        if self._live is not None:
            self._live.__exit__(*exc)
        return False

    def __call__(self, record) -> None:
        self._tracker(record)

    def show(self, p: Progress) -> None:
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


class ConsolePrompter:
    """Asks on the terminal; a thread waits for the line so the drive keeps streaming."""

    def __init__(self, stream=sys.stderr) -> None:
        self._stream = stream
        self._result: bool | None = None
        self._thread: threading.Thread | None = None

    def ask(self, text: str) -> None:
        self._result = None
        try:
            print(f"\n>>> {text}\n    press Enter to continue, or type 'no' to stop: ",
                  end="", file=self._stream, flush=True)
        except (OSError, ValueError):  # nobody can see the question: it is not confirmed
            self._result = False
            return

        def wait() -> None:
            try:
                line = sys.stdin.readline()
            except (OSError, ValueError):
                line = "no"
            self._result = line.strip().lower() not in ("n", "no", "q", "quit", "stop") and \
                line != ""

        self._thread = threading.Thread(target=wait, daemon=True)
        self._thread.start()

    def answer(self) -> bool | None:
        return self._result
