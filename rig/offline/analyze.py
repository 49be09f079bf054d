"""Reanalysis of a run log, step by step: each step's recorded segments are cut out of the raw
samples and handed to its step type (:mod:`rig.planning.steps`), which says what they mean (sweep
curves, steady states, ring-down identification) and how to plot them, with the theory of the
logged specimen for comparison.

The log says where each segment's drive began (``segment`` events, drive sample index); the
inputs of that stretch are ``latency`` samples later.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

from analysis.chirp import SweepLaw
from analysis.log_meta import utc
from analysis.recording import Recording
from drivers.base import Role
from rig.files.config import RigConfig
from rig.files.schema import validate
from rig.files.yamlfile import load
from rig.offline.segment_source import SegmentSource
from rig.planning.steps import StepRegistry, resolution
from rig.planning.steps.base import RecordedSegment, StepData, StepResult
from rig.planning.steps.validity import annotate, bounds_of
from rig.run.programs import Envelope
from sim.motor import MotorParams

#: A recorded segment with fewer input samples than this is too short to analyse.
MIN_SAMPLES = 16


def motor_of(rec: Recording) -> MotorParams:
    """The specimen of the run, rebuilt from the rig file attached to the log and the logged
    spring and compression."""
    names = [n for n in rec.attachments if n.startswith("rig/")]
    if not names:
        raise ValueError(f"{rec.path}: the log has no rig file attached")
    if rec.specimen is None:
        raise ValueError(f"{rec.path}: the log has no specimen record")
    text = rec.attachments[names[0]].decode("utf-8")
    doc = load(f"{rec.path}#{names[0]}", text)
    rig = validate(RigConfig, doc)
    return rig.motor(spring_stiffness=rec.specimen.spring_stiffness_n_per_m,
                     compression=rec.specimen.compression_m)


def step_data(rec: Recording, options: dict | None = None) -> list[tuple[StepData, str]]:
    """Every planned step's data (its recorded segments), with a note when it is incomplete."""
    run = rec.run
    latency, rate = run.ai_latency_samples, rec.sample_rate_hz
    rows = (rec.row(Role.BASE_ACCELERATION), rec.row(Role.BEAM_VELOCITY),
            rec.row(Role.BEAM_DISPLACEMENT))
    names = tuple(rec.channels)
    ac = rec.channel_meta[rec.channels[rows[0]]].ac_coupling_hz
    motor = cache(lambda: motor_of(rec))
    info = {name: (m.role, m.unit) for name, m in rec.channel_meta.items()}
    out = []
    bounds = bounds_of(rec)
    run_date = utc(rec.run.start_unix_ns, "%Y-%m-%d %H:%M UTC") or ""
    for step in rec.plan.steps if rec.plan is not None else ():
        mine = [s for s in rec.segments if s.step == step.index]
        note = "not reached: the run ended before this step" if not mine and \
            step.segments and step.segments[0].kind != "prompt" else ""
        recorded = []
        for s in mine:
            seg = s.segment
            if not seg.record or seg.kind == "check":
                continue
            lo = s.drive_index + latency
            hi = lo + s.samples
            c0, c1 = rec.samples.span(lo, hi)
            if c1 - c0 < MIN_SAMPLES:
                note = "the run ended before this segment was recorded"
                continue
            sweep = None if seg.sweep is None else SweepLaw(**seg.sweep.model_dump())
            source = SegmentSource(rec.samples, c0, c1 - c0, rows, names, rate, latency)
            first, last = source.index_span()
            recorded.append(RecordedSegment(
                label=seg.label, kind=seg.kind, frequency_hz=seg.frequency_hz,
                envelope=Envelope(**seg.envelope.model_dump()), drive_index=s.drive_index,
                first_index=first, columns=c1 - c0, t_span=(first / rate, last / rate),
                source=source, cut=c1 - c0 < hi - lo, sweep=sweep,
                program=dict(seg.program.fields), holds=s.holds, levels=s.levels,
                channel_info=info))
        data = StepData(step.index, step.kind, step.summary, step.frequency_hz, recorded, rate,
                        latency, run.vibrometer_frame, ac, run.rest_displacement_m,
                        run.participation_kg, motor, dict(options or {}),
                        Path(rec.path).name.removesuffix(".mcap"),
                        rec.control.of_step(step.index), bounds,
                        response_limit(rec), run_date)
        out.append((data, note))
    return out


def response_limit(rec: Recording) -> float | None:
    """The protocol's response velocity limit (m/s), from the log's protocol record."""
    import json

    head = rec.metadata.get("protocol", {}).get("head")
    head = json.loads(head) if isinstance(head, str) else head or {}
    limit = (head.get("control") or {}).get("response_limit") or {}
    v = limit.get("velocity") if isinstance(limit, dict) else None
    return float(v) if isinstance(v, int | float) else None


def analyze(rec: Recording, steps: StepRegistry | None = None, *,
            options: dict | None = None) -> list[StepResult]:
    """What each step type makes of its data; a step of an unknown type gets a note.
    ``options``: the analysis' settings, handed to every step type (``bandwidth_hz``)."""
    registry = steps or StepRegistry.default()
    results = []
    for data, note in step_data(rec, options):
        step_type = registry.get(data.kind)
        if step_type is None:
            res = StepResult(data.index, data.kind, data.summary, data.frequency_hz,
                             note=f"no analysis: step type {data.kind!r} is not installed")
        else:
            try:
                res = step_type.analyze(data)
            except Exception as exc:  # noqa: BLE001 - a log is untrusted: say so, go on
                res = StepResult(data.index, data.kind, data.summary, data.frequency_hz,
                                 note=f"not analysed: the step's data do not make sense "
                                      f"({type(exc).__name__}: {str(exc)[:120]})")
        if note and not res.note:
            res.note = note
        annotate(res, rec, data)
        resolution.annotate(res, rec, data)
        res.data = data
        results.append(res)
    return results


def plot(rec: Recording, results: list[StepResult], folder: str | Path,
         steps: StepRegistry | None = None) -> list[Path]:
    """Write each analysed step's figures into ``folder``; returns the files written."""
    registry = steps or StepRegistry.default()
    folder = Path(folder)
    written = []
    for r in results:
        step_type = registry.get(r.kind)
        if step_type is not None and r.data is not None:
            try:
                written += step_type.plot(r, r.data, folder)
            except OSError:
                raise  # the folder cannot be written: the caller says so
            except Exception as exc:  # noqa: BLE001 - a log is untrusted: say so, go on
                r.note = (r.note + "; " if r.note else "") + \
                    f"not plotted ({type(exc).__name__}: {str(exc)[:120]})"
    return written
