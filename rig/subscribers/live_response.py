"""The live response analysis: a subscriber that measures the beam's response over windows of
eight drive cycles, half overlapping, during the recorded segments, and publishes each as a
:class:`~rig.run.records.ResponseWindow` (which the log keeps as ``/response`` and the console
shows). ``rig analyze`` recomputes everything from the raw samples; this is the live view.

It is not essential: if it fails, the run goes on (the raw data are logged) and the log says
it failed.
"""

from __future__ import annotations

import numpy as np

from analysis.sweep import DEFAULT_WINDOWS, window_response
from drivers.base import Role
from rig.run.records import InputBlock, ResponseWindow, RunStart, SegmentEnd, SegmentStart

_ROLES = (Role.BASE_ACCELERATION, Role.BEAM_VELOCITY, Role.BEAM_DISPLACEMENT)


class LiveResponse:
    name = "live response"
    essential = False

    def __init__(self) -> None:
        self._publish = None
        self._segment: SegmentStart | None = None
        self._latest: Latest | None = None
        self._next = 0

    def attach(self, publish) -> None:
        self._publish = publish

    def __call__(self, record) -> None:
        if isinstance(record, InputBlock):
            if self._segment is not None:
                self._block(record)
        elif isinstance(record, SegmentStart):
            seg = record.segment
            self._segment = record if seg.record and seg.frequency_hz > 0 else None
            self._latest = None
            self._next = record.index
        elif isinstance(record, SegmentEnd):
            self._segment = None
        elif isinstance(record, RunStart):
            self._start(record)

    def _start(self, rs: RunStart) -> None:
        info, run = rs.info, rs.metadata.run
        rows = [info.row(r) for r in _ROLES]
        # the rows as a slice where they are the first ones in order (no copy a block)
        self._rows = slice(0, 3) if rows == [0, 1, 2] else rows
        self._rate = info.sample_rate_hz
        self._latency = info.ai_latency_samples
        self._frame = info.vibrometer_frame
        self._ac = info.channel(Role.BASE_ACCELERATION).ac_coupling_hz
        self._rest = info.rest_displacement_m
        self._participation = run.participation_kg

    def _block(self, rec: InputBlock) -> None:
        block, start = rec.block, self._segment
        seg = start.segment
        f = seg.frequency_hz
        latest = self._latest
        if latest is None:
            latest = self._latest = Latest(len(_ROLES), DEFAULT_WINDOWS.samples(self._rate, f))
        n_win = latest.size
        latest.append(block.data[self._rows])
        end = block.index + block.n
        if not latest.full or end < self._next:
            return
        self._next = end + n_win // 2
        r = window_response(latest.view(), self._rate, f, self._participation,
                            frame=self._frame, ac_coupling_hz=self._ac,
                            first_index=end - n_win, displacement_reference=self._rest)
        env = seg.envelope
        rising = env.rising
        direction = "hold" if rising is None else ("up" if rising else "down")
        if env.shape == "triangle":
            # the window's centre, in the drive's time: inputs lag the drive by the latency
            t = (end - n_win / 2 - self._latency - start.drive_index) / self._rate
            first_half = (t * env.frequency_hz) % 1.0 < 0.5  # a -> b, then back
            direction = "up" if first_half == (env.b > env.a) else "down"
        self._publish(ResponseWindow(
            index=end - n_win // 2, step=start.step, frequency_hz=f,
            excitation=float(r.excitation[-1]),
            base_acceleration=float(r.base_acceleration[-1]),
            velocity_amplitude=float(r.velocity_amplitude[-1]),
            offset=float(r.offset[-1]),
            harmonics=tuple(r.velocity_harmonics[-1].tolist()),
            direction=direction))


class Latest:
    """The latest ``size`` samples of a few rows, appended block by block. The samples are
    moved only when the room behind them is used up (every ``size`` samples or so), not at
    every block as a concatenation would."""

    def __init__(self, rows: int, size: int) -> None:
        self.size = size
        self._buf = np.empty((rows, 2 * size))
        self._end = 0

    def append(self, block: np.ndarray) -> None:
        n = block.shape[1]
        if self._end + n > self._buf.shape[1]:
            keep = min(self._end, self.size)
            old = self._buf[:, self._end - keep:self._end]
            if keep + n > self._buf.shape[1]:  # a block longer than the room: a larger one
                self._buf = np.empty((self._buf.shape[0], keep + n + self.size))
            self._buf[:, :keep] = old  # numpy copies overlapping memory correctly
            self._end = keep
        self._buf[:, self._end:self._end + n] = block
        self._end += n

    @property
    def full(self) -> bool:
        return self._end >= self.size

    def view(self) -> np.ndarray:
        """The latest ``size`` samples (a view: valid until the next ``append``)."""
        return self._buf[:, max(self._end - self.size, 0):self._end]
