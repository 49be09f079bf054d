"""The closed-loop sine controller: pure, no I/O. It takes the acceleration just measured and
returns the next drive block.

Measurement: the tracking estimator of :mod:`analysis.spectral` (a DFT at the drive frequency
over the latest whole cycles), so harmonics and noise do not count.

Control: the plant's drive-to-acceleration gain G (m/s^2 per V) is estimated from the measured
amplitude and the drive amplitude that produced it, the two aligned in time (the tracker's
window shifted back by the AO-to-AI latency). The next drive amplitude is ``target / G``, its
change limited in dB/s, and clamped to the hard drive limit. Because G is measured, the loop
is closed: a specimen that pushes back on the shaker, or a jump of its response, changes G and
the drive follows. The drive is synthesised phase-continuously from the sample counter, its
amplitude moving linearly across each block (:mod:`rig.control.synthesis`).

The loop check runs open loop at a low level on the nominal gain, and :meth:`SineController.
check_verdict` says whether the loop is closed and its gain plausible.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from analysis.chirp import ReferenceTracker, SweepLaw
from analysis.spectral import Tracker
from drivers.base import STANDARD_GRAVITY
from rig.control.synthesis import sine

#: From (near) zero the drive may rise by the whole drive limit in this many seconds.
FROM_ZERO_S = 2.0


@dataclass(frozen=True)
class ControlSettings:
    """Limits and tuning of the sine controller.

    Attributes
    ----------
    drive_limit_v : the drive amplitude never exceeds this, V
    rate_limit_db_s : the largest change of the drive amplitude, dB/s
    tracker_cycles : whole drive cycles in the tracking DFT's window
    gain_smoothing : weight of a new gain measurement, in the log domain (1: take it whole)
    plausible_gain : (least, greatest) measured / prior gain that passes the loop check
    min_measurable : m/s^2; below it the tracker reads noise and the gain is not updated
    min_drive_for_gain : V; below it the drive is too small to divide by for a gain
    """

    drive_limit_v: float
    rate_limit_db_s: float = 20.0
    tracker_cycles: int = 4
    gain_smoothing: float = 0.5
    plausible_gain: tuple[float, float] = (0.25, 4.0)
    min_measurable: float = 0.005
    min_drive_for_gain: float = 1e-4


@dataclass(frozen=True)
class ControlState:
    """What the controller knows after an update (for the log and the safety monitor)."""

    frequency_hz: float
    target: float  # m/s^2, aligned with the measurement window
    measured: float  # m/s^2, drive-frequency amplitude
    drive: float  # V, amplitude at the end of the last block synthesised
    gain: float  # m/s^2 per V, current estimate
    ready: bool  # the tracker has a full window
    saturated: bool
    #: the base acceleration's harmonics and noise against its fundamental (rms ratio) over
    #: the last block (rig.control.distortion); NaN where not measured
    distortion: float = math.nan

    def with_distortion(self, distortion: float) -> ControlState:
        """This state with its distortion measured (0.8 us, where ``dataclasses.replace``
        takes 2 us: it runs every block)."""
        return ControlState(self.frequency_hz, self.target, self.measured, self.drive,
                            self.gain, self.ready, self.saturated, distortion)

    @property
    def error_db(self) -> float:
        if self.target <= 0 or self.measured <= 0:
            return math.nan
        return 20.0 * math.log10(self.measured / self.target)


@dataclass(frozen=True)
class CheckVerdict:
    ok: bool
    gain: float
    ratio: float  # measured gain / nominal gain
    message: str


class SineController:
    """Sine control of the base acceleration amplitude at one frequency at a time.

    Parameters
    ----------
    sample_rate_hz : the actual rate
    settings : limits and tuning
    latency_samples : AO-to-AI delay of the backend
    nominal_gain : |drive-to-acceleration gain| the rig file predicts, m/s^2 per V
    """

    def __init__(self, sample_rate_hz: float, settings: ControlSettings, latency_samples: int,
                 nominal_gain) -> None:
        self.rate = sample_rate_hz
        self.settings = settings
        self.latency = latency_samples
        self._nominal = nominal_gain  # callable frequency -> m/s^2 per V
        self._nominal_last = (math.nan, 0.0)  # (frequency, gain) of the last call
        self.frequency_hz = 0.0
        self.gain = 0.0
        self.amplitude = 0.0  # V at the end of the last synthesised block
        self._tracker: Tracker | None = None
        self._history: deque = deque()  # (start, n, u_from, u_to, t_from, t_to)
        self._saturated = False
        self._phase0 = 0.0
        self._sweep: tuple | None = None  # (SweepLaw, drive index of its start, its phase there)
        self._ref_tracker: ReferenceTracker | None = None  # the measurement during a sweep
        self._correction = 1.0  # measured gain / prior gain, carried along a sweep
        self._held = None  # (SweepLaw, frequency) of a sweep the operator holds

    # ---- frequency and gain ------------------------------------------------------------------

    def set_frequency(self, frequency_hz: float, at_index: int) -> None:
        """Hold a new drive frequency from ``at_index`` (the amplitude should be 0 then, except
        at a sweep's end). The phase stays continuous at ``at_index``; the first frequency's
        phase starts at 0 there (cos: the drive's crest)."""
        if frequency_hz == self.frequency_hz and self._sweep is None:
            return
        current = self.phase_at(at_index) if self.frequency_hz > 0 else 0.0
        ended_sweep = self._sweep is not None
        new = 2 * math.pi * ((at_index * frequency_hz / self.rate) % 1.0)
        self._phase0 = (current - new) % (2 * math.pi)
        self._sweep = None
        self.frequency_hz = frequency_hz
        self._tracker = Tracker(self.rate, frequency_hz, self.settings.tracker_cycles)
        if not ended_sweep:  # a new frequency starts from the prior; a sweep's end goes on
            self._correction = 1.0
            self._history.clear()
        self.gain = self._correction * self.nominal_gain(frequency_hz)

    def start_sweep(self, law: SweepLaw, at_index: int) -> None:
        """Sweep the drive frequency along ``law`` from drive index ``at_index``, phase
        continuous; the gain's correction to the prior is carried along the sweep."""
        if self.frequency_hz != law.f_start:
            self.set_frequency(law.f_start, at_index)
        self._sweep = (law, at_index, self.phase_at(at_index))
        self._ref_tracker = self.new_tracker()

    def hold_sweep(self, at_index: int) -> None:
        """Hold the sweep's frequency where it is at drive index ``at_index`` (the operator's
        hold), phase continuous, until :meth:`resume_sweep`."""
        if self._sweep is None:
            return
        law = self._sweep[0]
        f = float(self.frequency_at(at_index))
        self.set_frequency(f, at_index)  # a sweep's end: the gain's correction goes on
        self._held = (law, f)

    def resume_sweep(self, at_index: int) -> None:
        """Go on along the held sweep's law from the frequency it held, from ``at_index``."""
        held, self._held = self._held, None
        if held is not None:
            law, f = held
            self.start_sweep(SweepLaw(law.law, f, law.f_end, law.rate), at_index)

    def end_sweep(self, at_index: int) -> None:
        """Hold the sweep's end frequency from ``at_index`` on."""
        if self._sweep is not None:
            self.set_frequency(self._sweep[0].f_end, at_index)

    @property
    def sweeping(self) -> bool:
        return self._sweep is not None

    @property
    def sweep_law(self):
        """The law the frequency follows now (a SweepLaw or a FrequencyPath), or None."""
        return None if self._sweep is None else self._sweep[0]

    def sweep_time(self, index) -> float:
        """Seconds from the start of the sweep (or path) in progress to drive index ``index``."""
        return (index - self._sweep[1]) / self.rate if self._sweep is not None else 0.0

    def frequency_at(self, index) -> np.ndarray | float:
        """The drive frequency at drive index ``index`` (Hz)."""
        if self._sweep is None:
            return self.frequency_hz
        law, s0, _ = self._sweep
        return law.frequency((np.asarray(index, dtype=float) - s0) / self.rate)

    def phase_at(self, index):
        """The drive's phase (rad) at drive index ``index`` (scalar or array)."""
        if self._sweep is not None:
            law, s0, ph = self._sweep
            c = law.cycles((np.asarray(index, dtype=float) - s0) / self.rate)
            return 2 * math.pi * (c - np.floor(c)) + ph
        if np.ndim(index) == 0:
            return 2 * math.pi * ((index * self.frequency_hz / self.rate) % 1.0) + self._phase0
        c = np.asarray(index, dtype=float) * self.frequency_hz / self.rate
        return 2 * math.pi * (c - np.floor(c)) + self._phase0

    def new_tracker(self) -> ReferenceTracker:
        """A tracker of another channel against this drive's phase (see :meth:`track`)."""
        law = None if self._sweep is None else self._sweep[0]
        lowest = self.frequency_hz if law is None else \
            getattr(law, "f_lowest", min(law.f_start, law.f_end))
        return ReferenceTracker(math.ceil(self.settings.tracker_cycles * self.rate / lowest) + 1)

    def track(self, tracker: ReferenceTracker, x: np.ndarray, first_index: int) -> complex:
        """The phasor of input samples ``x`` (from input index ``first_index``) against the
        drive that produced them, over the controller's window (whole cycles at the newest
        frequency)."""
        idx = np.arange(first_index, first_index + x.size) - self.latency
        f = float(self.frequency_at(idx[-1]))
        window = round(self.settings.tracker_cycles * self.rate / f)
        return tracker.update(np.asarray(x, dtype=np.float64), self.phase_at(idx), window)

    def nominal_gain(self, frequency_hz: float) -> float:
        """The prior gain at a frequency, m/s^2 per V (a pure function of it: the last one
        asked is kept, since at a fixed frequency every block asks for it twice)."""
        f, g = self._nominal_last
        if frequency_hz != f:
            g = float(self._nominal(frequency_hz))
            self._nominal_last = (frequency_hz, g)
        return g

    @property
    def window(self) -> int:
        return self._tracker.n if self._tracker else 0

    # ---- the loop ----------------------------------------------------------------------

    def measure(self, accel: np.ndarray, first_index: int,
                override: tuple[float, bool] | None = None) -> ControlState:
        """Take the latest acceleration samples; update the gain estimate. ``override``:
        (amplitude m/s^2, window whole) of the signal controlled where it is not this one
        channel (several control channels combined, :mod:`rig.control.control_channels`)."""
        tr = self._tracker
        if tr is None:
            raise RuntimeError("set_frequency first")
        end = first_index + accel.size - self.latency  # drive index the window ends at
        if self._sweep is not None:
            ref = self._ref_tracker
            measured = abs(self.track(ref, accel, first_index))
            n, ready = ref.window, ref.ready(ref.window)
        else:
            measured = tr.update(accel, first_index)
            n, ready = tr.n, tr.ready
        if override is not None:
            measured, ready = override
        lo = end - n
        # drive blocks that ended before this window will never be needed again
        hist = self._history
        while len(hist) > 1 and hist[0][0] + hist[0][1] <= lo:
            hist.popleft()
        u, target = self._means(lo, end)
        s = self.settings
        if ready and u is not None and u > s.min_drive_for_gain and measured > s.min_measurable:
            if self._sweep is None:
                g_meas = measured / u
                self.gain = self.gain * (g_meas / self.gain) ** s.gain_smoothing \
                    if self.gain > 0 else g_meas
                nominal = self.nominal_gain(self.frequency_hz)
                self._correction = self.gain / nominal if nominal > 0 else 1.0
            else:  # along a sweep the correction to the prior is what is learnt
                prior = self.nominal_gain(float(self.frequency_at(0.5 * (lo + end))))
                c_meas = measured / u / prior if prior > 0 else 1.0
                self._correction *= (c_meas / self._correction) ** s.gain_smoothing
                self.gain = self._correction * self.nominal_gain(self.frequency_hz)
        return ControlState(
            frequency_hz=self.frequency_hz, target=target or 0.0, measured=measured,
            drive=self.amplitude, gain=self.gain, ready=ready, saturated=self._saturated,
        )

    def drive_block(self, start: int, n: int, target_from: float, target_to: float, *,
                    open_loop: bool = False) -> np.ndarray:
        """The next ``n`` drive samples from ``start``, reaching ``target_to`` (m/s^2).

        ``open_loop`` uses the nominal gain (the loop check) instead of the estimate.
        """
        s = self.settings
        if self._sweep is not None:  # the frequency the block ends at, and its gain
            self.frequency_hz = float(self.frequency_at(start + n))
            self.gain = self._correction * self.nominal_gain(self.frequency_hz)
        g = self.nominal_gain(self.frequency_hz) if open_loop else self.gain
        want = target_to / g if g > 0 else 0.0
        dt = n / self.rate
        prev = self.amplitude
        up = 10 ** (s.rate_limit_db_s * dt / 20.0)
        # from (near) zero the dB rate is unbounded: allow the limit's worth per
        # FROM_ZERO_S seconds as well
        floor = s.drive_limit_v * dt / FROM_ZERO_S
        hi = max(prev * up, prev + floor)
        lo = prev / up if prev > floor else 0.0
        new = min(max(want, lo), hi)
        self._saturated = new >= s.drive_limit_v
        new = min(new, s.drive_limit_v)
        self.amplitude = new
        self._remember(start, n, prev, new, target_from, target_to)
        return self._synth(start, n, prev, new)

    def ramp_block(self, start: int, n: int, to_amplitude: float) -> np.ndarray:
        """A block moving the drive amplitude linearly to ``to_amplitude`` volts, no control
        (ramp-downs and the drive-off of a ring-down)."""
        prev = self.amplitude
        new = max(0.0, min(to_amplitude, self.settings.drive_limit_v))
        self.amplitude = new
        self._remember(start, n, prev, new, 0.0, 0.0)
        if self.frequency_hz <= 0:
            return np.zeros(n)
        return self._synth(start, n, prev, new)

    def fixed_block(self, start: int, n: int, amplitude: float) -> np.ndarray:
        """A block at a fixed drive amplitude (volts) from its first sample, no control and no
        ramp: the open loop of ``rig simulate``."""
        new = max(0.0, min(amplitude, self.settings.drive_limit_v))
        self.amplitude = new
        self._remember(start, n, new, new, 0.0, 0.0)
        return self._synth(start, n, new, new)

    def check_verdict(self) -> CheckVerdict:
        """After a loop check: is the loop closed and its gain plausible?"""
        tr = self._tracker
        nominal = self.nominal_gain(self.frequency_hz)
        if tr is None or not tr.ready:
            return CheckVerdict(False, 0.0, 0.0, "loop check too short for a measurement")
        gain = self.gain
        ratio = gain / nominal if nominal > 0 else 0.0
        lo, hi = self.settings.plausible_gain
        if tr.amplitude <= self.settings.min_measurable:
            return CheckVerdict(False, gain, ratio,
                                f"loop open: no acceleration measured at {self.frequency_hz:g} "
                                f"Hz (accelerometer dead, amplifier off or cable open?)")
        if not lo <= ratio <= hi:
            return CheckVerdict(False, gain, ratio,
                                f"implausible loop gain {gain / STANDARD_GRAVITY:.3g} g/V at "
                                f"{self.frequency_hz:g} Hz: {ratio:.2f}x the rig file's "
                                f"{nominal / STANDARD_GRAVITY:.3g} g/V (allowed {lo:g}x to "
                                f"{hi:g}x)")
        return CheckVerdict(True, gain, ratio,
                            f"loop closed: gain {gain / STANDARD_GRAVITY:.3g} g/V "
                            f"({ratio:.2f}x nominal)")

    # ---- bookkeeping ---------------------------------------------------------------------

    def _synth(self, start: int, n: int, u0: float, u1: float) -> np.ndarray:
        """Samples start..start+n of the drive, its amplitude linear from u0 to u1."""
        if self._sweep is None:
            return sine(start, n, self.rate, self.frequency_hz, u0, u1, self._phase0)
        amp = u0 + (u1 - u0) * np.arange(1, n + 1) / n
        return amp * np.cos(self.phase_at(np.arange(start, start + n)))

    def _remember(self, start, n, u0, u1, t0, t1) -> None:
        self._history.append((start, n, u0, u1, t0, t1))

    def _means(self, lo: int, hi: int) -> tuple[float | None, float | None]:
        """Means over drive indices [lo, hi) of the drive amplitude and of the target, each
        linear across its block: the value at sample k is v0 + (v1 - v0) (k + 1) / n."""
        su = st = 0.0
        covered = 0
        for start, n, u0, u1, t0, t1 in self._history:
            if start >= hi:
                break
            a, b = max(lo, start), min(hi, start + n)
            if b <= a:
                continue
            frac = (0.5 * (a + b - 1) - start + 1.0) / n  # mean of (k + 1) / n over [a, b)
            su += (b - a) * (u0 + (u1 - u0) * frac)
            st += (b - a) * (t0 + (t1 - t0) * frac)
            covered += b - a
        if covered == 0:
            return None, None
        return su / covered, st / covered
