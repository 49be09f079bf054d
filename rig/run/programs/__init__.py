"""Drive programs: the registry of what a segment can drive.

A segment of a plan carries one typed :class:`~rig.run.programs.base.DriveProgram`; the engine
performs any of them the same way (bluesky's RunEngine performs any message through its
registry of commands): it asks the program's player for drive blocks, lets it measure what
comes back, ramps down whatever is playing by that player's fade on every exit path, and has
the safety monitor check every block. The planner checks the limits against what each program
says it will reach (:meth:`~rig.run.programs.base.DriveProgram.peaks`), not against kind names.

The built-in programs: ``check``, ``control``, ``free``, ``open`` (:mod:`rig.run.programs.sine`),
``phase_lock`` (:mod:`rig.run.programs.phase_lock`), ``random``
(:mod:`rig.run.programs.random`) and ``prompt``. A package adds one under the
``rig.programs`` entry-point group (``name = "pkg.module:Class"``). An unknown kind is an
error where it is met (planning, or reading a log), never a default.
"""

from __future__ import annotations

import importlib.metadata
from typing import Any

from rig.run.programs.base import DriveProgram, Peaks, PlayContext, Player
from rig.run.programs.envelope import Envelope
from rig.run.programs.phase_lock import PhaseLock
from rig.run.programs.prompt import PromptProgram
from rig.run.programs.random import RandomProgram
from rig.run.programs.sine import SINE_PROGRAMS, SineCheck, SineControl, SineFree, SineOpen

ENTRY_POINT_GROUP = "rig.programs"
BUILTIN: tuple[type[DriveProgram], ...] = (*SINE_PROGRAMS, PhaseLock, RandomProgram,
                                           PromptProgram)


class UnknownProgramError(ValueError):
    """A drive program of a kind no registry knows."""


class ProgramRegistry:
    """Drive program classes by kind."""

    def __init__(self, types: tuple[type[DriveProgram], ...] = ()) -> None:
        self._types: dict[str, type[DriveProgram]] = {}
        for t in types:
            self.register(t)

    def register(self, cls: type[DriveProgram]) -> None:
        kind = getattr(cls, "kind", "")
        if not isinstance(kind, str) or not kind.isidentifier():
            raise ValueError(f"drive program kind {kind!r} is not an identifier")
        if kind in self._types:
            raise ValueError(f"a drive program {kind!r} is registered already")
        self._types[kind] = cls

    @property
    def kinds(self) -> list[str]:
        return list(self._types)

    def check(self, program: Any) -> DriveProgram:
        """``program`` itself, if it is a registered program; else :class:`UnknownProgramError`
        naming its kind and the known ones."""
        kind = getattr(program, "kind", None)
        cls = self._types.get(kind) if isinstance(kind, str) else None
        if cls is None or not isinstance(program, cls):
            raise UnknownProgramError(
                f"unknown drive program {kind if isinstance(kind, str) else program!r}; "
                f"drive programs are: {', '.join(self.kinds)}")
        return program

    def from_record(self, kind: str, fields: dict[str, Any]) -> DriveProgram:
        """A program from a log's record of it (its kind and named fields)."""
        cls = self._types.get(kind)
        if cls is None:
            raise UnknownProgramError(f"unknown drive program {kind!r}; drive programs are: "
                                      f"{', '.join(self.kinds)}")
        return cls.from_fields(fields)

    @classmethod
    def default(cls) -> ProgramRegistry:
        """The built-in programs and those installed packages declare (entry points)."""
        reg = cls(BUILTIN)
        for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
            reg.register(ep.load())
        return reg


__all__ = ["DriveProgram", "Envelope", "PhaseLock", "Peaks", "PlayContext", "Player",
           "ProgramRegistry", "PromptProgram", "RandomProgram", "SineCheck", "SineControl",
           "SineFree", "SineOpen", "UnknownProgramError"]
