"""The base of the log's typed metadata records, the error every reader raises, and how a
log's wall-clock times are written for people."""

from __future__ import annotations

import json
from typing import Any

from pydantic import BaseModel, ConfigDict, ValidationError

#: A log's wall-clock time as people read it, and as a catalog keeps it (ISO 8601).
SHOWN_UTC, ISO_UTC = "%Y-%m-%d %H:%M:%S UTC", "%Y-%m-%dT%H:%M:%SZ"


def utc(ns, fmt: str = SHOWN_UTC) -> str | None:
    """A wall-clock time of a log (ns since the epoch, as the run and end records hold it) as
    UTC text; None where the log has none (0, or not a number)."""
    from datetime import UTC, datetime

    if not isinstance(ns, int) or isinstance(ns, bool) or ns <= 0:
        return None
    return datetime.fromtimestamp(ns / 1e9, UTC).strftime(fmt)


class LogError(ValueError):
    """Not a run log, or damaged before anything useful."""


class _Meta(BaseModel):
    model_config = ConfigDict(frozen=True, extra="ignore", allow_inf_nan=False)

    def to_record(self) -> dict[str, str]:
        """The MCAP metadata record: text as it is, everything else as JSON."""
        out = {}
        for name, value in self.model_dump(mode="json").items():
            out[name] = value if isinstance(value, str) else json.dumps(value)
        return out

    @classmethod
    def from_record(cls, record: dict[str, str], name: str):
        """Parse a metadata record; :class:`LogError` names the record and the key."""
        data: dict[str, Any] = {}
        for key, field in cls.model_fields.items():
            if key not in record:
                continue
            raw = record[key]
            data[key] = raw if field.annotation is str else _json(raw, name, key)
        return _validate(cls, data, name)


def _validate(cls, data: Any, name: str):
    try:
        return cls.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        key = ".".join(str(p) for p in err["loc"]) or "(the record)"
        raise LogError(f"metadata '{name}', key {key}: {err['msg']}") from None


def _json(raw: str, name: str, key: str):
    try:
        return json.loads(raw)
    except (ValueError, TypeError, RecursionError):
        raise LogError(f"metadata '{name}', key {key}: not valid JSON") from None
