"""A target against time within a segment: the sine programs' amplitude envelopes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Envelope:
    """Target amplitude against time within a segment (seconds from the segment's start).

    ``shape``: ``"hold"`` (level a), ``"ramp"`` (a to b), ``"triangle"`` (a -> b -> a at
    ``frequency_hz``, ``cycles`` times).
    """

    shape: str
    a: float
    b: float = 0.0
    duration_s: float = 0.0
    frequency_hz: float = 0.0

    def __call__(self, t: np.ndarray | float) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        if self.shape == "hold":
            return np.full_like(t, self.a)
        if self.shape == "ramp":
            x = np.clip(t / self.duration_s, 0.0, 1.0) if self.duration_s > 0 else np.ones_like(t)
            return self.a + (self.b - self.a) * x
        ph = np.mod(t * self.frequency_hz, 1.0)
        return self.a + (self.b - self.a) * (1.0 - np.abs(2.0 * ph - 1.0))

    def at(self, t: float) -> float:
        """The target at one time: the arithmetic of ``__call__`` in Python floats (the same
        value to the bit; the engine asks twice a block, and numpy's call costs 2 us)."""
        if self.shape == "hold":
            return float(self.a)
        if self.shape == "ramp":
            x = min(max(t / self.duration_s, 0.0), 1.0) if self.duration_s > 0 else 1.0
            return self.a + (self.b - self.a) * x
        ph = (t * self.frequency_hz) % 1.0  # Python's float modulo is numpy's
        return self.a + (self.b - self.a) * (1.0 - abs(2.0 * ph - 1.0))

    @property
    def end(self) -> float:
        """The target the segment ends at (a triangle's whole cycles end where they began)."""
        return self.b if self.shape == "ramp" else self.a

    @property
    def peak(self) -> float:
        return max(self.a, self.b) if self.shape != "hold" else self.a

    @property
    def rising(self) -> bool | None:
        """Whether the target rises at a time: None for a hold."""
        return None if self.shape == "hold" else self.b > self.a
