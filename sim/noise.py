"""The sensors' noise draws: standard normals generated in large chunks, so that the draws for
sample k do not depend on how the run is cut into blocks."""

from __future__ import annotations

import numpy as np

#: Samples drawn at a time (per row).
CHUNK = 1 << 16


class ChunkedNormals:
    """Standard normal draws for ``rows`` noise sources, ``n`` samples at a time."""

    def __init__(self, rng: np.random.Generator, rows: int) -> None:
        self._rng = rng
        self._buf = np.empty((rows, 0))
        self._pos = 0

    def next(self, n: int) -> np.ndarray:
        if self._pos + n > self._buf.shape[1]:
            rest = self._buf[:, self._pos:]
            fresh = np.empty((self._buf.shape[0], rest.shape[1] + max(CHUNK, n)))
            fresh[:, :rest.shape[1]] = rest
            for row in fresh[:, rest.shape[1]:]:  # each row is contiguous
                self._rng.standard_normal(out=row)
            self._buf = fresh
            self._pos = 0
        out = self._buf[:, self._pos:self._pos + n]
        self._pos += n
        return out
