"""The drive samples a backend has been given and not yet output, as a DAC's buffer holds them:
blocks queued whole, taken in any length, never regenerated."""

from __future__ import annotations

from collections import deque

import numpy as np


class DriveQueue:
    """A first-in first-out queue of drive samples (volts)."""

    def __init__(self) -> None:
        self._blocks: deque[np.ndarray] = deque()
        self._head_offset = 0  # samples already taken from the first block
        self.size = 0  # samples queued

    def append(self, block: np.ndarray) -> None:
        self._blocks.append(block)
        self.size += block.size

    def clear(self) -> None:
        self._blocks.clear()
        self._head_offset = 0
        self.size = 0

    def take(self, n: int) -> np.ndarray:
        """The next ``n`` samples (the caller checks that ``n <= size``); a view where they lie
        in one block."""
        parts, need = [], n
        while need:
            head = self._blocks[0]
            off = self._head_offset
            take = min(head.size - off, need)
            parts.append(head[off : off + take])
            need -= take
            if off + take == head.size:
                self._blocks.popleft()
                self._head_offset = 0
            else:
                self._head_offset = off + take
        self.size -= n
        return parts[0] if len(parts) == 1 else np.concatenate(parts)
