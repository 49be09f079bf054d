"""The run log: one MCAP file per run, written as the run goes.

Layout (``analysis.recording`` reads it; ``LOG_FORMAT`` versions it):

| topic       | encoding            | what                                                    |
|-------------|---------------------|---------------------------------------------------------|
| /raw        | x-rig-raw-v1        | every AI block: int32 ADC codes (lossless) or float64   |
| /drive      | x-rig-drive-v1      | every drive block, float32 volts (finer than any DAC)   |
| /control    | json (jsonschema)   | per controller update: target, measured, drive, gain    |
| /response   | json (jsonschema)   | per response window: excitation mN, velocity, offset    |
| /events     | json (jsonschema)   | step boundaries, prompts, alarms, aborts, lost samples  |

Binary messages start with ``<QIBB``: first sample index, samples, channels, encoding (1 int32
codes, 2 float32, 3 float64), then one flag byte per channel, then the channel-major payload.
Codes are multiplied by the channel's resolution (metadata ``channels``) to give SI values.

Metadata records: ``run`` (software, backend, rates), ``rig`` and ``protocol`` (resolved, JSON),
``channels``; the protocol and rig files are attachments. The last record is the metadata
``end`` with the outcome: a log without it is a crashed run. The writer closes a chunk (zstd)
every ``chunk_seconds`` of rig time, so a crash loses at most that much.

Log times are nanoseconds: the run's wall-clock start plus ``index / rate``, never accumulated.
"""

from __future__ import annotations

import json
import os
import struct
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from mcap.writer import CompressionType, Writer

from drivers.base import BackendInfo, Block

LOG_FORMAT = "rig-log-1"
RAW_ENCODING = "x-rig-raw-v1"
DRIVE_ENCODING = "x-rig-drive-v1"
HEADER = struct.Struct("<QIBB")
ENC_INT32, ENC_FLOAT32, ENC_FLOAT64 = 1, 2, 3

CONTROL_SCHEMA = {
    "type": "object",
    "properties": {
        "t": {"type": "number", "description": "s from the run's start"},
        "step": {"type": "integer"},
        "segment": {"type": "string"},
        "frequency_hz": {"type": "number"},
        "target_g": {"type": "number"},
        "measured_g": {"type": "number"},
        "error_db": {"type": "number"},
        "drive_v": {"type": "number"},
        "gain_g_per_v": {"type": "number"},
        "status": {"type": "string"},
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


class Recorder:
    """Writes one run's MCAP log. ``start`` first, ``finish`` last (on every exit path).

    Parameters
    ----------
    path : where to write (the folder must exist)
    chunk_seconds : rig time between chunk closes (a crash loses at most this)
    clock : wall-clock source for the run's start time (injectable for tests)
    """

    def __init__(self, path: str | Path, *, chunk_seconds: float = 1.0,
                 clock: Callable[[], float] = time.time) -> None:
        self.path = Path(path)
        self.chunk_seconds = chunk_seconds
        self._clock = clock
        self._file = None
        self._writer: Writer | None = None
        self._rate = 0.0
        self._start_ns = 0
        self._resolution: np.ndarray | None = None
        self._last_flush_index = 0
        self._finished = False
        self.bytes_raw_samples = 0  # the samples as float32 would take, for the size figure

    # ---- lifecycle -------------------------------------------------------------------------

    @property
    def is_open(self) -> bool:
        """Started and not yet finished: messages can be written."""
        return self._writer is not None and not self._finished

    def start(self, info: BackendInfo, metadata: dict[str, dict[str, Any]],
              attachments: list[tuple[str, bytes, str]] = ()) -> None:
        self._file = open(self.path, "wb")  # noqa: SIM115 - closed in finish()
        w = Writer(self._file, chunk_size=64 * 1024 * 1024, compression=CompressionType.ZSTD)
        w.start(profile="", library=f"shaker-rig {LOG_FORMAT}")
        self._writer = w
        self._rate = info.sample_rate_hz
        self._start_ns = int(self._clock() * 1e9)
        self._resolution = np.array([c.resolution for c in info.channels])
        self._ch = {
            "raw": w.register_channel("/raw", RAW_ENCODING, 0, {"layout": HEADER.format}),
            "drive": w.register_channel("/drive", DRIVE_ENCODING, 0, {"layout": HEADER.format}),
        }
        for topic, schema, title in (("control", CONTROL_SCHEMA, "rig.Control"),
                                     ("response", RESPONSE_SCHEMA, "rig.Response"),
                                     ("events", EVENT_SCHEMA, "rig.Event")):
            sid = w.register_schema(title, "jsonschema", json.dumps(schema).encode())
            self._ch[topic] = w.register_channel(f"/{topic}", "json", sid)
        channels = {
            c.name: json.dumps({"unit": c.unit, "full_scale": c.full_scale,
                                "resolution": c.resolution})
            for c in info.channels
        }
        w.add_metadata("channels", channels)
        base = {"format": LOG_FORMAT, "start_unix_ns": str(self._start_ns),
                "sample_rate_hz": repr(info.sample_rate_hz),
                "requested_rate_hz": repr(info.requested_rate_hz),
                "ai_latency_samples": str(info.ai_latency_samples),
                "backend": info.description}
        for name, fields in metadata.items():
            data = {k: v if isinstance(v, str) else json.dumps(v) for k, v in fields.items()}
            if name == "run":
                data = {**base, **data}
            w.add_metadata(name, data)
        if "run" not in metadata:
            w.add_metadata("run", base)
        for name, data, media in attachments:
            w.add_attachment(self._start_ns, self._start_ns, name, media, data)
        self._flush()

    def finish(self, outcome: dict[str, Any]) -> None:
        """Write the end record and the index, and close. Idempotent."""
        if self._finished or self._writer is None:
            return
        self._finished = True
        data = {k: v if isinstance(v, str) else json.dumps(v) for k, v in outcome.items()}
        data["finished_unix_ns"] = str(int(self._clock() * 1e9))
        self._writer.add_metadata("end", data)
        self._writer.finish()
        self._file.flush()
        os.fsync(self._file.fileno())
        self._file.close()

    def abandon(self) -> None:
        """Close the file without the end record (what a crash leaves), for tests."""
        if self._writer is not None and not self._finished:
            self._writer.flush()
            self._file.close()
            self._finished = True

    # ---- messages --------------------------------------------------------------------------

    def time_ns(self, index: int) -> int:
        """Log time of a sample: the run's start plus index / rate (integer arithmetic)."""
        return self._start_ns + round(index * 1e9 / self._rate)

    def raw(self, block: Block) -> None:
        data = block.data
        c, n = data.shape
        res = self._resolution
        payload = None
        enc = ENC_FLOAT64
        if res is not None and np.all(res > 0):
            codes = np.rint(data / res[:, None])
            if np.all(np.abs(data - codes * res[:, None]) <= 1e-6 * res[:, None]) and \
                    np.all(np.abs(codes) < 2**31):
                payload = codes.astype("<i4").tobytes()
                enc = ENC_INT32
        if payload is None:
            payload = data.astype("<f8").tobytes()
        head = HEADER.pack(block.index, n, c, enc) + bytes(block.flags.astype(np.uint8))
        self._message("raw", block.index, head + payload)
        self.bytes_raw_samples += c * n * 4
        self._maybe_flush(block.index + n)

    def drive(self, start_index: int, samples: np.ndarray) -> None:
        head = HEADER.pack(start_index, samples.size, 1, ENC_FLOAT32) + b"\0"
        self._message("drive", start_index, head + samples.astype("<f4").tobytes())

    def control(self, index: int, record: dict) -> None:
        self._json("control", index, record)

    def response(self, index: int, record: dict) -> None:
        self._json("response", index, record)

    def event(self, index: int, kind: str, message: str, **fields) -> None:
        self._json("events", index, {"index": index, "kind": kind, "message": message, **fields})

    # ---- internals -------------------------------------------------------------------------

    def _json(self, topic: str, index: int, record: dict) -> None:
        rec = {"t": index / self._rate, **record}
        rec = {k: (None if isinstance(v, float) and v != v else v) for k, v in rec.items()}
        self._message(topic, index, json.dumps(rec, allow_nan=False,
                                               default=_jsonable).encode())

    def _message(self, topic: str, index: int, data: bytes) -> None:
        t = self.time_ns(index)
        self._writer.add_message(self._ch[topic], log_time=t, data=data, publish_time=t)

    def _maybe_flush(self, index: int) -> None:
        if index - self._last_flush_index >= self.chunk_seconds * self._rate:
            self._flush()
            self._last_flush_index = index

    def _flush(self) -> None:
        self._writer.flush()


def _jsonable(x):
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(f"cannot log {type(x).__name__}")
