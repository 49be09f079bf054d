"""Several control channels (``control: {channels: [...], strategy: ...}`` in a protocol): the
signal the sine controller holds on its target is made of several accelerometers' amplitudes
at the drive frequency, as a shaker carrying a fixture is controlled. Pure, no I/O.

Each channel is measured as the controller measures its own (the tracking DFT against the
drive's phase over the controller's window, whole cycles at the newest frequency), then:

- ``average``: the mean of the amplitudes;
- ``maximum``: the largest (the channel that reads most is held on the target, the others
  below it);
- ``minimum``: the smallest.

The amplitudes are combined, not the signals: two accelerometers out of phase (a fixture that
rocks) do not cancel. The controller's phase reference stays the base accelerometer's.
"""

from __future__ import annotations

import numpy as np

STRATEGIES = ("average", "maximum", "minimum")


class ControlChannels:
    def __init__(self, names: tuple[str, ...], rows: tuple[int, ...], strategy: str) -> None:
        if strategy not in STRATEGIES or not names or len(names) != len(rows):
            raise ValueError(f"control channels: names, rows and one of {STRATEGIES}")
        self.names, self.rows, self.strategy = names, rows, strategy
        self._trackers: list = []
        self._key = None
        self.amplitudes: tuple[float, ...] = ()  # the last block's, m/s^2
        self.chosen = ""  # the channel that controlled (maximum, minimum), or "average"

    def measure(self, ctl, data: np.ndarray, first_index: int) -> tuple[float, bool]:
        """(the combined amplitude m/s^2, whether every channel's window is whole) of this
        input block (``data``: all the block's channels, rows as the backend gives them)."""
        key = (id(ctl.sweep_law), ctl.frequency_hz if ctl.sweep_law is None else 0.0)
        if key != self._key:  # a new frequency or sweep: the windows start afresh
            self._trackers = [ctl.new_tracker() for _ in self.rows]
            self._key = key
        amps = tuple(abs(ctl.track(t, data[r], first_index))
                     for t, r in zip(self._trackers, self.rows, strict=True))
        ready = all(t.ready(t.window) for t in self._trackers)
        self.amplitudes = amps
        if self.strategy == "average":
            self.chosen = "average"
            return float(np.mean(amps)), ready
        k = int(np.argmax(amps) if self.strategy == "maximum" else np.argmin(amps))
        self.chosen = self.names[k]
        return float(amps[k]), ready
