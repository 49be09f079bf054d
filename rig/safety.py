"""Safety: pure checks of every block against the limits, the tolerance bands and the sensors'
flags. It returns a decision; the runner acts on it (an abort ramps the drive down).

- absolute limits on the base acceleration, the drive and the response velocity, from the raw
  samples of the block (peaks, not amplitudes: harmonics and noise count here);
- sensor overrange and sensor faults from the backend's per-channel flags;
- alarm and abort bands (+- dB) around the target, held for a time before they trip, checked
  once the tracker's window is full and the target is measurable;
- an open loop: drive going out and no acceleration coming back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drivers.base import STANDARD_GRAVITY, Block
from rig.control import ControlState

OK, ALARM, ABORT = "ok", "alarm", "abort"
CHANNEL_LABELS = {"acceleration": "accelerometer", "velocity": "vibrometer velocity",
                  "displacement": "vibrometer displacement"}


@dataclass(frozen=True)
class SafetyLimits:
    base_acceleration: float  # m/s^2 peak
    drive: float  # V peak
    response_velocity: float  # m/s peak
    alarm_band_db: float = 1.0
    abort_band_db: float = 3.0
    hold_s: float = 0.5
    min_target: float = 0.05  # m/s^2: below it the bands are not checked


@dataclass(frozen=True)
class Decision:
    level: str  # ok | alarm | abort
    reason: str = ""
    code: str = ""  # machine-readable cause: overrange, fault, limit_*, tolerance, open_loop


class SafetyMonitor:
    """Stateful only in how long a band has been exceeded; everything else is per block."""

    def __init__(self, limits: SafetyLimits, channels: tuple[str, ...], sample_rate_hz: float):
        self.limits = limits
        self.channels = channels
        self.rate = sample_rate_hz
        self._beyond_abort = 0.0
        self._beyond_alarm = False
        self._open = 0.0

    def reset_bands(self) -> None:
        self._beyond_abort = 0.0
        self._beyond_alarm = False
        self._open = 0.0

    def check_block(self, block: Block, drive: np.ndarray | None = None) -> Decision:
        """Limits and flags on the raw samples of one block."""
        lim = self.limits
        for i, name in enumerate(self.channels):
            label = CHANNEL_LABELS.get(name, name)
            if block.fault(i):
                return Decision(ABORT, f"sensor fault: {label} (open cable or lost signal)",
                                "fault")
            if block.overrange(i):
                return Decision(ABORT, f"sensor overrange: {label}", "overrange")
        acc = self.channels.index("acceleration")
        vel = self.channels.index("velocity")
        a_peak = float(np.max(np.abs(block.data[acc])))
        if a_peak > lim.base_acceleration:
            return Decision(ABORT, f"base acceleration {a_peak / STANDARD_GRAVITY:.3g} g beyond "
                            f"the limit of {lim.base_acceleration / STANDARD_GRAVITY:.3g} g",
                            "limit_acceleration")
        v_peak = float(np.max(np.abs(block.data[vel])))
        if v_peak > lim.response_velocity:
            return Decision(ABORT, f"response velocity {v_peak * 1e3:.0f} mm/s beyond the limit"
                            f" of {lim.response_velocity * 1e3:.0f} mm/s", "limit_velocity")
        if drive is not None and drive.size:
            d_peak = float(np.max(np.abs(drive)))
            if d_peak > lim.drive * (1 + 1e-9):
                return Decision(ABORT, f"drive {d_peak:.3g} V beyond the limit of "
                                f"{lim.drive:.3g} V", "limit_drive")
        return Decision(OK)

    def check_control(self, state: ControlState, block_s: float, nominal_gain: float) -> Decision:
        """Tolerance bands and open loop, once per controller update."""
        lim = self.limits
        if not state.ready:
            return Decision(OK)
        # open loop: a drive that should give a measurable acceleration gives none
        expected = state.drive * nominal_gain
        if state.drive > 0.02 and expected > 20 * 0.005 and state.measured < 0.1 * expected:
            self._open += block_s
            if self._open >= lim.hold_s:
                return Decision(ABORT, f"loop open: {state.drive:.3g} V of drive and "
                                f"{state.measured / STANDARD_GRAVITY:.2g} g measured for "
                                f"{self._open:.2f} s", "open_loop")
        else:
            self._open = 0.0
        if state.target < lim.min_target or math.isnan(state.error_db):
            self._beyond_abort = 0.0
            return Decision(OK)
        err = state.error_db
        if abs(err) > lim.abort_band_db:
            self._beyond_abort += block_s
            if self._beyond_abort >= lim.hold_s:
                return Decision(ABORT, f"out of tolerance: {err:+.1f} dB from the target for "
                                f"{self._beyond_abort:.2f} s (abort band +-"
                                f"{lim.abort_band_db:g} dB)", "tolerance")
        else:
            self._beyond_abort = 0.0
        if abs(err) > lim.alarm_band_db:
            if not self._beyond_alarm:
                self._beyond_alarm = True
                return Decision(ALARM, f"alarm: {err:+.1f} dB from the target (band +-"
                                f"{lim.alarm_band_db:g} dB)", "alarm")
        else:
            self._beyond_alarm = False
        return Decision(OK)
