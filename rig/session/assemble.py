"""A run, put together: the backend from its spec, the vibrometer set up, the log named, the
engine's settings and metadata from the protocol and rig files, and the subscribers.

``rig run`` calls :func:`run_protocol`; tests and benchmarks call :func:`engine_for` to get an
engine for a plan and a backend with the subscribers they choose.
"""

from __future__ import annotations

import contextlib
import re
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import BinaryIO

from threadpoolctl import threadpool_limits

from analysis.logformat import META_VIBROMETER
from drivers.base import Backend, BackendError, BackendSpecError
from drivers.registry import BackendRegistry
from rig.control.safety import SafetyLimits
from rig.control.sine import ControlSettings
from rig.errors import UsageError
from rig.files.protocol import limit_settings
from rig.planning.plan import Plan
from rig.run.engine import Engine, RunResult
from rig.run.metadata import audit_record, build_metadata, safety_record
from rig.run.prompts import AutoConfirm, Prompter
from rig.run.settings import EngineSettings
from rig.run.signals import stop_on_signals
from rig.session.say import say
from rig.session.supervisor import announce
from rig.subscribers.live_response import LiveResponse
from rig.subscribers.recorder import CHUNK_SECONDS, Recorder


def engine_settings(plan: Plan, backend: Backend) -> EngineSettings:
    """The engine's settings from the protocol and rig files behind ``plan``."""
    proto = plan.protocol
    lim, ctl = proto.head.limits, proto.head.control
    drive_limit = min(lim.drive, backend.info.ao_range_v)
    return EngineSettings(
        block_size=proto.rig.daq.block_size,
        queue_blocks=proto.rig.daq.queue_blocks,
        ramp_down_s=plan.ramp_down_s,
        control=ControlSettings(drive_limit_v=drive_limit, rate_limit_db_s=ctl.rate_limit,
                                tracker_cycles=ctl.tracker_cycles),
        safety=SafetyLimits(
            base_acceleration=lim.base_acceleration, drive=drive_limit,
            response_velocity=lim.response_velocity, alarm_band_db=ctl.alarm_band,
            abort_band_db=ctl.abort_band, hold_s=ctl.hold,
            min_target=proto.acceleration(ctl.min_target),
            channel_limits=tuple((c.name, c.limit) for c in proto.rig.channels
                                 if c.limit is not None),
            drive_hold_s=proto.rig.limits.drive_hold, distortion=proto.rig.limits.distortion),
        prior_gain=proto.rig.shaker_model(proto.motor()).gain_magnitude,
        response_limit=ctl.response_limit.settings() if ctl.response_limit else None,
        control_channels=tuple(ctl.channels or ()), control_strategy=ctl.strategy,
        limit_channels=limit_settings(proto.head, proto.rig),
    )


def engine_for(plan: Plan, backend: Backend, *, subscribers=(), prompter: Prompter | None = None,
               backend_spec: str = "", handle_signals: bool = True,
               extra_metadata: Mapping[str, Mapping[str, str]] | None = None,
               live_response: bool = True, clock: Callable[[], float] = time.time,
               **engine_kw) -> Engine:
    """An engine that runs ``plan`` on ``backend``, its records going to ``subscribers`` (and
    to the live response analysis unless ``live_response`` is False)."""
    proto = plan.protocol
    settings = engine_settings(plan, backend)
    meta = build_metadata(name=proto.name, steps=plan.steps, info=backend.info,
                          motor=proto.motor(), backend_spec=backend_spec,
                          block_size=settings.block_size, queue_blocks=settings.queue_blocks,
                          protocol=proto, clock=clock,
                          extra={"safety": safety_record(settings.safety),
                                 **(extra_metadata or {})})
    subs = [*subscribers, *([LiveResponse()] if live_response else [])]
    return Engine(plan.steps, backend, settings, meta, subscribers=subs,
                  prompter=prompter or AutoConfirm(), handle_signals=handle_signals,
                  **engine_kw)


def open_backend(spec: str, plan: Plan, setup=None) -> Backend:
    """The backend ``spec`` names, for ``plan``'s rig and specimen. ``setup`` (a function of
    the simulator's :class:`~sim.config.SimConfig`) is what an operator's set-up does to the
    simulated rig (an accelerometer on a calibrator, the vibrometer aimed at the table); on
    hardware the protocol's prompts ask for it."""
    proto = plan.protocol
    request = proto.rig.backend_request(proto.motor())
    if setup is not None and "sim" in request.extras:
        request = replace(request, extras={**request.extras, "sim": setup(request.extras["sim"])})
    try:
        return BackendRegistry.from_entry_points().open(spec, request)
    except BackendSpecError as exc:
        raise UsageError(str(exc)) from None
    except BackendError as exc:
        raise UsageError(f"cannot open backend {spec!r}: {exc}") from None


def prepare_instruments(plan: Plan, backend: Backend) -> dict[str, Mapping[str, str]]:
    """Set up the vibrometer of a hardware run (before any drive); metadata for the log."""
    from rig.session.hardware import prepare_vibrometer

    try:
        return {META_VIBROMETER: prepare_vibrometer(plan.protocol.rig)}
    except Exception as exc:
        backend.stop()
        raise UsageError(f"vibrometer set-up failed, nothing was driven: {exc}") from None


def safe_name(name: str) -> str:
    """A file name from a protocol name: letters, digits, '-', '_' and '.' only, no path."""
    clean = re.sub(r"[^A-Za-z0-9._-]+", "-", name).strip(".-") or "run"
    return clean[:80]


def create_log(out: str | None, protocol_name: str) -> tuple[Path, BinaryIO]:
    """Create a run's log file exclusively: ``out`` (a folder, or a ``.mcap`` file that must
    not exist), else ``runs/``. In a folder the name is the protocol's and the time, with
    ``-2``, ``-3``... when runs start in the same second: a log is never overwritten, and two
    runs never share one, whatever their timing (the file is created with ``O_EXCL``)."""
    if out is not None and Path(out).suffix == ".mcap":
        p = Path(out)
        try:
            p.parent.mkdir(parents=True, exist_ok=True)
            return p, open(p, "xb")  # noqa: SIM115 - the recorder closes it
        except FileExistsError:
            raise UsageError(f"{p} exists: a run log is never overwritten") from None
        except OSError as exc:  # read-only, no permission, a file in the way
            raise UsageError(f"--out {out}: cannot create the log there "
                             f"({exc.strerror or exc})") from None
    folder = Path("runs") if out is None else Path(out)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        why = "a file is in the way" if isinstance(exc, FileExistsError) else exc.strerror
        raise UsageError(f"--out {folder}: cannot create the log there ({why})") from None
    stem = f"{safe_name(protocol_name)}-{datetime.now(UTC).strftime('%Y%m%dT%H%M%SZ')}"
    for k in range(1, 10_000):
        p = folder / (f"{stem}.mcap" if k == 1 else f"{stem}-{k}.mcap")
        try:
            return p, open(p, "xb")  # noqa: SIM115 - the recorder closes it
        except FileExistsError:
            continue
        except OSError as exc:
            raise UsageError(f"--out {folder}: cannot create the log there "
                             f"({exc.strerror or exc})") from None
    raise UsageError(f"{folder}: no free log name for {stem} (10,000 runs in one second?)")


def run_protocol(plan: Plan, *, backend_spec: str = "sim", out: str | None = None,
                 prompter: Prompter | None = None, display=None,
                 vibrometer: bool = True, live=None, setup=None,
                 chunk_seconds: float = CHUNK_SECONDS, subscribers: Sequence = (),
                 plugins: Sequence[str] = (), operator: str = "",
                 sample: str = "", summary_log: bool = False) -> tuple[RunResult, Path]:
    """Run a planned protocol as ``rig run`` does; returns the result and the log's path.

    ``live`` is a started :class:`rig.subscribers.live_view.LiveView`, closed when the run ends;
    ``setup``
    as :func:`open_backend`'s; ``chunk_seconds``: rig time between the log's chunk closes (a
    crash loses about this much); ``subscribers``: more subscribers for the run's records (see
    :mod:`rig.run.stream`), after the log and before the display; ``plugins``: names of installed
    subscribers (:mod:`rig.subscribers.plugins`, ``rig run --with``), made once the log is named;
    ``operator`` and ``sample``: for the audit trail (the rig file's ``lab`` defaults else);
    ``summary_log``: a log without the samples (a campaign's choice)."""
    stage = _SetUp()
    options = _RunOptions(backend_spec, out, prompter, display, vibrometer, live, setup,
                          chunk_seconds, tuple(subscribers), tuple(plugins), stage,
                          audit_record(plan.protocol, operator, sample), summary_log)
    try:
        if options.plugins:
            from rig.subscribers.plugins import check_names

            check_names(options.plugins)  # before anything is opened
        # a stop signal while the run is being put together (the backend opened, the log
        # created, the engine made) ends it there as Ctrl-C would, nothing driven and no
        # empty log left; from its start the engine's own handlers ramp down instead
        with stop_on_signals(stage.interrupt):
            return _run(plan, options)
    finally:
        if live is not None and not live.close():
            say("warning: the live view's server threads did not end within 2 s; they cannot "
                "keep this process alive", sys.stderr)


class SetUpInterrupted(KeyboardInterrupt):  # noqa: N818 - it is a KeyboardInterrupt
    """A stop signal before the engine ran: the command ends as interrupted (130)."""


class _SetUp:
    """Where the command is: before the engine runs, a stop signal interrupts the set-up;
    once it has run, the log holds the outcome, and a late signal is left to the end."""

    def __init__(self) -> None:
        self.engine_started = False
        self._held = False
        self._pending: str | None = None

    def interrupt(self, name: str) -> None:
        if self.engine_started:
            return
        if self._held:  # while the log is being created: raised once it is known
            self._pending = name
            return
        raise SetUpInterrupted(f"{name} before the run started: nothing was driven")

    @contextlib.contextmanager
    def held(self):
        """A stop signal inside waits for :meth:`deliver`: the log's file is created and its
        path known before the signal can end the set-up (else a signal just after the file's
        creation left an empty log)."""
        self._held = True
        try:
            yield
        finally:
            self._held = False

    def deliver(self) -> None:
        if self._pending is not None:
            name, self._pending = self._pending, None
            self.interrupt(name)


@dataclass(frozen=True)
class _RunOptions:
    backend_spec: str
    out: str | None
    prompter: Prompter | None
    display: object
    vibrometer: bool
    live: object
    setup: object
    chunk_seconds: float
    subscribers: tuple
    plugins: tuple[str, ...]
    stage: _SetUp
    audit: dict
    summary_log: bool = False


def _run(plan: Plan, o: _RunOptions):
    backend = open_backend(o.backend_spec, plan, o.setup)
    extra, watch = {}, None
    try:
        if not backend.info.simulated and o.vibrometer:
            extra = prepare_instruments(plan, backend)
            watch = watch_vibrometer(plan, backend)
    except BaseException:  # a signal or a failure while the instruments are set up
        backend.stop()
        raise
    try:
        return _run_on(plan, backend, o, extra)
    finally:
        if watch is not None:
            watch.close()


def watch_vibrometer(plan: Plan, backend: Backend):
    """The vibrometer's signal level polled during a hardware run (``rig.session.hardware``),
    attached
    to the backend through the contract's optional :meth:`attach_monitor`."""
    from rig.session.hardware import VibrometerWatch

    attach = getattr(backend, "attach_monitor", None)
    if attach is None:
        backend.stop()
        raise UsageError(f"{backend.info.description} cannot watch the vibrometer's signal "
                         "(no attach_monitor); run with --no-vibrometer to go without it")
    try:
        watch = VibrometerWatch(plan.protocol.rig).start()
    except Exception as exc:
        backend.stop()
        raise UsageError(f"vibrometer signal polling could not start, nothing was driven: "
                         f"{exc}") from None
    attach(watch.monitor)
    return watch


def _run_on(plan, backend, o: _RunOptions, extra):
    path = file = None
    try:
        with o.stage.held():
            path, file = create_log(o.out, plan.protocol.name)
        o.stage.deliver()
        announce(path)  # to the supervisor, if this is a supervised worker
        engine = _engine(plan, backend, o, extra, path, file)
    except BaseException:  # nothing was driven: the empty log this run created goes
        backend.stop()
        if file is not None:
            file.close()
            path.unlink(missing_ok=True)
        raise
    o.stage.engine_started = True  # its own handlers ramp down from here
    with contextlib.ExitStack() as stack:
        # one BLAS thread: the controller's dot products are short, and BLAS splitting them
        # over threads that wait on each other was reported to make a 51.2 kS/s run 7.5x
        # slower (not reproduced here: tests/bench/bench_rate.py)
        stack.enter_context(threadpool_limits(limits=1, user_api="blas"))
        if o.display is not None:
            stack.enter_context(o.display)
        result = engine.run()
    return result, path


def _engine(plan, backend, o: _RunOptions, extra, path, file) -> Engine:
    """The run's engine with its subscribers (the log first); nothing is written yet."""
    info = backend.info
    say(f"running {plan.protocol.name} on {info.description} at {info.sample_rate_hz:.6g} "
        f"S/s" + (f" (asked {info.requested_rate_hz:g} S/s, coerced)" if info.rate_coerced
                  else "") + f"; {plan.duration_s:.0f} s of rig time", sys.stderr)
    plugged = []
    if o.plugins:
        from rig.subscribers.plugins import RunContext, subscribers

        plugged = subscribers(o.plugins, RunContext(plan, path, o.backend_spec))
    recorder = Recorder(path, file=file, chunk_seconds=o.chunk_seconds, summary=o.summary_log)
    subs = [recorder, *o.subscribers, *plugged,
            *([o.display] if o.display is not None else []),
            *([o.live] if o.live is not None else [])]
    engine = engine_for(plan, backend, subscribers=subs, prompter=o.prompter,
                        backend_spec=o.backend_spec, extra_metadata={"audit": o.audit, **extra})
    if o.live is not None:
        o.live.bind(engine.request_stop, engine.note, engine.requests.ask)  # an early abort: now
    return engine
