"""Who answers the protocol's prompts: the engine asks a :class:`Prompter` and keeps the output
fed at 0 V until it answers. The console's prompter is
``rig.subscribers.console.ConsolePrompter``."""

from __future__ import annotations

from typing import Protocol


class Prompter(Protocol):
    def ask(self, text: str) -> None:
        """Show ``text`` to the operator; return at once."""

    def answer(self) -> bool | None:
        """True: confirmed; False: declined; None: still waiting."""


class AutoConfirm:
    """Confirms every prompt at once (``rig run --yes``, unattended runs, tests)."""

    def __init__(self) -> None:
        self.asked: list[str] = []

    def ask(self, text: str) -> None:
        self.asked.append(text)

    def answer(self) -> bool | None:
        return True
