"""``rig run --with events``: the run's events as JSON lines in ``LOG.events.jsonl`` beside
the log, one object a line (``t``, ``index``, ``step``, ``kind``, ``message`` and the event's
fields), flushed as they come: what a lab's own tools follow (``tail -f``) without an MCAP
reader. A view: if it cannot write, it is detached and the run goes on."""

from __future__ import annotations

import json
from pathlib import Path

from rig.run.records import Event, RunStart

SUFFIX = ".events.jsonl"


class EventLines:
    name = "events"
    essential = False

    def __init__(self, context) -> None:
        self.path = Path(str(context.log_path) + SUFFIX)
        self._file = open(self.path, "x", encoding="utf-8")  # noqa: SIM115 - closed at run_end
        self._rate = 1.0

    def __call__(self, record) -> None:
        if isinstance(record, RunStart):
            self._rate = record.info.sample_rate_hz
        elif isinstance(record, Event):
            line = {"t": record.index / self._rate, "index": record.index, "step": record.step,
                    "kind": record.kind, "message": record.message, **record.fields}
            self._file.write(json.dumps(line, default=str) + "\n")
            self._file.flush()
            if record.kind == "run_end":
                self._file.close()
