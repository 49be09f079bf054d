"""The paced simulated rig's clock: the virtual clock held to ``pace`` times wall-clock time,
as hardware would hold it, for rehearsals.

The host's lateness is judged on the real rig's time scale. At pace 50 a 10 ms stall of the
host (a scheduler hiccup on a busy machine) is 0.5 s of rig time, more than the drive queue
holds, yet the real rig (pace 1) would cover it with the same queue. So a stall that the
queue covers in wall-clock seconds makes the simulated clock slip: it stands still for the
stall (``slip_s`` adds it up). A longer stall underflows the output, as on hardware, and a
reader that falls further behind than the input buffer overflows it.
"""

from __future__ import annotations

from collections.abc import Callable

from drivers.base import BackendError, DriveUnderflowError, InputOverflowError, ReadTimeoutError

CODE_DRIVE_UNDERFLOW = -200290
CODE_INPUT_OVERWRITTEN = -200279


class PacedClock:
    def __init__(self, rate_hz: float, pace: float, buffer_s: float,
                 clock: Callable[[], float], sleep: Callable[[float], None]) -> None:
        self.rate = rate_hz
        self.pace = pace
        self.buffer_s = buffer_s
        self._clock = clock
        self._sleep = sleep
        self._t0 = 0.0
        self._deepest = 0  # the deepest drive queue seen, samples
        self.slip_s = 0.0

    def start(self) -> None:
        self._t0 = self._clock()

    def check(self, upto_index: int, output_index: int, queued: int, delivered: int,
              timeout: float) -> BackendError | None:
        """Wait until the simulated hardware has acquired ``upto_index`` samples; the error a
        device would give instead, if any. ``output_index`` samples of drive were output,
        ``queued`` more are waiting, ``delivered`` inputs were read."""
        rate = self.rate * self.pace
        hw_index = (self._clock() - self._t0) * rate
        ahead = output_index + queued
        self._deepest = max(self._deepest, queued)
        if hw_index > ahead:
            late_s = (hw_index - ahead) / rate  # wall-clock seconds past the queue's end
            if late_s > self._deepest / self.rate:
                return DriveUnderflowError(
                    "output stopped to prevent regeneration: drive was not written in time",
                    code=CODE_DRIVE_UNDERFLOW, sample_index=int(hw_index))
            self._t0 += late_s
            self.slip_s += late_s
            hw_index = ahead
        behind = hw_index - delivered
        if behind > self.buffer_s * self.rate:
            return InputOverflowError(
                f"input buffer overwritten: the reader is {behind / self.rate:.1f} s behind",
                code=CODE_INPUT_OVERWRITTEN, sample_index=delivered)
        wait = (upto_index - hw_index) / rate
        if wait > timeout:
            raise ReadTimeoutError(f"read of {upto_index} samples would exceed the timeout")
        if wait > 0:
            self._sleep(wait)
        return None
