"""A protocol's prompt on the live view: published on ``/prompt`` while it waits, and answered by
the live view's ``confirm`` or ``decline`` service (with the run's token).

:class:`RemotePrompter` is a :class:`rig.run.prompts.Prompter` whose answers come from the live
view's thread; ``rig run --live`` asks it beside the terminal
(:class:`rig.run.prompts.FirstAnswer`), so whichever answers first answers, and the log says
which: ``by: remote`` with the client's address, or ``by: person`` at the terminal.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from analysis.log_meta import utc

TOPIC_PROMPT = "/prompt"
PROMPT_SCHEMA = {
    "type": "object",
    "properties": {
        "waiting": {"type": "boolean", "description": "a prompt waits for an answer"},
        "text": {"type": "string"},
        "asked_utc": {"type": "string"},
        "answer": {"type": "string", "description": "how the last prompt was answered"},
    },
}


class RemotePrompter:
    """Answers from the live view. ``publish(dict)`` puts the prompt's state on ``/prompt``."""

    kind = "remote"

    def __init__(self, publish: Callable[[dict], None]) -> None:
        self._publish = publish
        self._lock = threading.Lock()
        self._text: str | None = None  # the prompt waiting (None: none)
        self._result: bool | None = None
        self.client = ""
        self.answered_at: float | None = None

    def ask(self, text: str) -> None:
        with self._lock:
            self._text, self._result, self.client, self.answered_at = text, None, "", None
        self._publish({"waiting": True, "text": text, "asked_utc": utc(time.time_ns()),
                       "answer": ""})

    def answer(self) -> bool | None:
        return self._result

    def reply(self, client: str, confirm: bool) -> tuple[bool, str]:
        """A client's answer (from the live view's thread): ``(accepted, answer)``."""
        with self._lock:
            if self._text is None or self._result is not None:
                return False, "no prompt waits for an answer"
            self.client, self.answered_at = client, time.time()
            self._result = confirm
            text = self._text
            self._text = None
        word = "confirmed" if confirm else "declined"
        self._publish({"waiting": False, "text": text, "asked_utc": "",
                       "answer": f"{word} from the live view ({client})"})
        return True, f"{word}: {text}"

    def withdraw(self, answer: bool, by: str) -> None:
        """Answered elsewhere (the terminal, ``--yes``): nothing waits here any more."""
        with self._lock:
            text, self._text = self._text, None
        if text is not None:
            word = "confirmed" if answer else "declined"
            self._publish({"waiting": False, "text": text, "asked_utc": "",
                           "answer": f"{word} ({by})"})
