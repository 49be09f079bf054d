"""Safety: pure checks of every block against the limits, the tolerance bands and the sensors'
flags. It returns a decision; the runner acts on it (an abort ramps the drive down).

- absolute limits on the base acceleration and the response velocity, from the raw samples of
  each input block (peaks, not amplitudes: harmonics and noise count here), and on the drive,
  from every block before it is written, whatever program made it (the sine controller's own
  clamp is a second line, not the limit);
- the rig file's limit on any channel that has one (a force gauge's, say), on its samples;
- sensor overrange and sensor faults from the backend's per-channel flags;
- alarm and abort bands (+- dB) around the target, held for a time before they trip, checked
  once the tracker's window is full and the target is measurable;
- an open loop: drive going out and no acceleration coming back;
- the drive at its limit (the loop cannot reach the target) and a distorted control signal
  (its harmonics and noise against its fundamental): an alarm at once, an abort once held.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from drivers.base import STANDARD_GRAVITY, Block, ChannelInfo, Role
from rig.control.sine import ControlState

OK, ALARM, ABORT = "ok", "alarm", "abort"
#: How a channel is named in a reason, by what it measures.
ROLE_LABELS = {Role.BASE_ACCELERATION: "accelerometer", Role.BEAM_VELOCITY: "vibrometer velocity",
               Role.BEAM_DISPLACEMENT: "vibrometer displacement"}

#: Open-loop detection: a drive above OPEN_LOOP_MIN_DRIVE_V whose nominal response would be
#: well measurable (OPEN_LOOP_MIN_EXPECTED, m/s^2: 20x the controller's noise floor) but
#: which brings back less than OPEN_LOOP_RATIO of it, for the hold time, means the loop is open
#: (accelerometer off the table, cable out, amplifier off).
OPEN_LOOP_MIN_DRIVE_V = 0.02
OPEN_LOOP_MIN_EXPECTED = 0.1
OPEN_LOOP_RATIO = 0.1


@dataclass(frozen=True)
class SafetyLimits:
    base_acceleration: float  # m/s^2 peak
    drive: float  # V peak
    response_velocity: float  # m/s peak
    alarm_band_db: float = 1.0
    abort_band_db: float = 3.0
    hold_s: float = 0.5
    min_target: float = 0.05  # m/s^2: below it the bands are not checked
    #: (channel name, peak limit in its SI unit): the rig file's limits on its channels
    channel_limits: tuple[tuple[str, float], ...] = ()
    #: the drive at its limit this long is an abort ("drive limit reached")
    drive_hold_s: float = 1.0
    #: the control signal's distortion (rig.control.distortion) beyond this, for hold_s, is an
    #: abort; beyond it at all, an alarm
    distortion: float = 0.2


@dataclass(frozen=True)
class Decision:
    level: str  # ok | alarm | abort
    reason: str = ""
    code: str = ""  # machine-readable cause: overrange, fault, limit_*, tolerance, open_loop


class SafetyMonitor:
    """Stateful only in how long a band has been exceeded; everything else is per block."""

    def __init__(self, limits: SafetyLimits, channels: tuple[ChannelInfo, ...],
                 sample_rate_hz: float):
        self.limits = limits
        self.labels = tuple(ROLE_LABELS.get(c.role, c.name) for c in channels)
        roles = [c.role for c in channels]
        self._acc = roles.index(Role.BASE_ACCELERATION)
        self._vel = roles.index(Role.BEAM_VELOCITY)
        self.rate = sample_rate_hz
        names = [c.name for c in channels]
        self._limited = [(names.index(name), limit, channels[names.index(name)])
                         for name, limit in limits.channel_limits if name in names]
        self._limited_rows = np.array([r for r, _, _ in self._limited], np.int64)
        self._beyond_abort = 0.0
        self._beyond_alarm = False
        self._open = 0.0
        self._at_limit = 0.0
        self._distorted = 0.0
        # the compiled check is loaded (or compiled) now, not on the run's first block
        _peaks(np.zeros((len(channels), 1)), np.zeros(len(channels), np.uint8), self._acc,
               self._vel)

    def reset_bands(self) -> None:
        self._beyond_abort = 0.0
        self._beyond_alarm = False
        self._open = 0.0
        self._at_limit = 0.0
        self._distorted = 0.0

    def check_block(self, block: Block) -> Decision:
        """Limits and flags on the raw samples of one block."""
        lim = self.limits
        # one NaN would pass every peak comparison below: a non-finite sample is a fault
        clean, a_peak, v_peak = _peaks(np.ascontiguousarray(block.data, np.float64),
                                        np.asarray(block.flags, np.uint8), self._acc, self._vel)
        if not clean:  # then say which
            finite = np.all(np.isfinite(block.data), axis=1)
            for i, label in enumerate(self.labels):
                if not finite[i]:
                    return Decision(ABORT, f"sensor fault: {label} delivered a non-finite "
                                    "sample (NaN or inf)", "fault")
                if block.fault(i):
                    return Decision(ABORT, f"sensor fault: {label} (open cable or lost "
                                    "signal)", "fault")
                if block.overrange(i):
                    return Decision(ABORT, f"sensor overrange: {label}", "overrange")
        if a_peak > lim.base_acceleration:
            return Decision(ABORT, f"base acceleration {a_peak / STANDARD_GRAVITY:.3g} g beyond "
                            f"the limit of {lim.base_acceleration / STANDARD_GRAVITY:.3g} g",
                            "limit_acceleration")
        if v_peak > lim.response_velocity:
            return Decision(ABORT, f"response velocity {v_peak * 1e3:.0f} mm/s beyond the limit"
                            f" of {lim.response_velocity * 1e3:.0f} mm/s", "limit_velocity")
        if self._limited:
            peaks = np.max(np.abs(block.data[self._limited_rows]), axis=1)
            for peak, (_, limit, ch) in zip(peaks, self._limited, strict=True):
                if peak > limit:
                    return Decision(ABORT, f"{ch.name} {_shown(peak, ch.unit)} beyond its "
                                    f"limit of {_shown(limit, ch.unit)}", "limit_channel")
        return Decision(OK)

    def check_drive(self, drive: np.ndarray, player=None) -> Decision:
        """The drive limit on a block about to be written, whatever made it (``player``, to
        name it). A non-finite sample is beyond every limit."""
        limit = self.limits.drive * (1 + 1e-9)
        peak = float(np.max(np.abs(drive))) if drive.size else 0.0
        if peak <= limit:  # False for NaN
            return Decision(OK)
        what = f"the {player.program.kind} program" if player is not None else "the engine"
        shown = f"{peak:.3g} V" if math.isfinite(peak) else "a non-finite sample"
        return Decision(ABORT, f"drive limit: {shown} made by {what} beyond the limit of "
                        f"{self.limits.drive:.3g} V; the block was not written", "limit_drive")

    def clip_drive(self, drive: np.ndarray) -> np.ndarray:
        """A ramp-down's block within the drive limit (it must not abort): clipped, and a
        non-finite sample made 0 V."""
        limit = self.limits.drive
        peak = float(np.max(np.abs(drive))) if drive.size else 0.0
        if peak <= limit:
            return drive
        return np.clip(np.nan_to_num(drive, nan=0.0, posinf=limit, neginf=-limit),
                       -limit, limit)

    def check_control(self, state: ControlState, block_s: float, nominal_gain: float,
                      bands_db: tuple[float, float] | None = None) -> Decision:
        """Open loop, the drive at its limit, distortion and the tolerance bands, once per
        controller update; ``bands_db``: (alarm, abort) bands (dB) in place of the protocol's
        (a sine profile's piece). An abort while the drive is at its limit names the drive
        limit first: the loop could not reach its target, and that is the cause of what
        tripped."""
        held = self._held(state, block_s) if state.ready else Decision(OK)
        bands = self._bands(state, block_s, nominal_gain, bands_db)
        d = next((x for x in (bands, held) if x.level == ABORT and x.code == "open_loop"),
                 None) or next((x for x in (held, bands) if x.level == ABORT), None)
        if d is None:
            return held if held.level == ALARM else bands
        if d.code in ("tolerance", "distortion") and self._at_limit > 0:
            return Decision(ABORT, f"drive limit reached: the drive at its limit of "
                            f"{self.limits.drive:.3g} V for {self._at_limit:.2f} s; "
                            f"{d.reason}", "drive_limit")
        return d

    def _bands(self, state: ControlState, block_s: float, nominal_gain: float,
               bands_db: tuple[float, float] | None = None) -> Decision:
        lim = self.limits
        alarm_db, abort_db = bands_db or (lim.alarm_band_db, lim.abort_band_db)
        if not state.ready:
            return Decision(OK)
        # open loop: a drive that should give a measurable acceleration gives none
        expected = state.drive * nominal_gain
        if state.drive > OPEN_LOOP_MIN_DRIVE_V and expected > OPEN_LOOP_MIN_EXPECTED and \
                state.measured < OPEN_LOOP_RATIO * expected:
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
        if abs(err) > abort_db:
            self._beyond_abort += block_s
            if self._beyond_abort >= lim.hold_s:
                return Decision(ABORT, f"out of tolerance: {err:+.1f} dB from the target for "
                                f"{self._beyond_abort:.2f} s (abort band +-"
                                f"{abort_db:g} dB)", "tolerance")
        else:
            self._beyond_abort = 0.0
        if abs(err) > alarm_db:
            if not self._beyond_alarm:
                self._beyond_alarm = True
                return Decision(ALARM, f"alarm: {err:+.1f} dB from the target (band +-"
                                f"{alarm_db:g} dB)", "alarm")
        else:
            self._beyond_alarm = False
        return Decision(OK)

    def _held(self, state: ControlState, block_s: float) -> Decision:
        """The drive at its limit, and a distorted control signal: an alarm on the first
        block, an abort once held (the data taken meanwhile are not valid)."""
        lim = self.limits
        if state.saturated:
            first = self._at_limit == 0.0
            self._at_limit += block_s
            if self._at_limit >= lim.drive_hold_s:
                return Decision(ABORT, f"drive limit reached: the drive at its limit of "
                                f"{lim.drive:.3g} V for {self._at_limit:.2f} s with "
                                f"{state.measured / STANDARD_GRAVITY:.3g} g measured against "
                                f"{state.target / STANDARD_GRAVITY:.3g} g (hold "
                                f"{lim.drive_hold_s:g} s)", "drive_limit")
            if first:
                return Decision(ALARM, f"alarm: the drive at its limit of {lim.drive:.3g} V",
                                "drive_limit")
        else:
            self._at_limit = 0.0
        # judged on a measurable fundamental (an open loop's noise is the open loop's case)
        if state.distortion > lim.distortion and state.measured >= lim.min_target:
            first = self._distorted == 0.0
            self._distorted += block_s
            if self._distorted >= lim.hold_s:
                return Decision(ABORT, f"distortion: the base acceleration's harmonics and "
                                f"noise at {state.distortion:.0%} of its fundamental for "
                                f"{self._distorted:.2f} s (limit {lim.distortion:.0%})",
                                "distortion")
            if first:
                return Decision(ALARM, f"alarm: the base acceleration distorted, harmonics "
                                f"and noise at {state.distortion:.0%} of its fundamental "
                                f"(limit {lim.distortion:.0%})", "distortion")
        else:
            self._distorted = 0.0
        return Decision(OK)


def _shown(value: float, unit: str) -> str:
    from rig.files.channels import SHOWN

    label, scale = SHOWN.get(unit, (unit, 1.0))
    return f"{value * scale:.3g} {label}"


@numba.njit(cache=True)
def _peaks(data, flags, a_row, v_row):  # pragma: no cover - compiled
    """(no flag set and every sample finite, peak |sample| of row ``a_row``, of ``v_row``):
    one pass instead of numpy's five (the monitor checks every block)."""
    clean = True
    for i in range(flags.shape[0]):
        if flags[i]:
            clean = False
    for r in range(data.shape[0]):
        for k in range(data.shape[1]):
            if not math.isfinite(data[r, k]):
                clean = False
    a_peak = 0.0
    for k in range(data.shape[1]):
        a_peak = max(a_peak, abs(data[a_row, k]))
    v_peak = 0.0
    for k in range(data.shape[1]):
        v_peak = max(v_peak, abs(data[v_row, k]))
    return clean, a_peak, v_peak
