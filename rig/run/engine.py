"""The engine: performs a plan on a backend. The only place that touches the backend.

Each block it queues the next drive block, reads one input block, lets the controller measure
and the safety monitor judge, and emits what happened as records (:mod:`rig.run.records`) to its
subscribers (:mod:`rig.run.stream`): the log, the console, the live response analysis, a live
view. It imports none of them. It keeps ``queue_blocks`` blocks of drive queued ahead of the
hardware.

Every exit path (the plan's end, a safety abort, a signal, an exception, a backend error, an
essential subscriber's failure) goes through :meth:`Engine._shutdown`: the drive is ramped to
0 V over the ramp-down time when the output still runs (after an error that stopped the inputs
only, the ramp is played out unread: ``drivers.base.PlayOut``), the backend is stopped, and the last
record, :class:`~rig.run.records.RunEnd`, says how the run ended. Subscribers are called back
during the ramp (the log keeps it) but cannot stop it: the stream isolates their failures.
"""

from __future__ import annotations

import collections
import gc
import math
import time
from collections.abc import Callable, Sequence

import numpy as np

from drivers.base import Backend, BackendError, Block, PlayOut
from rig.control.safety import ABORT, SafetyMonitor
from rig.planning.plan import PlannedStep, Segment
from rig.run.metadata import RunMetadata
from rig.run.operator_requests import Requests
from rig.run.outcome import RunAbortError, RunResult, with_failures
from rig.run.programs import PlayContext, Player
from rig.run.programs.sine_player import SineFamily
from rig.run.prompts import AutoConfirm, Prompter, ask
from rig.run.records import (
    DriveBlock,
    Event,
    InputBlock,
    RunEnd,
    RunStart,
    SegmentEnd,
    SegmentStart,
)
from rig.run.settings import EngineSettings
from rig.run.signals import stop_on_signals
from rig.run.stream import Stream, weak_call


def _idle() -> None:
    time.sleep(0.05)  # waiting for a person while no output runs (or on a virtual clock)


class Engine:
    """Run the planned steps on one backend, emitting records to ``subscribers``.

    Parameters
    ----------
    steps : the plan (``rig.planning.plan.plan(protocol).steps``)
    backend : opened, not started
    settings : block size, queue, control, safety and the prior gain
    metadata : what the run start record says (``rig.run.metadata.build_metadata``)
    subscribers : callables receiving every record (see :mod:`rig.run.stream`)
    prompter : answers the protocol's prompts (default: confirm at once)
    handle_signals : SIGINT and SIGTERM ramp down and end the run as interrupted
    idle : what to do while a prompt waits on a virtual clock (tests pass a no-op)
    """

    def __init__(self, steps: Sequence[PlannedStep], backend: Backend, settings: EngineSettings,
                 metadata: RunMetadata, *, subscribers=(), prompter: Prompter | None = None,
                 handle_signals: bool = True, idle: Callable[[], None] = _idle) -> None:
        self.steps = tuple(steps)
        self.backend = backend
        self.settings = settings
        self.metadata = metadata
        self.stream = Stream(subscribers)
        self.prompter = prompter or AutoConfirm()
        self.handle_signals = handle_signals
        self._idle = idle
        info = backend.info
        self.rate = info.sample_rate_hz
        self.n = settings.block_size
        self.queue_blocks = settings.queue_blocks
        self.safety = SafetyMonitor(settings.safety, info.channels, self.rate)
        self.duration_s = sum(s.duration_s for s in self.steps)
        self.w = 0  # next drive index to write
        self.r = 0  # next input index expected
        self._started = False
        self._backend_failed = False  # the output stopped with an error: nothing more is written
        self._inputs_failed: BackendError | None = None  # the inputs stopped, the output runs
        self._stop: RunAbortError | None = None
        self._notes: collections.deque = collections.deque()  # events from other threads
        self._events: list[dict] = []
        self._step: PlannedStep | None = None
        self._segment: Segment | None = None
        self._steps_done = 0
        self._step_index = -1  # the step records belong to (-1: outside every step)
        #: the operator's hold, resume and level steps (the live view's services)
        self.requests = Requests()
        self._ctx = PlayContext(info, self.n, self.queue_blocks * self.n, settings, self.safety,
                                weak_call(self._event), weak_call(self.stream.publish),
                                requests=self.requests)
        #: what is playing (or played last): the engine fades it out on every exit path
        self._playing: Player | None = None

    @property
    def controller(self):
        """The sine programs' controller (:class:`rig.control.sine.SineController`)."""
        return SineFamily.of(self._ctx).controller

    # ---- entry point -------------------------------------------------------------------------

    def request_stop(self, why: str) -> None:
        """Ask the run to ramp down and end as interrupted (signals, a viewer's abort)."""
        if self._stop is None:
            self._stop = RunAbortError(f"interrupted by {why}", outcome="interrupted",
                                       code="interrupted")

    def note(self, kind: str, message: str, **fields) -> None:
        """An event from another thread (a viewer's command): logged at the next block."""
        self._notes.append((kind, message, fields))

    def _publish_notes(self) -> None:
        while self._notes:
            kind, message, fields = self._notes.popleft()
            self._event(kind, message, **fields)

    def run(self) -> RunResult:
        outcome, reason = "completed", "the protocol ran to its end"
        # what exists before the run (libraries, the plan, the metadata) is left out of the
        # garbage collector's scans: no collection pause of theirs can starve the output (no
        # full collection first: it took 0.1 s, and any garbage frozen is freed after the run)
        gc.freeze()
        try:
            return self._run(outcome, reason)
        finally:
            gc.unfreeze()

    def _run(self, outcome: str, reason: str) -> RunResult:
        with stop_on_signals(self.request_stop, enabled=self.handle_signals):
            try:
                self._start()
                for step in self.steps:
                    self._run_step(step)
                    self._steps_done += 1
            except RunAbortError as a:
                outcome, reason = a.outcome, a.reason
            except BackendError as exc:
                if exc is not self._inputs_failed:
                    self._backend_failed = True
                outcome, reason = "error", f"backend error: {exc}"
            except BaseException as exc:  # every path must end at 0 V with an end record
                self._shutdown("error", f"{type(exc).__name__}: {exc}")
                raise
            outcome, reason = self._shutdown(outcome, reason)
        return RunResult(outcome, reason, self.r, self.r / self.rate, self._steps_done,
                         self._events, [str(f) for f in self.stream.failures])

    # ---- setup and teardown ------------------------------------------------------------------

    def _start(self) -> None:
        info = self.backend.info
        self.stream.publish(RunStart(self.metadata, info))
        self._check_stop()  # an essential subscriber that cannot start: nothing is driven
        self._event("run_start", f"protocol {self.metadata.run.protocol} on {info.description}"
                    f"; {info.sample_rate_hz:.6g} S/s" +
                    (f" (asked {info.requested_rate_hz:g}: coerced)" if info.rate_coerced
                     else ""))
        # the backend starts with the plan's first drive block (see _write)

    def _shutdown(self, outcome: str, reason: str) -> tuple[str, str]:
        if self._segment is not None:  # cut short: the live analysis stops here
            self.requests.segment_end(self.w, self._event)
            self._end_segment()
        if self._started and self._backend_failed:
            queued = self.w - self.r
            self._event("output_stopped", f"the backend stopped its output at 0 V after the "
                        f"error; the last {queued} drive samples written were not output",
                        not_output_from=self.r, not_output_to=self.w)
        try:
            if self._started and not self._backend_failed:
                failed = self._ramp_down()
                if failed is not None:  # the inputs stopped during the ramp, which went on
                    reason = f"{reason}; during the ramp-down: {failed} (the ramp was output " \
                             "unread)"
                    outcome = "error" if outcome == "completed" else outcome
        except BackendError as exc:
            reason = f"{reason}; during the ramp-down: {exc}"
            outcome = "error" if outcome == "completed" else outcome
        except Exception as exc:  # noqa: BLE001 - the backend is stopped below whatever happens
            reason = f"{reason}; the ramp-down failed ({type(exc).__name__}: {exc}), the " \
                     "output was stopped instead"
            outcome = "error" if outcome == "completed" else outcome
        finally:
            try:
                self.backend.stop()
            finally:
                outcome, reason = with_failures(self.stream.fatal, outcome, reason)
                self._publish_notes()
                self._event("run_end", f"{outcome}: {reason}", outcome=outcome)
                self.stream.publish(RunEnd(
                    self.r, outcome, reason, self.r, self.r / self.rate, self._steps_done,
                    len(self.steps), tuple(str(f) for f in self.stream.failures)))
                # the end record itself may not have been kept
                outcome, reason = with_failures(self.stream.fatal, outcome, reason)
        return outcome, reason

    def _ramp_down(self) -> BackendError | None:
        """Fade whatever is playing to 0 V over the ramp-down time, then flush the queue. If
        the inputs stop with an error on the way (or had stopped), the rest is played out; an
        error that stopped them during the ramp is returned."""
        p = self._playing
        ramp = max(1, math.ceil(self.settings.ramp_down_s * self.rate / self.n))
        fade = None
        if p is not None and p.level > 0:
            # the ramp reaches the output after the drive already queued: w - r samples
            unread = "" if self._inputs_failed is None else \
                "; the inputs stopped with the error: the ramp is output unread"
            self._event("ramp_down", f"ramping the {p.program.kind} drive from {p.level:.3g} V "
                        f"to 0 V over {ramp * self.n / self.rate:.2f} s; it reaches the output "
                        f"{(self.w - self.r) / self.rate:.3f} s after the decision{unread}",
                        decided_at=self.r, ramp_from=self.w, program=p.program.kind)
            fade = p.fade()
        unread, failed = [], None
        for k in range(ramp + self.queue_blocks + 1):  # else silent: the ramp's length at 0 V
            block = fade(self.w, self.n, 1 - (k + 1) / ramp) if fade and k < ramp \
                else np.zeros(self.n)
            if self._inputs_failed is None:
                try:
                    self._pump(block, checks=False)
                except BackendError as exc:
                    if exc is not self._inputs_failed:
                        raise  # the output failed as well: stopped at 0 V
                    failed = exc
                continue  # (the block was written before the read failed)
            unread.append(self._publish_drive(self.safety.clip_drive(block)))
        if unread:
            self.backend.play_out(unread)
        return failed

    def _fade_out(self, seconds: float) -> None:
        """Fade what plays to 0 V over ``seconds`` (a step's end, a change of program)."""
        if self._playing is not None and self._playing.level > 0:
            fade, blocks = self._playing.fade(), max(1, math.ceil(seconds * self.rate / self.n))
            for k in range(blocks):
                self._pump(fade(self.w, self.n, 1 - (k + 1) / blocks))

    # ---- steps and segments ------------------------------------------------------------------

    def _run_step(self, step: PlannedStep) -> None:
        self._step = step
        self._step_index = step.index
        self._event("step_start", f"step {step.index + 1}/{len(self.steps)}: {step.kind} "
                    f"({step.summary})", step=step.index, step_kind=step.kind)
        for seg in step.segments:
            self._run_segment(step, seg)
            if self._playing is not None and self._playing.stop_step:  # said once, then cleared
                stop, self._playing.stop_step = self._playing.stop_step, ""
                self._event("step_stopped", f"step {step.index + 1}: {stop}; the rest of it is "
                            "not played", step=step.index)
                break
        self._fade_out(self.settings.step_ramp_s)
        self.requests.step_end(self.w, self._event)
        self._event("step_end", f"step {step.index + 1} done", step=step.index)
        self._step_index = -1

    def _run_segment(self, step: PlannedStep, seg: Segment) -> None:
        program = seg.program
        if not program.drives:
            self._prompt(seg.text)
            return
        playing = self._playing
        if playing is not None and not playing.continues_into(program):
            self._fade_out(self.settings.step_ramp_s)
        player = program.player(self._ctx, seg.label, playing)
        self._playing = player
        player.begin(self.w)
        blocks = max(1, math.ceil(seg.duration_s * self.rate / self.n))
        seg_start = self.w
        self._segment = seg
        start = SegmentStart(self.r, step.index, step.kind, seg, seg_start, blocks * self.n)
        self._events.append(self._event_dict(self.r, "segment", f"{step.kind}: {seg.label}",
                                             {"step": step.index, "label": seg.label}))
        self.stream.publish(start)
        self.requests.playing(program, True)
        done = 0  # blocks of the schedule played: a hold plays blocks that do not advance it
        while done < blocks:
            self.requests.apply(self.w, self.rate, self._event)
            held = self.requests.held_since is not None
            t0 = done * self.n / self.rate
            self._pump(player.block(self.w, self.n, t0, (done + (not held)) * self.n / self.rate))
            done += not held
            if done < blocks and player.done():  # it has what it waited for (settled)
                self._event("segment_done", f"{seg.label}: done after "
                            f"{done * self.n / self.rate:.3g} s", drive_index=self.w,
                            samples=self.w - seg_start)
                break
        self.requests.playing(None, False)
        player.end(self.w)
        self._end_segment()
        player.after()

    def _end_segment(self) -> None:
        seg, self._segment = self._segment, None
        self.stream.publish(SegmentEnd(self.r, self._step.index if self._step else -1, seg))

    def _prompt(self, text: str) -> None:
        ask(self.prompter, text, self._event, self._check_stop, self._wait_a_moment)

    def _wait_a_moment(self) -> None:
        if self._started and not self.backend.info.virtual_clock:
            self._pump(np.zeros(self.n))  # keep the running output fed at 0 V
        else:
            self._idle()  # nothing runs yet, or the simulated rig's clock stands still

    # ---- the block loop ----------------------------------------------------------------------

    def _check_stop(self) -> None:
        self._publish_notes()
        if self._segment is None:  # in a segment, its loop applies them block by block
            self.requests.apply(self.w, self.rate, self._event)
        if self._stop is not None:
            raise self._stop
        fatal = self.stream.fatal
        if fatal is not None:
            raise RunAbortError(str(fatal), outcome="error", code="subscriber")

    def _write(self, drive: np.ndarray) -> None:
        if self._started:
            self.backend.write(drive)
        else:  # output and input start together, on the first block of the plan
            self.backend.start(drive)
            self._started = True
        self._publish_drive(drive)

    def _publish_drive(self, drive: np.ndarray) -> np.ndarray:
        self.stream.publish(DriveBlock(self.w, drive, self._step_index))
        self.w += drive.size
        self._ctx.w = self.w
        return drive

    def _pump(self, drive: np.ndarray, *, checks: bool = True) -> None:
        """Queue one drive block, then read and process input blocks until no more than
        ``queue_blocks`` blocks of drive are queued ahead of the inputs. The safety monitor
        judges every block before it is written, whatever program made it: beyond the drive
        limit it aborts (nothing of the block is written); during a ramp-down, which must not
        abort, it clips the block to the limit."""
        if checks:
            self._check_stop()
            d = self.safety.check_drive(drive, self._playing)
            if d.level == ABORT:
                raise RunAbortError(d.reason, code=d.code)
        else:
            self._publish_notes()
            drive = self.safety.clip_drive(drive)
        self._write(drive)
        # r includes input samples the backend lost (they consumed drive too), so w - r is
        # what the output still has queued
        while self.w - self.r > self.queue_blocks * self.n:
            self._process(self._read(), checks)

    def _read(self) -> Block:
        try:
            block = self.backend.read(self.n, timeout=max(10.0, 4 * self.n / self.rate))
        except BackendError as exc:
            if exc.output_running and isinstance(self.backend, PlayOut):
                self._inputs_failed = exc  # the output plays on: the ramp-down is played out
            else:
                self._backend_failed = True
            raise
        if block.index != self.r:
            lost = block.index - self.r
            self._event("samples_lost", f"{lost} input samples lost at sample {self.r} "
                        f"({self.r / self.rate:.3f} s); the run goes on", lost=lost)
            if self._playing is not None:
                self._playing.on_gap(self.w)
            self.safety.reset_bands()
        self.r = block.index + block.n
        self._ctx.r = self.r
        return block

    def _process(self, block: Block, checks: bool) -> None:
        self.stream.publish(InputBlock(block, self._step_index))
        if checks:
            d = self.safety.check_block(block)
            if d.level == ABORT:
                raise RunAbortError(d.reason, code=d.code)
        p = self._playing
        if p is not None:
            p.observe(block, checks, self._step.index if self._step else -1, self._segment)

    # ---- events ------------------------------------------------------------------------------

    def _event_dict(self, index: int, kind: str, message: str, fields: dict) -> dict:
        return {"t": index / self.rate, "index": index, "kind": kind, "message": message,
                **fields}

    def _event(self, kind: str, message: str, **fields) -> None:
        self._events.append(self._event_dict(self.r, kind, message, fields))
        self.stream.publish(Event(self.r, kind, message, fields, self._step_index))
