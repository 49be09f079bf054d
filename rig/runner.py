"""The runner: performs a plan on a backend. The only place that does I/O.

Each block it reads the inputs, records them, lets the controller measure and the safety
monitor judge, synthesises the next drive block and writes it, keeping ``queue_blocks`` blocks
of drive queued ahead of the hardware. Every exit path (the plan's end, a safety abort,
Ctrl-C or SIGTERM, an exception, a backend error) goes through :meth:`Runner._shutdown`: the
drive is ramped to 0 V over the ramp-down time when the output still runs, the backend is
stopped, and the log is closed with the outcome and its reason.
"""

from __future__ import annotations

import json
import math
import signal
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol as TypingProtocol

import numpy as np

from analysis.sweep import sweep_curve
from drivers.base import STANDARD_GRAVITY, Backend, BackendError, Block, Role
from rig.control import ControlSettings, ControlState, SineController
from rig.plan import Plan, PlannedStep, Segment
from rig.recorder import Recorder
from rig.safety import ABORT, ALARM, SafetyLimits, SafetyMonitor

SOFTWARE_VERSION = "0.1.0"


class RunAbortError(Exception):
    """Stop the run: ramp down, record why."""

    def __init__(self, reason: str, outcome: str = "aborted", code: str = ""):
        super().__init__(reason)
        self.reason = reason
        self.outcome = outcome
        self.code = code


class Prompter(TypingProtocol):
    def ask(self, text: str) -> None: ...

    def answer(self) -> bool | None:
        """True: confirmed; False: declined; None: still waiting."""


class AutoConfirm:
    """Confirms every prompt at once (``rig run --yes``, unattended runs, tests)."""

    def __init__(self) -> None:
        self.asked: list[str] = []

    def ask(self, text: str) -> None:
        self.asked.append(text)

    def answer(self) -> bool | None:
        return True


class ConsolePrompter:
    """Asks on the terminal; a thread waits for the line so the drive keeps streaming."""

    def __init__(self, stream=sys.stderr) -> None:
        self._stream = stream
        self._result: bool | None = None
        self._thread: threading.Thread | None = None

    def ask(self, text: str) -> None:
        self._result = None
        print(f"\n>>> {text}\n    press Enter to continue, or type 'no' to stop: ",
              end="", file=self._stream, flush=True)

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


@dataclass
class RunResult:
    outcome: str  # completed | aborted | interrupted | error
    reason: str
    log_path: str
    samples: int
    duration_s: float
    steps_completed: int
    events: list[dict] = field(default_factory=list)


@dataclass
class Progress:
    step: int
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


class Runner:
    """Run one plan on one backend into one log.

    Parameters
    ----------
    plan, backend, recorder : what to do, where, and where to log it
    prompter : answers the protocol's prompts
    progress : called with a :class:`Progress` every ``progress_every_s`` of rig time
    backend_spec : recorded in the log
    handle_signals : install SIGINT/SIGTERM handlers for the run (main thread only)
    """

    def __init__(self, plan: Plan, backend: Backend, recorder: Recorder, *,
                 prompter: Prompter | None = None,
                 progress: Callable[[Progress], None] | None = None,
                 progress_every_s: float = 0.5, backend_spec: str = "",
                 handle_signals: bool = True,
                 metadata: dict[str, dict[str, str]] | None = None) -> None:
        self.plan = plan
        self.backend = backend
        self.recorder = recorder
        self.prompter = prompter or AutoConfirm()
        self.progress = progress
        self.progress_every_s = progress_every_s
        self.backend_spec = backend_spec
        self.handle_signals = handle_signals
        self.extra_metadata = metadata or {}
        proto = plan.protocol
        info = backend.info
        self.rate = info.sample_rate_hz
        self.n = proto.rig.daq.block_size
        self.queue_blocks = proto.rig.daq.queue_blocks
        self.channels = info.channels
        self.rows = [info.row(r) for r in (Role.BASE_ACCELERATION, Role.BEAM_VELOCITY,
                                           Role.BEAM_DISPLACEMENT)]
        motor = proto.motor()
        shaker = proto.rig.shaker_model(motor)
        self.motor = motor
        lim = proto.head.limits
        ctl = proto.head.control
        self.drive_limit = min(lim.drive, info.ao_range_v)
        self.controller = SineController(
            self.rate,
            ControlSettings(drive_limit_v=self.drive_limit, rate_limit_db_s=ctl.rate_limit,
                            tracker_cycles=ctl.tracker_cycles),
            info.ai_latency_samples,
            shaker.gain_magnitude,
        )
        self.safety = SafetyMonitor(
            SafetyLimits(
                base_acceleration=lim.base_acceleration, drive=self.drive_limit,
                response_velocity=lim.response_velocity, alarm_band_db=ctl.alarm_band,
                abort_band_db=ctl.abort_band, hold_s=ctl.hold,
                min_target=proto.acceleration(ctl.min_target),
            ),
            self.channels, self.rate,
        )
        self.frame = info.vibrometer_frame
        self.ac_coupling = info.channel(Role.BASE_ACCELERATION).ac_coupling_hz
        self.rest_displacement = info.rest_displacement_m
        self.virtual_clock = info.virtual_clock
        # streaming state
        self.w = 0  # next drive index to write
        self.r = 0  # next input index expected
        self._started = False
        self._backend_failed = False
        self._stop: RunAbortError | None = None
        self._events: list[dict] = []
        self._step: PlannedStep | None = None
        self._segment: Segment | None = None
        self._band_guard_until = 0
        self._state: ControlState | None = None
        self._last_progress = -math.inf
        self._elapsed_plan = 0.0
        self._response_buf = np.zeros((3, 0))
        self._response_next = 0
        self._last_response = math.nan
        self._steps_done = 0
        self._recording = False
        self._seg_start = 0
        self._shutting_down = False

    # ---- entry point -------------------------------------------------------------------------

    def run(self) -> RunResult:
        outcome, reason = "completed", "the protocol ran to its end"
        old = self._install_signals()
        try:
            self._start()
            for step in self.plan.steps:
                self._run_step(step)
                self._steps_done += 1
        except RunAbortError as a:
            outcome, reason = a.outcome, a.reason
        except BackendError as exc:
            self._backend_failed = True
            outcome, reason = "error", f"backend error: {exc}"
        except BaseException as exc:  # noqa: BLE001 - every path must end at 0 V with a log
            outcome, reason = "error", f"{type(exc).__name__}: {exc}"
            self._shutdown(outcome, reason)
            self._restore_signals(old)
            raise
        self._shutdown(outcome, reason)
        self._restore_signals(old)
        return RunResult(outcome, reason, str(self.recorder.path), self.r,
                         self.r / self.rate, self._steps_done, self._events)

    # ---- setup and teardown ------------------------------------------------------------------

    def _start(self) -> None:
        proto = self.plan.protocol
        info = self.backend.info
        meta = {
            "run": {
                "protocol": proto.name,
                "software": f"shaker-rig {SOFTWARE_VERSION}",
                "backend_spec": self.backend_spec,
                "block_size": str(self.n),
                "queue_blocks": str(self.queue_blocks),
                "rate_coerced": json.dumps(info.rate_coerced),
                "vibrometer_frame": self.frame,
                "ac_coupling_hz": repr(self.ac_coupling),
                "rest_displacement_m": repr(self.rest_displacement),
                "participation_kg": repr(self.motor.participation),
            },
            "rig": {"name": proto.rig.name, "config": proto.rig.model_dump_json()},
            "protocol": {"name": proto.name, "head": proto.head.model_dump_json(),
                         "steps": json.dumps([[k, s.model_dump()] for k, s in proto.steps])},
            "specimen": {"spring_stiffness_n_per_m": repr(self.motor.spring_stiffness),
                         "kappa": repr(self.motor.kappa),
                         "preload_ratio": repr(self.motor.preload_ratio),
                         "compression_m": repr(self.motor.compression)},
            "plan": {"steps": json.dumps([_step_summary(s) for s in self.plan.steps]),
                     "duration_s": repr(self.plan.duration_s)},
            "calibration": {k: json.dumps(v) if not isinstance(v, str) else v
                            for k, v in info.settings.items()},
            **self.extra_metadata,
        }
        attachments = [(f"protocol/{_basename(proto.doc.path)}", proto.doc.text.encode(),
                        "application/yaml"),
                       (f"rig/{_basename(proto.rig_doc.path)}", proto.rig_doc.text.encode(),
                        "application/yaml")]
        self.recorder.start(info, meta, attachments)
        self._event("run_start", f"protocol {proto.name} on {info.description}; "
                    f"{info.sample_rate_hz:.6g} S/s" +
                    (f" (asked {info.requested_rate_hz:g}: coerced)" if info.rate_coerced
                     else ""))
        first = np.zeros(self.n)
        self.backend.start(first)
        self._started = True
        self.recorder.drive(0, first)
        self.w = self.n
        for _ in range(self.queue_blocks - 1):
            self._write(np.zeros(self.n))

    def _shutdown(self, outcome: str, reason: str) -> None:
        self._recording = False
        self._shutting_down = True  # no progress callbacks: nothing may cut the ramp short
        if self._started and self._backend_failed:
            queued = self.w - self.r
            self._event("output_stopped", f"the backend stopped its output at 0 V after the "
                        f"error; the last {queued} drive samples written were not output",
                        not_output_from=self.r, not_output_to=self.w)
        try:
            if self._started and not self._backend_failed:
                self._ramp_down()
        except BackendError as exc:
            reason = f"{reason}; during the ramp-down: {exc}"
            if outcome == "completed":
                outcome = "error"
        except Exception as exc:  # noqa: BLE001 - the backend is stopped below whatever happens
            reason = f"{reason}; the ramp-down failed ({type(exc).__name__}: {exc}), the " \
                     "output was stopped instead"
            if outcome == "completed":
                outcome = "error"
        finally:
            try:
                self.backend.stop()
            finally:
                self._event("run_end", f"{outcome}: {reason}", outcome=outcome)
                self.recorder.finish({
                    "outcome": outcome, "reason": reason, "samples": self.r,
                    "duration_s": self.r / self.rate, "steps_completed": self._steps_done,
                    "steps_planned": len(self.plan.steps),
                })

    def _ramp_down(self) -> None:
        """Drive amplitude linearly to 0 over the ramp-down time, then flush the queue."""
        ctl = self.controller
        ramp = max(1, math.ceil(self.plan.ramp_down_s * self.rate / self.n))
        start = ctl.amplitude
        if start > 0:
            self._event("ramp_down", f"ramping the drive from {start:.3g} V to 0 V over "
                        f"{ramp * self.n / self.rate:.2f} s")
        for k in range(ramp):
            self._pump(ctl.ramp_block(self.w, self.n, start * (1 - (k + 1) / ramp)),
                       checks=False)
        for _ in range(self.queue_blocks + 1):
            self._pump(np.zeros(self.n), checks=False)

    # ---- steps and segments ------------------------------------------------------------------

    def _run_step(self, step: PlannedStep) -> None:
        self._step = step
        self._event("step_start", f"step {step.index + 1}/{len(self.plan.steps)}: {step.kind} "
                    f"({step.summary})", step=step.index, step_kind=step.kind)
        for seg in step.segments:
            self._run_segment(step, seg)
        if self.controller.amplitude > 0:
            self._ramp_to_zero(0.5)
        self._event("step_end", f"step {step.index + 1} done", step=step.index)

    def _run_segment(self, step: PlannedStep, seg: Segment) -> None:
        self._segment = seg
        if seg.kind == "prompt":
            self._prompt(seg.text)
            return
        ctl = self.controller
        if seg.frequency_hz != ctl.frequency_hz:
            if ctl.amplitude > 0:
                self._ramp_to_zero(0.5)
            ctl.set_frequency(seg.frequency_hz, self.w)
            self._guard_bands()
        if seg.kind == "check":
            self.safety.reset_bands()
        blocks = max(1, math.ceil(seg.duration_s * self.rate / self.n))
        seg_start = self.w
        self._seg_start = seg_start
        u0 = ctl.amplitude
        env = seg.envelope
        self._event("segment", f"{step.kind}: {seg.label}", step=step.index, segment_kind=seg.kind,
                    label=seg.label, drive_index=seg_start, samples=blocks * self.n,
                    frequency_hz=seg.frequency_hz, record=seg.record,
                    envelope=[env.shape, env.a, env.b, env.duration_s, env.frequency_hz])
        self._recording = seg.record
        if seg.record:
            self._response_buf = np.zeros((3, 0))
            self._response_next = self.r
        for _ in range(blocks):
            t0 = (self.w - seg_start) / self.rate
            t1 = (self.w + self.n - seg_start) / self.rate
            if seg.kind == "free":
                # uncontrolled: the drive-off ramp scales the amplitude the segment began with
                frac = float(env(t1)) / env.a if env.shape == "ramp" and env.a > 0 else 0.0
                drive = ctl.ramp_block(self.w, self.n, u0 * frac)
            else:
                drive = ctl.drive_block(self.w, self.n, float(env(t0)), float(env(t1)),
                                        open_loop=seg.kind == "check")
            self._pump(drive)
        self._elapsed_plan += seg.duration_s
        if seg.kind == "check":
            verdict = ctl.check_verdict()
            self._event("loop_check", verdict.message, ok=verdict.ok,
                        gain_g_per_v=verdict.gain / STANDARD_GRAVITY, ratio=verdict.ratio)
            if not verdict.ok:
                raise RunAbortError(f"loop check failed: {verdict.message}", code="loop_check")
            self._guard_bands()
        self._recording = False

    def _ramp_to_zero(self, seconds: float) -> None:
        ctl = self.controller
        blocks = max(1, math.ceil(seconds * self.rate / self.n))
        a = ctl.amplitude
        for k in range(blocks):
            self._pump(ctl.ramp_block(self.w, self.n, a * (1 - (k + 1) / blocks)))

    def _prompt(self, text: str) -> None:
        self._event("prompt", text)
        self.prompter.ask(text)
        while True:
            ans = self.prompter.answer()
            if ans is not None:
                break
            if self._stop is not None:
                raise self._stop
            if self.virtual_clock:
                time.sleep(0.05)  # the simulated rig's clock stands still meanwhile
            else:
                self._pump(np.zeros(self.n))  # keep the output fed at 0 V
        if not ans:
            raise RunAbortError(f"the operator declined the prompt: {text}", code="declined")
        self._event("prompt_confirmed", text)

    def _guard_bands(self) -> None:
        """No tolerance verdicts until the tracker's window holds only the new drive."""
        ctl = self.controller
        self._band_guard_until = self.w + ctl.window + self.backend.info.ai_latency_samples + \
            self.n
        self.safety.reset_bands()

    # ---- the block loop ----------------------------------------------------------------------

    def _write(self, drive: np.ndarray) -> None:
        self.backend.write(drive)
        self.recorder.drive(self.w, drive)
        self.w += drive.size

    def _pump(self, drive: np.ndarray, *, checks: bool = True) -> None:
        """Queue one drive block, then read and process one input block."""
        if checks:
            if self._stop is not None:
                raise self._stop
            if float(np.max(np.abs(drive))) > self.drive_limit * (1 + 1e-9):
                raise RunAbortError("drive beyond the limit was about to be written (controller "
                            "fault)", code="limit_drive")
        self._write(drive)
        block = self._read()
        self._process(block, checks)

    def _read(self) -> Block:
        try:
            block = self.backend.read(self.n, timeout=max(10.0, 4 * self.n / self.rate))
        except BackendError:
            self._backend_failed = True
            raise
        if block.index != self.r:
            lost = block.index - self.r
            self._event("samples_lost", f"{lost} input samples lost at sample {self.r} "
                        f"({self.r / self.rate:.3f} s); the run goes on", lost=lost)
            self._guard_bands()
        self.r = block.index + block.n
        return block

    def _process(self, block: Block, checks: bool) -> None:
        rec = self.recorder
        rec.raw(block)
        acc = block.data[self.rows[0]]
        ctl = self.controller
        state = ctl.measure(acc, block.index) if ctl.frequency_hz > 0 else None
        self._state = state
        status = "ok"
        if checks:
            d = self.safety.check_block(block)
            if d.level == ABORT:
                raise RunAbortError(d.reason, code=d.code)
            seg = self._segment
            if state is not None and seg is not None and seg.kind == "control" and \
                    block.index >= self._band_guard_until:
                d = self.safety.check_control(state, block.n / self.rate,
                                              ctl.nominal_gain(ctl.frequency_hz))
                if d.level == ABORT:
                    raise RunAbortError(d.reason, code=d.code)
                if d.level == ALARM:
                    self._event("alarm", d.reason)
                    status = "alarm"
            if state is not None and state.saturated:
                status = "saturated"
        if state is not None:
            rec.control(block.index, {
                "step": self._step.index if self._step else -1,
                "segment": self._segment.label if self._segment else "",
                "frequency_hz": state.frequency_hz,
                "target_g": state.target / STANDARD_GRAVITY,
                "measured_g": state.measured / STANDARD_GRAVITY,
                "error_db": state.error_db,
                "drive_v": state.drive,
                "gain_g_per_v": state.gain / STANDARD_GRAVITY,
                "status": status,
            })
        if self._recording:
            self._response(block)
        self._report(block)

    def _response(self, block: Block) -> None:
        """Response per window (excitation, relative velocity, offset) for the live log."""
        f = self.controller.frequency_hz
        if f <= 0:
            return
        n_win = round(8 * self.rate / f)
        buf = np.concatenate([self._response_buf, block.data[self.rows]], axis=1)[:, -n_win:]
        self._response_buf = buf
        end = block.index + block.n
        if buf.shape[1] < n_win or end < self._response_next:
            return
        self._response_next = end + n_win // 2
        curve = sweep_curve(buf[0], buf[1], buf[2], self.rate, f, self.motor.participation,
                            frame=self.frame, ac_coupling_hz=self.ac_coupling,
                            first_index=end - n_win, lowpass=False,
                            displacement_reference=self.rest_displacement)
        seg = self._segment
        rising = seg.envelope.rising if seg else None
        direction = "hold" if rising is None else ("up" if rising else "down")
        if seg is not None and seg.envelope.shape == "triangle":
            lat = self.backend.info.ai_latency_samples
            t = (end - n_win / 2 - lat - self._seg_start) / self.rate
            ph = (t * seg.envelope.frequency_hz) % 1.0
            direction = "up" if ph < 0.5 else "down"
        v = float(curve.velocity_amplitude[-1])
        self._last_response = v
        self.recorder.response(end - n_win // 2, {
            "step": self._step.index if self._step else -1,
            "frequency_hz": f,
            "excitation_mN": float(curve.excitation[-1]) * 1e3,
            "base_acceleration_g": float(curve.base_acceleration[-1]) / STANDARD_GRAVITY,
            "velocity_amplitude_mm_s": v * 1e3,
            "offset_mm": float(curve.offset[-1]) * 1e3,
            "harmonics_mm_s": [float(x) * 1e3 for x in curve.velocity_harmonics[-1]],
            "direction": direction,
        })

    def _report(self, block: Block) -> None:
        if self.progress is None or self._shutting_down:
            return
        t = (block.index + block.n) / self.rate
        if t - self._last_progress < self.progress_every_s:
            return
        self._last_progress = t
        st = self._state
        step = self._step
        self.progress(Progress(
            step=(step.index + 1) if step else 0, steps=len(self.plan.steps),
            kind=step.kind if step else "", segment=self._segment.label if self._segment else "",
            elapsed_s=t, remaining_s=max(0.0, self.plan.duration_s - t),
            frequency_hz=st.frequency_hz if st else 0.0, target=st.target if st else 0.0,
            measured=st.measured if st else 0.0, drive=self.controller.amplitude,
            response=self._last_response,
        ))

    # ---- events and signals ------------------------------------------------------------------

    def _event(self, kind: str, message: str, **fields) -> None:
        idx = self.r
        rec = {"t": idx / self.rate, "index": idx, "kind": kind, "message": message, **fields}
        self._events.append(rec)
        if self.recorder.is_open:  # before start() there is no log yet
            self.recorder.event(idx, kind, message, **fields)

    def _install_signals(self):
        if not self.handle_signals or threading.current_thread() is not threading.main_thread():
            return None
        old = {}

        def handler(signum, frame):
            name = signal.Signals(signum).name
            if self._stop is None:
                self._stop = RunAbortError(f"interrupted by {name}", outcome="interrupted",
                                   code="interrupted")

        for sig in (signal.SIGINT, signal.SIGTERM):
            old[sig] = signal.signal(sig, handler)
        return old

    def _restore_signals(self, old) -> None:
        if old:
            for sig, h in old.items():
                signal.signal(sig, h)


def _basename(path: str) -> str:
    return path.replace("\\", "/").rsplit("/", 1)[-1]


def _step_summary(step: PlannedStep) -> dict:
    return {"index": step.index, "kind": step.kind, "summary": step.summary,
            "frequency_hz": step.frequency_hz, "duration_s": step.duration_s,
            "segments": [{"kind": s.kind, "label": s.label, "frequency_hz": s.frequency_hz,
                          "duration_s": s.duration_s, "record": s.record,
                          "envelope": [s.envelope.shape, s.envelope.a, s.envelope.b,
                                       s.envelope.duration_s, s.envelope.frequency_hz]}
                         for s in step.segments]}
