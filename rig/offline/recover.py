"""Recovery of a crashed run log: every intact record is copied into a new, complete, indexed
MCAP file, which ends with an ``end`` record saying the run crashed and was recovered. The
source is read like any untrusted log (``analysis.logstream``: bounded, regular files only);
the copy is created exclusively and never overwrites a file.
"""

from __future__ import annotations

import contextlib
import json
import time
from pathlib import Path

from mcap.records import Attachment, Channel, Message, Metadata, Schema
from mcap.writer import CompressionType, Writer

from analysis.logformat import META_CHANNELS, META_END, META_RUN, EndMeta, LogError
from analysis.logstream import MAGIC, open_log, records


def recover(src: str | Path, dst: str | Path) -> dict:
    """Copy what is readable of ``src`` into ``dst``. Returns a summary.

    A log that already has its end record is copied as it is (its outcome is kept). Raises
    :class:`LogError` when ``src`` is not a run log of this software or ``dst`` cannot be made.
    """
    src, dst = Path(src), Path(dst)
    if dst.exists() and src.resolve() == dst.resolve():
        raise LogError("recover writes a new file: give another output path")
    from rig.session.supervisor import sidecar

    note = sidecar(src) or {}
    with open_log(str(src)) as fh:
        if fh.read(5) != MAGIC:
            raise LogError(f"{src}: not an MCAP file")
        fh.seek(0)
        try:
            out = open(dst, "xb")  # noqa: SIM115 - a recovered file never overwrites one
        except FileExistsError:
            raise LogError(f"{dst} exists: choose another output") from None
        except OSError as exc:
            raise LogError(f"cannot create {dst}: {exc.strerror}") from None
        try:
            with out:
                summary = _copy(fh, out, str(note.get("what", ""))[:500])
        except BaseException:
            with contextlib.suppress(OSError):
                dst.unlink()
            raise
    return summary


def _copy(fh, out, supervisor: str) -> dict:
    w = Writer(out, chunk_size=4 * 1024 * 1024, compression=CompressionType.ZSTD)
    w.start(profile="", library="shaker-rig recover")
    schema_ids: dict[int, int] = {0: 0}
    channel_ids: dict[int, int] = {}
    names: set[str] = set()
    messages = 0
    last_time = 0
    end = None
    problem = ""
    try:
        for rec in records(fh):
            if isinstance(rec, Schema):
                if rec.id not in schema_ids:
                    schema_ids[rec.id] = w.register_schema(rec.name, rec.encoding, rec.data)
            elif isinstance(rec, Channel):
                if rec.id not in channel_ids:
                    channel_ids[rec.id] = w.register_channel(
                        rec.topic, rec.message_encoding, schema_ids.get(rec.schema_id, 0),
                        dict(rec.metadata))
            elif isinstance(rec, Message):
                if rec.channel_id in channel_ids:
                    w.add_message(channel_ids[rec.channel_id], log_time=rec.log_time,
                                  data=rec.data, publish_time=rec.publish_time,
                                  sequence=rec.sequence)
                    messages += 1
                    last_time = max(last_time, rec.log_time)
            elif isinstance(rec, Metadata):
                if rec.name in names:
                    continue
                names.add(rec.name)
                if rec.name == META_END:
                    end = dict(rec.metadata)
                else:
                    w.add_metadata(rec.name, dict(rec.metadata))
            elif isinstance(rec, Attachment):
                w.add_attachment(rec.log_time, rec.create_time, rec.name, rec.media_type,
                                 rec.data)
    except Exception as exc:  # noqa: BLE001 - damage ends the copy, whatever it is
        problem = f"{type(exc).__name__}: {exc}"
    if not {META_RUN, META_CHANNELS} <= names:
        raise LogError("not a run log of this software (no 'run' and 'channels' metadata "
                       "could be read): nothing recovered" + (f"; {problem}" if problem else ""))
    recovered = end is None
    if end is None:
        end = EndMeta(outcome="crashed",
                      reason="the run crashed: this log was recovered by rig recover; data "
                             "after the last intact chunk are lost"
                             + (f"; {supervisor}" if supervisor else ""),
                      recovered=True, last_log_time_ns=last_time, supervisor=supervisor,
                      finished_unix_ns=int(time.time() * 1e9)).to_record()
    w.add_metadata(META_END, end)
    w.finish()
    return {"messages": messages, "recovered": recovered, "problem": problem,
            "outcome": end.get("outcome"), "end": json.dumps(end)}
