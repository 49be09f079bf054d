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

    #: how its confirmations are logged (a person's: "person"; the live view's: "remote")
    kind = "--yes"

    def __init__(self) -> None:
        self.asked: list[str] = []
        self.answered_at: float | None = None

    def ask(self, text: str) -> None:
        self.asked.append(text)

    def answer(self) -> bool | None:
        import time

        self.answered_at = time.time()  # the wall clock of the confirmation, for the record
        return True


def confirmation(prompter) -> dict:
    """What the log keeps of a confirmation: by whom (``person``, ``--yes``, ``remote``) and
    when, wall-clock UTC."""
    import time
    from datetime import UTC, datetime

    at = getattr(prompter, "answered_at", None) or time.time()
    return {"by": getattr(prompter, "kind", "person"),
            "wall_utc": datetime.fromtimestamp(at, UTC).strftime("%Y-%m-%dT%H:%M:%S.%fZ")}
