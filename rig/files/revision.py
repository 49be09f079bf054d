"""The next revision of a rig file: what a calibration found, written into a new file.

A calibration never writes over the rig file it started from. It writes the next revision
beside it (``NAME.r2.yaml`` from ``NAME.yaml``, ``NAME.r3.yaml`` from that), created
exclusively: an existing file is never replaced. The new file is the old one with its comments,
key order and layout kept (ruamel.yaml's round trip), the changed values set, ``revision``
raised by one, and a ``history`` entry appended with the date, the workflow, each changed key
as ``old -> new``, the result in a line and the log it came from. The file written is then read
back through the product's own safe loader and validated; if it does not validate it is removed
and the error raised, so a broken revision never stays on disk.
"""

from __future__ import annotations

import io
import os
import re
from collections.abc import Mapping
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from ruamel.yaml import YAML
from ruamel.yaml.comments import CommentedMap, CommentedSeq

from rig.files.yamlfile import key_path

_REVISION = re.compile(r"\.r([0-9]+)$")


def revision_path(path: Path, revision: int) -> Path:
    """``NAME.yaml`` or ``NAME.rK.yaml`` -> ``NAME.r<revision>.yaml`` beside it."""
    stem = _REVISION.sub("", path.stem)
    return path.with_name(f"{stem}.r{revision}{path.suffix}")


def _flow(value: Any) -> Any:
    """Lists of numbers are written on one line; mappings keep block style."""
    if isinstance(value, Mapping):
        m = CommentedMap()
        for k, v in value.items():
            m[k] = _flow(v)
        return m
    if isinstance(value, list | tuple):
        s = CommentedSeq(_flow(v) for v in value)
        if all(not isinstance(v, Mapping | list | tuple) for v in value):
            s.fa.set_flow_style()
        return s
    return value


def _shown(value: Any) -> str:
    if isinstance(value, Mapping | list | tuple):
        return "(table)" if value else "(none)"
    return "(none)" if value is None else str(value)


def write_revision(path: str | Path, changes: Mapping[tuple[str, ...], Any], *, workflow: str,
                   result: str, log: str = "", out: str | Path | None = None,
                   now: datetime | None = None) -> Path:
    """Write the next revision of the rig file ``path`` with ``changes`` (key path -> value,
    as the file writes it: ``("channels", "acceleration", "sensitivity"): "97.9 mV/g"``).
    Returns the new file's path; raises FileExistsError if it exists, and the loader's
    FileError if the result does not validate."""
    from rig.files.config import load_rig

    path = Path(path)
    rt = YAML(typ="rt")  # round trip: its constructor is ruamel's SafeConstructor's subclass
    rt.preserve_quotes = True
    rt.width = 4096  # a line is never folded: the file keeps its own layout
    data = rt.load(path.read_text(encoding="utf-8"))
    revision = int(data.get("revision", 1)) + 1
    changed = {}
    for keys, value in changes.items():
        node = data
        written = []
        for k in keys[:-1]:
            if hasattr(k, "locate"):  # e.g. rig.files.channels.ChannelOf: found in the file
                k = k.locate(node)
            elif node.get(k) is None:
                node[k] = CommentedMap()
            written.append(k)
            node = node[k]
        changed[key_path((*written, keys[-1]))] = \
            f"{_shown(node.get(keys[-1]))} -> {_shown(value)}"
        key = keys[-1]
        kin = [k for k in node if isinstance(k, str) and key.startswith(k)]
        if key not in node and kin:  # a new key goes beside its kin (ai_latency_fraction)
            node.insert(list(node).index(max(kin, key=len)) + 1, key, _flow(value))
        else:
            node[key] = _flow(value)
    if "revision" in data:
        data["revision"] = revision
    else:
        at = list(data).index("description") + 1 if "description" in data else \
            list(data).index("name") + 1 if "name" in data else len(data)
        data.insert(at, "revision", revision)
    when = (now or datetime.now(UTC)).strftime("%Y-%m-%dT%H:%M:%SZ")
    entry = {"date": when, "workflow": workflow, "revision": revision, "changed": changed,
             "result": result, **({"log": log} if log else {})}
    if data.get("history") is None:
        data["history"] = CommentedSeq()
    data["history"].append(_flow(entry))
    target = Path(out) if out is not None else revision_path(path, revision)
    buf = io.StringIO()
    rt.dump(data, buf)
    with open(target, "x", encoding="utf-8") as fh:  # never over an existing file
        fh.write(buf.getvalue())
        fh.flush()
        os.fsync(fh.fileno())
    try:
        load_rig(target)
    except Exception:
        target.unlink()
        raise
    return target
