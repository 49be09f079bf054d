"""Who answers the protocol's prompts: the engine asks a :class:`Prompter` (:func:`ask`) and keeps
the output fed at 0 V until it answers. The console's prompter is
``rig.subscribers.console.ConsolePrompter``, the live view's
``rig.subscribers.live_prompt.RemotePrompter``; :class:`FirstAnswer` asks several at once (the
terminal and the live view) and takes whichever answers first."""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

from rig.run.outcome import RunAbortError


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


class FirstAnswer:
    """Asks every prompter at once; the first to answer answers (the others are told, through
    their optional ``withdraw(answer, by)``, that the prompt is answered). Its ``kind``,
    ``answered_at`` and ``client`` are those of the one that answered."""

    def __init__(self, *prompters) -> None:
        self.prompters = prompters
        self.by = None

    def ask(self, text: str) -> None:
        self.by = None
        for p in self.prompters:
            p.ask(text)

    def answer(self) -> bool | None:
        for p in self.prompters:
            ans = p.answer()
            if ans is not None:
                self.by = p
                for other in self.prompters:
                    if other is not p and hasattr(other, "withdraw"):
                        other.withdraw(ans, getattr(p, "kind", "person"))
                return ans
        return None

    @property
    def kind(self) -> str:
        return getattr(self.by, "kind", "person")

    @property
    def answered_at(self) -> float | None:
        return getattr(self.by, "answered_at", None)

    @property
    def client(self) -> str:
        return getattr(self.by, "client", "")


def ask(prompter, text: str, event: Callable[..., None], check_stop: Callable[[], None],
        wait: Callable[[], None]) -> None:
    """Ask ``prompter`` and wait for its answer (``check_stop`` and ``wait`` between looks);
    the question and the confirmation are logged through ``event``; a refusal aborts."""
    event("prompt", text)
    prompter.ask(text)
    while (ans := prompter.answer()) is None:
        check_stop()
        wait()
    if not ans:
        who = confirmation(prompter)
        raise RunAbortError(f"the operator declined the prompt ({who['by']}"
                            f"{' ' + who['client'] if who.get('client') else ''}): {text}",
                            code="declined")
    event("prompt_confirmed", text, **confirmation(prompter))


def confirmation(prompter) -> dict:
    """What the log keeps of an answer: by whom (``person``, ``--yes``, ``remote``, with the
    client's address for a remote one) and when, wall-clock UTC."""
    import time
    from datetime import UTC, datetime

    at = getattr(prompter, "answered_at", None) or time.time()
    out = {"by": getattr(prompter, "kind", "person"),
           "wall_utc": datetime.fromtimestamp(at, UTC).strftime("%Y-%m-%dT%H:%M:%S.%fZ")}
    client = getattr(prompter, "client", "")
    if client:
        out["client"] = client
    return out
