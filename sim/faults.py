"""Faults the simulated rig can inject, and their spec-string syntax.

A fault is ``kind@time[+duration][=value]``; several are joined with ``;``, e.g.
``sim:faults=accel_open@12s;vibrometer_loss@30s+2s;device_error@40s=-200279``.

| kind              | what happens                                         | value            |
|-------------------|------------------------------------------------------|------------------|
| accel_open        | accelerometer cable open: reads 0, flagged FAULT     | -                |
| vibrometer_loss   | vibrometer signal lost: velocity noise, counter holds | -                |
| amplifier_clip    | amplifier output saturates at +-value volts          | volts (0.2)      |
| lost_samples      | the acquisition drops value samples (index jumps)    | samples (100)    |
| device_error      | the device reports an error on the next read (below) | code (-200279)   |
| drive_underflow   | the host stalls: the output runs dry                 | -                |
| process_kill      | the process running the rig dies (SIGKILL)           | -                |
| detune            | the specimen's linear stiffness jumps by a factor    | factor (1.3)     |

Without a duration a fault lasts to the end of the run.

A device error takes the exception its DAQmx code maps to (``drivers.daq_errors``). An input
error (an overwritten buffer, an input FIFO overflow, a read timeout: -200279, -200010,
-200361, -200714, -200284) stops the inputs only, as on an NI device whose output task runs on
its own clock: the output goes on playing what was queued and takes more through
``play_out``. Any other code stops the whole device, its output at 0 V at once.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from drivers.base import BackendSpecError
from sim.sensors import FAULT_ACCEL_OPEN, FAULT_VIBROMETER_LOSS

KINDS = {
    "accel_open": None,
    "vibrometer_loss": None,
    "amplifier_clip": 0.2,
    "lost_samples": 100.0,
    "device_error": -200279.0,
    "drive_underflow": None,
    "process_kill": None,
    "detune": 1.3,
}

#: The latest a fault can happen, s (a week of rig time).
MAX_TIME_S = 7 * 24 * 3600.0
#: The values each fault takes: (least, greatest, what it is).
VALUE_RANGES = {
    "amplifier_clip": (1e-6, 10.0, "the amplifier's output limit in volts"),
    "lost_samples": (1, 10_000_000, "the number of samples lost"),
    "device_error": (-(2**31), -1, "a (negative) DAQmx error code"),
    "detune": (0.01, 100.0, "the factor on the specimen's linear stiffness"),
}

_FAULT = re.compile(
    r"^(?P<kind>[a-z_]+)@(?P<at>[0-9]*\.?[0-9]+(?:e[-+]?[0-9]+)?)s?"
    r"(?:\+(?P<dur>[0-9]*\.?[0-9]+(?:e[-+]?[0-9]+)?)s?)?"
    r"(?:=(?P<val>[-+]?[0-9]*\.?[0-9]+(?:e[-+]?[0-9]+)?)[a-zA-Z]*)?$"
)


@dataclass(frozen=True)
class Fault:
    """One injected fault, active from ``at_s`` for ``duration_s`` seconds (None: to the end)."""

    kind: str
    at_s: float
    duration_s: float | None = None
    value: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise BackendSpecError(
                f"unknown fault {self.kind!r}; known faults: {', '.join(sorted(KINDS))}"
            )
        if not 0 <= self.at_s <= MAX_TIME_S or (
                self.duration_s is not None and not 0 < self.duration_s <= MAX_TIME_S):
            raise BackendSpecError(f"fault {self.kind}: time must be from 0 to {MAX_TIME_S:g} s,"
                                   f" a duration above 0 and at most {MAX_TIME_S:g} s")
        if self.value is not None:
            lo, hi, what = VALUE_RANGES.get(self.kind, (None, None, "no value"))
            if lo is None:
                raise BackendSpecError(f"fault {self.kind} takes no value")
            if not (math.isfinite(self.value) and lo <= self.value <= hi):
                raise BackendSpecError(f"fault {self.kind}={self.value!r}: {what} from {lo:g} "
                                       f"to {hi:g}")
            if self.kind in ("lost_samples", "device_error") and self.value != int(self.value):
                raise BackendSpecError(f"fault {self.kind}={self.value!r}: a whole number")

    @property
    def effective_value(self) -> float | None:
        return self.value if self.value is not None else KINDS[self.kind]

    def active(self, t_s: float) -> bool:
        if t_s < self.at_s:
            return False
        return self.duration_s is None or t_s < self.at_s + self.duration_s

    def overlaps(self, t0_s: float, t1_s: float) -> bool:
        """Active at some time in [t0_s, t1_s)."""
        end = math.inf if self.duration_s is None else self.at_s + self.duration_s
        return self.at_s < t1_s and end > t0_s


#: Faults that happen once, at their time, rather than lasting.
ONCE = ("device_error", "drive_underflow", "lost_samples", "process_kill")


def sensor_fault_mask(faults: tuple[Fault, ...], t0_s: float, t1_s: float) -> int:
    """The sensor kernel's fault bits (``sim.sensors.FAULT_*``) active in [t0_s, t1_s)."""
    mask = 0
    for f in faults:
        if f.overlaps(t0_s, t1_s):
            if f.kind == "accel_open":
                mask |= FAULT_ACCEL_OPEN
            elif f.kind == "vibrometer_loss":
                mask |= FAULT_VIBROMETER_LOSS
    return mask


def amplifier_limit(faults: tuple[Fault, ...], t_s: float, normal_v: float) -> float:
    """The amplifier's output limit at ``t_s``: ``normal_v`` unless a clipping fault is on."""
    clip = normal_v
    for f in faults:
        if f.kind == "amplifier_clip" and f.active(t_s):
            clip = min(clip, float(f.effective_value))
    return clip


def stiffness_factor(faults: tuple[Fault, ...], t_s: float) -> float:
    """The factor on the specimen's linear stiffness at ``t_s`` (a ``detune`` fault's)."""
    factor = 1.0
    for f in faults:
        if f.kind == "detune" and f.active(t_s):
            factor *= float(f.effective_value)
    return factor


def parse_faults(text: str) -> tuple[Fault, ...]:
    """Parse ``kind@time[+duration][=value];...``."""
    faults = []
    for part in text.split(";"):
        part = part.strip()
        if not part:
            continue
        m = _FAULT.match(part)
        if not m:
            raise BackendSpecError(
                f"fault {part!r}: expected kind@time[+duration][=value], e.g. accel_open@12s"
            )
        faults.append(
            Fault(
                kind=m["kind"],
                at_s=float(m["at"]),
                duration_s=float(m["dur"]) if m["dur"] else None,
                value=float(m["val"]) if m["val"] else None,
            )
        )
    return tuple(faults)
