"""A run's metadata, built in one place: what the log's metadata records and attachments say
about the run before it starts (the schema is :mod:`analysis.logformat`)."""

from __future__ import annotations

import importlib.metadata
import json
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from analysis.logformat import (
    META_CALIBRATION,
    META_PROTOCOL,
    META_RIG,
    ChannelMeta,
    PlanMeta,
    ProgramMeta,
    RunMeta,
    SegmentMeta,
    SpecimenMeta,
    StepMeta,
)
from drivers.base import BackendInfo
from sim.motor import MotorParams

if TYPE_CHECKING:
    from rig.planning.plan import PlannedStep, Segment


def software_version() -> str:
    try:
        return f"shaker-rig {importlib.metadata.version('shaker-rig')}"
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover - run from a checkout
        return "shaker-rig (not installed)"


@dataclass(frozen=True)
class RunMetadata:
    """Everything the log says about a run before its first sample.

    ``records`` are further metadata records (name -> string map) written as they are: the
    resolved rig and protocol files, the backend's calibration details, the vibrometer's
    read-back settings. ``attachments`` are (name, bytes, media type).
    """

    run: RunMeta
    channels: dict[str, ChannelMeta]
    specimen: SpecimenMeta
    plan: PlanMeta
    records: Mapping[str, Mapping[str, str]] = field(default_factory=dict)
    attachments: tuple[tuple[str, bytes, str], ...] = ()


def segment_meta(seg: Segment) -> SegmentMeta:
    """A segment as the log records it: its program's kind and named fields."""
    return SegmentMeta(label=seg.label, duration_s=seg.duration_s, record=seg.record,
                       program=ProgramMeta(kind=seg.program.kind, fields=seg.program.fields()))


def plan_meta(steps: tuple[PlannedStep, ...]) -> PlanMeta:
    return PlanMeta(
        steps=tuple(StepMeta(index=s.index, kind=s.kind, summary=s.summary,
                             frequency_hz=s.frequency_hz, duration_s=s.duration_s,
                             segments=tuple(segment_meta(g) for g in s.segments))
                    for s in steps),
        duration_s=sum(s.duration_s for s in steps))


def channel_meta(info: BackendInfo) -> dict[str, ChannelMeta]:
    out = {}
    for c in info.channels:
        storage = (f"int32 codes of {c.resolution!r} {c.unit}" if c.resolution > 0 else
                   "float64: the backend's values are not whole ADC codes")
        out[c.name] = ChannelMeta(role=str(c.role), unit=c.unit, full_scale=c.full_scale,
                                  resolution=c.resolution, ac_coupling_hz=c.ac_coupling_hz,
                                  storage=storage)
    return out


def build_metadata(*, name: str, steps: tuple[PlannedStep, ...], info: BackendInfo,
                   motor: MotorParams, backend_spec: str, block_size: int, queue_blocks: int,
                   protocol=None, extra: Mapping[str, Mapping[str, str]] | None = None,
                   clock: Callable[[], float] = time.time) -> RunMetadata:
    """The metadata of a run of ``steps`` on a started-to-be backend.

    ``protocol`` (a :class:`rig.files.protocol.Protocol`), when the run comes from a file, adds the
    resolved rig and protocol and attaches both files as they were written.
    """
    run = RunMeta(
        protocol=name, software=software_version(), backend_spec=backend_spec,
        backend=info.description, simulated=info.simulated,
        start_unix_ns=int(clock() * 1e9), sample_rate_hz=info.sample_rate_hz,
        requested_rate_hz=info.requested_rate_hz, ai_latency_samples=info.ai_latency_samples,
        block_size=block_size, queue_blocks=queue_blocks,
        vibrometer_frame=info.vibrometer_frame, rest_displacement_m=info.rest_displacement_m,
        participation_kg=motor.participation,
    )
    specimen = SpecimenMeta(spring_stiffness_n_per_m=motor.spring_stiffness, kappa=motor.kappa,
                            preload_ratio=motor.preload_ratio, compression_m=motor.compression)
    records: dict[str, Mapping[str, str]] = {}
    attachments: tuple[tuple[str, bytes, str], ...] = ()
    if protocol is not None:
        records[META_RIG] = {"name": protocol.rig.name, "config": protocol.rig.model_dump_json(),
                             "file": _basename(protocol.rig_doc.path),
                             "revision": str(protocol.rig.revision)}
        if getattr(protocol, "resolved", None) is not None:
            records[META_RIG]["current_revision"] = str(protocol.resolved.current)
        records[META_PROTOCOL] = {
            "name": protocol.name, "head": protocol.head.model_dump_json(),
            "steps": json.dumps([[t.name, s.model_dump()] for t, s in protocol.steps])}
        attachments = (
            (f"protocol/{_basename(protocol.doc.path)}", protocol.doc.text.encode(),
             "application/yaml"),
            (f"rig/{_basename(protocol.rig_doc.path)}", protocol.rig_doc.text.encode(),
             "application/yaml"))
    if info.settings:
        records[META_CALIBRATION] = {k: v if isinstance(v, str) else json.dumps(v)
                                     for k, v in info.settings.items()}
    records.update(extra or {})
    return RunMetadata(run, channel_meta(info), specimen, plan_meta(steps), records,
                       attachments)


def _basename(path: str) -> str:
    return path.replace("\\", "/").rsplit("/", 1)[-1]


def safety_record(limits) -> dict[str, str]:
    """The ``safety`` metadata record of a run: the bounds its data are judged valid by
    (``rig.planning.steps.validity`` reads them back), from its ``SafetyLimits``."""
    from drivers.base import STANDARD_GRAVITY

    return {"drive_v": repr(limits.drive), "alarm_band_db": repr(limits.alarm_band_db),
            "abort_band_db": repr(limits.abort_band_db), "hold_s": repr(limits.hold_s),
            "drive_hold_s": repr(limits.drive_hold_s), "distortion": repr(limits.distortion),
            "min_target_g": repr(limits.min_target / STANDARD_GRAVITY)}


def audit_record(protocol, operator: str = "", sample: str = "") -> dict[str, str]:
    """The ``audit`` metadata record: who ran what on which sample, where, with what software,
    and the calibration dates of the sensors (the operator and sample given, else the rig
    file's ``lab`` defaults). The wall-clock start and end are the run and end records'."""
    import getpass
    import socket

    lab = protocol.rig.lab
    try:
        user = getpass.getuser()
    except (KeyError, OSError):  # no user name in this environment
        user = ""
    sensors = "; ".join(
        f"{c.name}: calibrated {c.calibrated or 'unknown'}, due {c.due or 'unknown'}"
        for c in protocol.rig.channels if c.calibrated or c.due or c.kind != "voltage")
    return {"operator": operator or lab.operator, "sample": sample or lab.sample,
            "host": socket.gethostname(), "user": user, "software": software_version(),
            "rig_file": _basename(protocol.rig_doc.path),
            "rig_revision": str(protocol.rig.revision), "sensors": sensors}
