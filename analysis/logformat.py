"""The run log's schema: topic names, encodings, message schemas, the binary block header and the
typed metadata records. The recorder (``rig.subscribers.recorder``), the reader
(:mod:`analysis.recording`), ``rig info``, ``rig recover`` and ``rig analyze`` all use this
module and nothing else to know what a log holds.

One MCAP file per run:

| topic        | encoding                     | what                                          |
|--------------|------------------------------|-----------------------------------------------|
| ``/raw``     | protobuf ``rig.RawBlock``    | every AI block: integer ADC codes with their  |
|              |                              | scale (lossless), or float64 where the        |
|              |                              | backend gives floats                          |
| ``/drive``   | protobuf ``rig.DriveBlock``  | every drive block, float32 volts              |
| ``/signals`` | protobuf ``rig.Signals``     | for plotting: base acceleration (g), beam     |
|              |                              | velocity (mm/s), displacement (mm), drive (V),|
|              |                              | 100 Hz low-pass (causal), every 16th sample   |
| ``/control`` | json (``jsonschema``)        | per controller update: target, measured, drive|
| ``/response``| json (``jsonschema``)        | per response window: excitation, velocity     |
| ``/events``  | json (``jsonschema``)        | step and segment boundaries, prompts, alarms  |
| ``/log``     | json (``foxglove.Log``)      | the same events for Foxglove's Log panel      |

The protobuf messages and their schema (a ``FileDescriptorSet``, Foxglove's ``protobuf``
schema encoding) are in :mod:`analysis.log_messages`. Codes times their ``resolution`` are SI
values; ``/signals`` is derived and plotted, never read back (``/raw`` is the record).

Metadata records (each a string map; every value that is not text is JSON): ``run``
(:class:`RunMeta`), ``channels`` (one :class:`ChannelMeta` per channel, by name, in row order),
``specimen`` (:class:`SpecimenMeta`), ``plan`` (:class:`PlanMeta`: steps and their segments,
every structure by name), ``rig`` and ``protocol`` (the resolved files as JSON), optional
``calibration`` and ``vibrometer``; the protocol and rig files are attachments. The last record
is ``end`` (:class:`EndMeta`): a log without it is a crashed run.

Times are nanoseconds from the run's wall-clock start plus ``index / rate``, never accumulated.
A message's *log time* is when the run had read that far: a raw block's own first sample, and
for the others the first sample of the latest raw block (the drive is written ahead of the
inputs, a response window describes the past), ``/signals`` excepted (its own sample). So log
times never decrease, per topic and across the file. The sample a message refers to is in
the message; its *publish time* is its log time (logs written before December 2026 have the
sample referred to there: nothing reads it).
"""

from __future__ import annotations

import hashlib
import json

import numpy as np

from analysis.log_meta import LogError, _json, _Meta, _validate  # noqa: F401 - re-exported
from analysis.log_plan import (  # noqa: F401 - the schema's names, in one module for readers
    EnvelopeMeta,
    PlanMeta,
    ProgramMeta,
    SegmentEvent,
    SegmentMeta,
    StepMeta,
    SweepMeta,
)

LOG_FORMAT = "rig-log-4"
#: The formats this software reads: its own, and the one before (segments as sine fields).
READABLE_FORMATS = ("rig-log-3", LOG_FORMAT)

TOPIC_RAW, TOPIC_DRIVE = "/raw", "/drive"
TOPIC_CONTROL, TOPIC_RESPONSE, TOPIC_EVENTS = "/control", "/response", "/events"
TOPIC_LOG = "/log"
JSON_TOPICS = (TOPIC_CONTROL, TOPIC_RESPONSE, TOPIC_EVENTS)
PROTOBUF = "protobuf"
TOPIC_SIGNALS = "/signals"
#: The schema of each protobuf topic.
PROTOBUF_TOPICS = {TOPIC_RAW: "RawBlock", TOPIC_DRIVE: "DriveBlock", TOPIC_SIGNALS: "Signals"}
#: ``/signals`` carries every SIGNALS_DECIMATION-th sample (266.7 S/s at 4266.67 S/s: ten
#: points per cycle at 26 Hz, above twice the low-pass's 100 Hz).
SIGNALS_DECIMATION = 16
FLAG_OVERRANGE, FLAG_FAULT = 1, 2

# metadata record names
META_RUN, META_CHANNELS, META_SPECIMEN, META_PLAN = "run", "channels", "specimen", "plan"
META_RIG, META_PROTOCOL, META_CALIBRATION, META_END = "rig", "protocol", "calibration", "end"
META_VIBROMETER = "vibrometer"
#: A summary log's record: ``samples: none`` (no /raw, /drive or /signals were written).
META_LOG = "log"

CONTROL_SCHEMA = {
    "type": "object",
    "properties": {
        "t": {"type": "number", "description": "s from the run's start"},
        "step": {"type": "integer"},
        "segment": {"type": "string"},
        "frequency_hz": {"type": "number"},
        "target_g": {"type": "number"},
        "measured_g": {"type": "number"},
        "error_db": {"type": ["number", "null"],
                     "description": "null while the target or the measurement is zero"},
        "alarm_band_db": {"type": "number", "description": "the alarm band in force, where a "
                          "sine profile's piece sets its own (else the protocol's, in the "
                          "safety metadata)"},
        "abort_band_db": {"type": "number", "description": "the abort band in force, likewise"},
        "control_channels": {"type": "object", "additionalProperties": {"type": "number"},
                             "description": "several control channels: each one's "
                                            "drive-frequency amplitude, g"},
        "limiting": {"type": "string", "description": "several limits: the one lowering the "
                     "target now (a channel's name, or 'beam velocity' / 'beam displacement'); "
                     "empty while none does"},
        "open_loop": {"type": "boolean", "description": "true in the loop check: the drive "
                      "is the prior's, the level not controlled (nor judged in tolerance)"},
        "controlled_by": {"type": "string", "description": "the control channel that set "
                          "measured_g (maximum, minimum), or 'average'"},
        "ready": {"type": "boolean",
                  "description": "the level's tracker holds a whole window (after a sweep "
                                 "starts it fills first): measured_g and error_db are a whole "
                                 "window's; absent in logs before it was written"},
        "drive_v": {"type": "number"},
        "gain_g_per_v": {"type": "number"},
        "status": {"type": "string"},
        "saturated": {"type": "boolean", "description": "the drive at its limit"},
        "distortion": {"type": ["number", "null"],
                       "description": "the base acceleration's harmonics and noise over its "
                                      "fundamental (rms ratio) in the block; null where not "
                                      "measured"},
        "notch_db": {"type": "number",
                     "description": "how far the response limit lowered the target, dB"},
        "response": {"type": ["number", "null"],
                     "description": "the limited response amplitude, SI (m/s or m); null "
                                    "without a response limit"},
        "phase_deg": {"type": ["number", "null"],
                      "description": "phase_lock only: the beam displacement's phase against "
                                     "the modal force at the drive frequency; null until "
                                     "measured"},
        "phase_target_deg": {"type": "number", "description": "phase_lock only: its target"},
        "locked": {"type": "boolean", "description": "phase_lock only: the lock holds"},
    },
}
RESPONSE_SCHEMA = {
    "type": "object",
    "properties": {
        "t": {"type": "number"},
        "step": {"type": "integer"},
        "frequency_hz": {"type": "number"},
        "excitation_mN": {"type": "number"},
        "base_acceleration_g": {"type": "number"},
        "velocity_amplitude_mm_s": {"type": "number",
                                    "description": "fundamental harmonic, relative to supports"},
        "offset_mm": {"type": "number"},
        "harmonics_mm_s": {"type": "array", "items": {"type": "number"}},
        "direction": {"type": "string"},
    },
}
EVENT_SCHEMA = {
    "type": "object",
    "properties": {
        "t": {"type": "number"},
        "index": {"type": "integer"},
        "kind": {"type": "string"},
        "message": {"type": "string"},
    },
}
#: Foxglove's well-known log message (its Log panel shows it), in its JSON form.
FOXGLOVE_LOG_SCHEMA = {
    "title": "foxglove.Log",
    "type": "object",
    "properties": {
        "timestamp": {"type": "object", "properties": {"sec": {"type": "integer",
                                                               "minimum": 0},
                                                       "nsec": {"type": "integer",
                                                                "minimum": 0}}},
        "level": {"type": "integer", "enum": [0, 1, 2, 3, 4, 5],
                  "description": "0 unknown, 1 debug, 2 info, 3 warning, 4 error, 5 fatal"},
        "message": {"type": "string"},
        "name": {"type": "string"},
        "file": {"type": "string"},
        "line": {"type": "integer", "minimum": 0},
    },
}
LOG_INFO, LOG_WARNING, LOG_ERROR = 2, 3, 4

#: (topic, schema name, JSON schema) of the JSON topics.
JSON_SCHEMAS = ((TOPIC_CONTROL, "rig.Control", CONTROL_SCHEMA),
                (TOPIC_RESPONSE, "rig.Response", RESPONSE_SCHEMA),
                (TOPIC_EVENTS, "rig.Event", EVENT_SCHEMA),
                (TOPIC_LOG, "foxglove.Log", FOXGLOVE_LOG_SCHEMA))

#: Event kinds with a meaning for the readers.
EVENT_SEGMENT = "segment"


# --------------------------------------------------------------------------------------------
# Typed metadata
# --------------------------------------------------------------------------------------------


class RunMeta(_Meta):
    """What the run was: software, backend, rates and the constants the analysis needs."""

    format: str = LOG_FORMAT
    protocol: str
    software: str
    backend_spec: str = ""
    backend: str = ""
    simulated: bool = False
    start_unix_ns: int
    sample_rate_hz: float
    requested_rate_hz: float
    ai_latency_samples: int
    block_size: int
    queue_blocks: int
    vibrometer_frame: str
    rest_displacement_m: float = 0.0
    participation_kg: float


class ChannelMeta(_Meta):
    """One AI channel, as the row of that index in every ``/raw`` block."""

    role: str
    unit: str
    full_scale: float
    resolution: float = 0.0  # 0: stored as float64
    ac_coupling_hz: float = 0.0
    storage: str = ""
    #: its row in the ``/raw`` blocks (a metadata map has no order; older logs relied on theirs)
    row: int | None = None


class SpecimenMeta(_Meta):
    spring_stiffness_n_per_m: float
    kappa: float
    preload_ratio: float
    compression_m: float


class EndMeta(_Meta):
    outcome: str  # completed | aborted | interrupted | error | crashed (recovered)
    reason: str = ""
    samples: int = 0
    duration_s: float = 0.0
    steps_completed: int = 0
    steps_planned: int = 0
    finished_unix_ns: int = 0
    failures: tuple[str, ...] = ()  # subscribers that failed and were detached
    recovered: bool = False  # written by rig recover for a crashed run
    last_log_time_ns: int = 0  # recovered: the log time of the last intact message
    metadata_digest: str = ""  # of the metadata records written before the run
    supervisor: str = ""  # recovered: what the supervisor did when the worker died


def metadata_digest(records: dict[str, dict[str, str]]) -> str:
    """SHA-256 of the metadata records (all but ``end``), whatever order they were read in:
    the end record carries it, so a reader detects a record changed after the run."""
    canon = json.dumps({k: dict(sorted(v.items())) for k, v in sorted(records.items())
                        if k != META_END}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canon.encode()).hexdigest()


def channels_record(channels: dict[str, ChannelMeta]) -> dict[str, str]:
    return {name: json.dumps({**meta.model_dump(mode="json"), "row": row})
            for row, (name, meta) in enumerate(channels.items())}


def parse_channels(record: dict[str, str]) -> dict[str, ChannelMeta]:
    """The channels in row order: by their ``row`` (the record's own order where none has
    one)."""
    out = {name: _validate(ChannelMeta, _json(raw, META_CHANNELS, name),
                           f"{META_CHANNELS}.{name}") for name, raw in record.items()}
    if not out:
        raise LogError(f"metadata '{META_CHANNELS}' lists no channel")
    rows = [m.row for m in out.values()]
    if all(r is not None for r in rows):
        if sorted(rows) != list(range(len(rows))):
            raise LogError(f"metadata '{META_CHANNELS}': rows {sorted(rows)} are not "
                           f"0..{len(rows) - 1}")
        out = dict(sorted(out.items(), key=lambda kv: kv[1].row))
    return out


# --------------------------------------------------------------------------------------------
# Binary blocks
# --------------------------------------------------------------------------------------------


def decode_block(messages, msg: bytes) -> tuple[int, int, np.ndarray, np.ndarray]:
    """(first index, samples, flags (channels,), SI values (channels, samples)) of a ``/raw``
    message; raises ``ValueError`` on damage."""
    try:
        m = messages.raw_block.FromString(msg)
    except Exception as exc:  # protobuf's DecodeError, and whatever a damaged buffer raises
        raise ValueError(f"undecodable block: {exc}") from None
    n = m.samples
    values = np.empty((len(m.channels), n))
    flags = np.empty(len(m.channels), np.uint8)
    for i, ch in enumerate(m.channels):
        v = np.asarray(ch.codes, float) * ch.resolution if len(ch.codes) else \
            np.asarray(ch.values, float)
        if v.size != n:
            raise ValueError(f"channel {i} has {v.size} samples, the block {n}")
        values[i] = v
        flags[i] = ch.flags
    return m.first_index, n, flags, values


def decode_drive(messages, msg: bytes) -> tuple[int, np.ndarray]:
    """(first index, volts) of a ``/drive`` message; raises ``ValueError`` on damage."""
    try:
        m = messages.drive_block.FromString(msg)
    except Exception as exc:
        raise ValueError(f"undecodable drive block: {exc}") from None
    with np.errstate(invalid="ignore"):  # a damaged float may be a signalling NaN: a NaN
        v = np.asarray(m.volts, float)
    if v.size != m.samples:
        raise ValueError(f"{v.size} volts for {m.samples} samples")
    return m.first_index, v
