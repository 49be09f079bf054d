"""Subscribers from installed packages: the ``rig.subscribers`` entry-point group.

A package declares ``name = "pkg.module:factory"`` under ``[project.entry-points.
"rig.subscribers"]``; ``rig run --with name`` (repeatable) calls ``factory(context)`` with a
:class:`RunContext` once the run's log is named, and subscribes what it returns to the run's
stream (:mod:`rig.run.stream`: any callable taking a record, optionally with ``name``,
``essential`` and ``attach``). Every record carries the plan's step it belongs to
(:mod:`rig.run.records`), so a subscriber needs no event text to know where the run is.

The built-in one: ``events`` (:class:`rig.subscribers.event_lines.EventLines`), the run's events as
JSON
lines beside the log.
"""

from __future__ import annotations

import importlib.metadata
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rig.errors import UsageError

ENTRY_POINT_GROUP = "rig.subscribers"


@dataclass(frozen=True)
class RunContext:
    """What a subscriber's factory is told about the run it joins."""

    plan: Any  # rig.planning.plan.Plan
    log_path: Path
    backend_spec: str


def installed() -> dict[str, importlib.metadata.EntryPoint]:
    return {ep.name: ep for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)}


def check_names(names: Sequence[str]) -> None:
    """Refuse an unknown ``--with`` name before anything is opened."""
    known = installed()
    for name in names:
        if name not in known:
            raise UsageError(f"--with {name}: no subscriber of that name is installed "
                             f"(installed: {', '.join(sorted(known)) or 'none'})")


def subscribers(names: Sequence[str], context: RunContext) -> list:
    """The subscribers ``names`` name, made for ``context``."""
    check_names(names)
    known = installed()
    out = []
    for name in names:
        try:
            out.append(known[name].load()(context))
        except Exception as exc:  # noqa: BLE001 - a plug-in's own failure, named
            raise UsageError(f"--with {name}: the subscriber could not be made "
                             f"({type(exc).__name__}: {exc}); nothing was driven") from None
    return out
