"""What `rig run` shows while it runs: a live line on a terminal, periodic lines elsewhere; and
the terminal's prompter.

:class:`LiveDisplay` is a subscriber of the engine's stream (not essential: a display that
fails is detached and the run goes on). It turns the records into a :class:`Progress` every
``progress_every_s`` of rig time and renders it.
"""

from __future__ import annotations

import contextlib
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
from rig.files.printable import raw_stream
from rig.run.records import (
    ControlUpdate,
    Event,
    InputBlock,
    ResponseWindow,
    RunEnd,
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
    response: float  # m/s, the current segment's last response window (nan if none)
    participation: float = 0.0  # kg: modal force per base acceleration, for mN
    outcome: str = ""  # set on the final frame


class ProgressTracker:
    """Follows the stream and calls ``show(Progress)`` every ``every_s`` of rig time, and once
    more, final, when the run ends."""

    def __init__(self, show, *, every_s: float = 0.5) -> None:
        self._show = show
        self.every_s = every_s
        self._rate = 1.0
        self._steps = 0
        self._duration = 0.0
        self._participation = 0.0
        self._step = 0
        self._kind = ""
        self._segment = ""
        self._response = math.nan
        self._last = -math.inf
        self._end = 0
        self._state = None

    def _progress(self, outcome: str = "") -> Progress:
        t = self._end / self._rate  # rig time read so far
        st = self._state
        return Progress(
            step=self._step, steps=self._steps, kind=self._kind, segment=self._segment,
            elapsed_s=t, remaining_s=0.0 if outcome else max(0.0, self._duration - t),
            frequency_hz=st.frequency_hz if st else 0.0, target=st.target if st else 0.0,
            measured=st.measured if st else 0.0, drive=st.drive if st else 0.0,
            response=self._response, participation=self._participation, outcome=outcome)

    def now(self) -> Progress:
        """Where the run is, as last seen (for a status asked out of turn)."""
        return self._progress()

    def __call__(self, record) -> None:
        if isinstance(record, InputBlock):
            self._end = record.block.index + record.block.n
        elif isinstance(record, ControlUpdate):
            self._state = record.state
            t = self._end / self._rate
            if t - self._last >= self.every_s:
                self._last = t
                self._show(self._progress())
        elif isinstance(record, ResponseWindow):
            self._response = record.velocity_amplitude
        elif isinstance(record, SegmentStart):
            self._segment = record.segment.label
            self._response = math.nan  # a response belongs to its segment
        elif isinstance(record, Event) and record.kind == "step_start":
            self._step = int(record.fields["step"]) + 1
            self._kind = str(record.fields["step_kind"])
        elif isinstance(record, RunEnd):
            self._show(self._progress(record.outcome))
        elif isinstance(record, RunStart):
            self._rate = record.info.sample_rate_hz
            self._steps = len(record.metadata.plan.steps)
            self._duration = record.metadata.plan.duration_s
            self._participation = record.metadata.run.participation_kg


def _fmt_time(s: float) -> str:
    s = max(0.0, s)
    return f"{int(s // 60):d}:{s % 60:04.1f}"


def _level(p: Progress, accel: float) -> str:
    """A level as the protocols write it (modal force) beside standard gravity; a broadband
    (random) level as its rms."""
    if p.frequency_hz <= 0:
        return f"{accel / STANDARD_GRAVITY:.4f} g rms"
    g = f"{accel / STANDARD_GRAVITY:.4f} g"
    return f"{p.participation * accel * 1e3:6.2f} mN ({g})" if p.participation > 0 else g


def _where(p: Progress) -> str:
    return f"{p.frequency_hz:g} Hz" if p.frequency_hz > 0 else "broadband"


class LiveDisplay:
    """Renders the run's progress in at most 80 columns: on a terminal a frame refreshed at
    most ``fps`` times a second (paused while a prompt waits for the operator, and a last,
    final frame at the end); elsewhere one line per ``every_s`` of rig time (or per step)."""

    name = "console"
    essential = False
    WIDTH = 80

    def __init__(self, stream=sys.stderr, *, every_s: float = 30.0, fps: float = 4.0):
        self._tracker = ProgressTracker(self.show)
        # rich writes its own escape sequences: it gets the terminal itself (what it shows is
        # the engine's own text: kinds, segments, numbers)
        self.console = Console(file=raw_stream(stream), highlight=False, soft_wrap=True)
        self.tty = self.console.is_terminal
        self.every_s = every_s
        self._min_dt = 1.0 / fps
        self._last_wall = 0.0
        self._last_line = -math.inf
        self._last_step = None
        self._live: Live | None = None
        self._paused = False
        self._warm_up()

    def _warm_up(self) -> None:
        """Render once into memory before the run: rich imports and builds what it needs on
        its first render, which would otherwise stall the engine's loop mid-run."""
        scratch = Console(file=io.StringIO(), highlight=False, soft_wrap=True, width=100)
        p = Progress(1, 1, "dwell", "warm-up", 0.0, 0.0, 16.0, 1.0, 1.0, 0.1, 0.01, 0.01)
        scratch.print(self._line(p))
        scratch.print(self._frame(p))

    def __enter__(self):
        if self.tty:
            self._live = Live(console=self.console, refresh_per_second=4, transient=False,
                              auto_refresh=False)
            self._live.__enter__()
        return self

    def __exit__(self, *exc):
        if self._live is not None:
            if self._paused:
                self._live.start()
            self._live.__exit__(*exc)
        return False

    def __call__(self, record) -> None:
        if isinstance(record, Event) and self._live is not None:
            if record.kind == "prompt" and not self._paused:
                self._live.stop()  # the operator must see the question, not a frame over it
                self._paused = True
            elif record.kind in ("prompt_confirmed", "run_end") and self._paused:
                self._live.start()
                self._paused = False
        self._tracker(record)

    def show(self, p: Progress) -> None:
        if self.tty:
            now = time.monotonic()
            if (now - self._last_wall < self._min_dt and not p.outcome) or self._paused:
                return
            self._last_wall = now
            self._live.update(self._frame(p), refresh=True)
            return
        if p.outcome or p.step != self._last_step or \
                p.elapsed_s - self._last_line >= self.every_s:
            self._last_step = p.step
            self._last_line = p.elapsed_s
            self.console.print(self._line(p))

    @staticmethod
    def _line(p: Progress) -> str:
        resp = "" if math.isnan(p.response) else f", response {p.response * 1e3:.1f} mm/s"
        end = f" {p.outcome.upper()}" if p.outcome else ""
        return (f"[{_fmt_time(p.elapsed_s)} / -{_fmt_time(p.remaining_s)}]{end} step {p.step}/"
                f"{p.steps} {p.kind} ({p.segment}) {_where(p)}: target "
                f"{_level(p, p.target)}, measured {_level(p, p.measured)}, drive "
                f"{p.drive:.3f} V{resp}")

    @classmethod
    def _frame(cls, p: Progress) -> Table:
        """Four lines of at most 80 columns."""
        t = Table.grid(padding=(0, 2))
        t.add_column(width=10, no_wrap=True)
        t.add_column(width=cls.WIDTH - 12, no_wrap=True, overflow="ellipsis")
        head = f"{p.step}/{p.steps} {p.kind}: {p.segment}"
        when = (f"{_fmt_time(p.elapsed_s)} done, {p.outcome}" if p.outcome else
                f"{_fmt_time(p.elapsed_s)} elapsed, {_fmt_time(p.remaining_s)} left")
        t.add_row("step", head)
        t.add_row("time", when)
        t.add_row("level", f"{_where(p)}, target {_level(p, p.target)}, measured "
                  f"{p.measured / STANDARD_GRAVITY:.4f} g")
        resp = "-" if math.isnan(p.response) else f"{p.response * 1e3:.1f} mm/s"
        t.add_row("drive", f"{p.drive:.3f} V; response {resp}")
        return t


class ConsolePrompter:
    """Asks on the terminal; a thread waits for the line so the drive keeps streaming. A prompt
    answered elsewhere (the live view) is withdrawn: the line still waited for then answers
    the next prompt, if one is asked before it comes, and is dropped otherwise."""

    kind = "person"  # how its confirmations are logged

    def __init__(self, stream=sys.stderr) -> None:
        self._stream = stream
        self._result: bool | None = None
        self._asking = False
        self._thread: threading.Thread | None = None
        self.answered_at: float | None = None  # wall clock of the answer

    def ask(self, text: str) -> None:
        self._result = None
        try:
            print(f"\n>>> {text}\n    press Enter to continue, or type 'no' and Enter to "
                  "stop", file=self._stream, flush=True)
        except (OSError, ValueError):  # nobody can see the question: it is not confirmed
            self._result = False
            return
        self._asking = True
        if self._thread is not None and self._thread.is_alive():
            return  # a line is already awaited: it answers this prompt

        def wait() -> None:
            try:
                line = sys.stdin.readline()
            except (OSError, ValueError):
                line = "no"
            if not self._asking:
                return  # answered elsewhere, and nothing asked since
            self._asking = False
            self.answered_at = time.time()
            self._result = line.strip().lower() not in ("n", "no", "q", "quit", "stop") and \
                line != ""

        self._thread = threading.Thread(target=wait, daemon=True)
        self._thread.start()

    def answer(self) -> bool | None:
        return self._result

    def withdraw(self, answer: bool, by: str) -> None:
        self._asking = False
        with contextlib.suppress(OSError, ValueError):
            print(f"    {'confirmed' if answer else 'declined'} ({by})", file=self._stream,
                  flush=True)
