"""The samples of one recorded segment of a log, read from the log's
:class:`~analysis.sample_store.SampleStore` by columns when a step type asks for them."""

from __future__ import annotations

from dataclasses import dataclass

from analysis.sample_store import SampleStore


@dataclass(frozen=True)
class SegmentSource:
    """Columns ``first .. first + columns - 1`` of ``store``; ``rows``: the rows of the base
    acceleration, the beam's velocity and its displacement; ``names``: every row's channel."""

    store: SampleStore
    first: int
    columns: int
    rows: tuple[int, int, int]
    names: tuple[str, ...]
    rate: float
    latency: int

    def read(self, c0: int, c1: int, *, drive: bool = False) -> dict:
        """The segment's columns [c0, c1): ``t`` (s from the run's start), ``acceleration``,
        ``velocity``, ``displacement``, ``channels`` (every row by name) and, with ``drive``,
        the drive (V) each column answers (0 where none was logged)."""
        c0, c1 = max(c0, 0), min(c1, self.columns)
        index, data = self.store.read(self.first + c0, self.first + c1)
        acc, vel, disp = self.rows
        out = {"t": index / self.rate, "acceleration": data[acc], "velocity": data[vel],
               "displacement": data[disp],
               "channels": {name: data[i] for i, name in enumerate(self.names)}}
        if drive:
            out["drive"] = self.store.drive_at(index - self.latency)
        return out

    def index_span(self) -> tuple[int, int]:
        """The first and the last column's sample index, read from those two columns."""
        if self.columns == 0:
            return (0, 0)
        i0, _ = self.store.read(self.first, self.first + 1)
        i1, _ = self.store.read(self.first + self.columns - 1, self.first + self.columns)
        return int(i0[0]), int(i1[0])

