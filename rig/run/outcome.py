"""How a run ends: the exception that stops it, and the result the engine returns."""

from __future__ import annotations

from dataclasses import dataclass, field


class RunAbortError(Exception):
    """Stop the run: ramp down, record why."""

    def __init__(self, reason: str, outcome: str = "aborted", code: str = ""):
        super().__init__(reason)
        self.reason = reason
        self.outcome = outcome
        self.code = code


@dataclass
class RunResult:
    outcome: str  # completed | aborted | interrupted | error
    reason: str
    samples: int
    duration_s: float
    steps_completed: int
    events: list[dict] = field(default_factory=list)
    failures: list[str] = field(default_factory=list)


__all__ = ["RunAbortError", "RunResult"]


def with_failures(fatal, outcome: str, reason: str) -> tuple[str, str]:
    """An essential subscriber's failure (``fatal``, or None) is part of how the run ended:
    said in the reason, and a run that would have completed ended as an error."""
    if fatal is None or str(fatal) in reason:
        return outcome, reason
    return ("error" if outcome == "completed" else outcome), f"{reason}; then {fatal}"
