"""Step types: the registry of what a protocol's steps can be.

Each step type is one class in one module (a :class:`~rig.planning.steps.base.StepType`) that owns
its
schema, its segments, its ``rig check`` summary, its expected levels and what ``rig analyze``
makes of its data. The built-in ones: ``prompt``, ``loop_check``, ``dwell``, ``level_sweep``,
``stepped_sine``, ``swept_sine``, ``ring_down``, ``record``, ``random``, and the phase-locked
``resonance_dwell``, ``backbone`` and ``phase_sweep`` (:mod:`rig.planning.steps.phase_plan`).

Adding a step type
------------------
1. Write a module with a schema and a :class:`~rig.planning.steps.base.StepType` subclass::

       class ChirpStep(Model):                       # rig.files.schema.Model: units, file:line:key
           frequency: Frequency
           excitation: Level
           record: Q("time", unit="s", gt=0, le=600) = "5 s"

       class Chirp(StepType):
           name = "chirp"                            # its key in protocol files
           model = ChirpStep

           def segments(self, step, ctx):            # what the engine does
               a = ctx.acceleration(step.excitation)
               return [ctx.check(step.frequency, min(ctx.check_level, a), ctx.check_time),
                       ctx.ramp("ramp up", step.frequency, ctx.check_level, a),
                       Segment(SineControl(step.frequency, Envelope("hold", a)),
                               "record", step.record),
                       ctx.ramp("ramp down", step.frequency, a, 0.0)]

           def analyze(self, data):                  # optional: what rig analyze reports
               ...

2. Register it: ``registry.register(Chirp())`` on a :class:`StepRegistry` passed to
   ``rig.files.protocol.load_protocol(..., steps=registry)``; or, for a package, declare it under
   the ``rig.steps`` entry-point group (``chirp = "mypkg.chirp:Chirp"``) and every ``rig``
   command finds it. The engine, the planner and the log need no change: the engine performs
   segments, whatever step made them.
"""

from __future__ import annotations

import importlib.metadata

from rig.planning.steps.backbone import Backbone
from rig.planning.steps.base import StepType
from rig.planning.steps.dwell import Dwell
from rig.planning.steps.level_sweep import LevelSweep
from rig.planning.steps.loop_check import LoopCheck
from rig.planning.steps.phase_sweep import PhaseSweep
from rig.planning.steps.prompt import Prompt
from rig.planning.steps.random import Random
from rig.planning.steps.record import Record
from rig.planning.steps.resonance_dwell import ResonanceDwell
from rig.planning.steps.ring_down import RingDown
from rig.planning.steps.stepped_sine import SteppedSine
from rig.planning.steps.swept_sine import SweptSine

ENTRY_POINT_GROUP = "rig.steps"
BUILTIN = (Prompt, LoopCheck, LevelSweep, Dwell, SteppedSine, SweptSine, RingDown, Record,
           Random, ResonanceDwell, Backbone, PhaseSweep)


class StepRegistry:
    """Step types by their protocol key."""

    def __init__(self, types: tuple[StepType, ...] = ()) -> None:
        self._types: dict[str, StepType] = {}
        for t in types:
            self.register(t)

    def register(self, step_type: StepType) -> None:
        name = step_type.name
        if not name.isidentifier():
            raise ValueError(f"step type name {name!r} is not an identifier")
        if name in self._types:
            raise ValueError(f"a step type {name!r} is registered already")
        self._types[name] = step_type

    def get(self, name: str) -> StepType | None:
        return self._types.get(name)

    @property
    def names(self) -> list[str]:
        return list(self._types)

    @classmethod
    def default(cls) -> StepRegistry:
        """The built-in step types and those installed packages declare (entry points)."""
        reg = cls(tuple(t() for t in BUILTIN))
        for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
            reg.register(ep.load()())
        return reg


__all__ = ["StepRegistry", "StepType"]
