"""``prompt``: no drive; the output stays at 0 V until the operator confirms ``text``."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from rig.run.programs.base import DriveProgram, Peaks, Player


@dataclass(frozen=True)
class PromptProgram(DriveProgram):
    text: str

    kind: ClassVar[str] = "prompt"
    drives: ClassVar[bool] = False

    def peaks(self, prior_gain) -> Peaks:
        return Peaks()

    def player(self, ctx, label, previous) -> Player:
        raise TypeError("a prompt drives nothing: the engine asks the operator instead")

    def describe(self) -> str:
        return f"prompt: {self.text}"
