"""Response limiting ("notching"): hold the beam's response below a limit by lowering the
target base acceleration, instead of aborting.

Each input block the limiter measures the beam's response relative to its supports at the
drive frequency (velocity or displacement amplitude; in the lab frame the base's motion, from
the accelerometer's phasor, is taken out) and its transmissibility ``T = response / base
acceleration`` over the controller's window. The base acceleration that puts the response at
the limit is ``limit / T``; the target the controller holds is the profile's target lowered to
it (never raised above the profile), the change of the notch itself limited to ``rate_db_s``
either way. Because T is measured over the same window as the acceleration, the notch needs no
loop of its own: it follows the specimen's resonance as the sweep passes it. What it decides
reaches the response only after the drive already queued, the window and the latency
(``lookahead_s``), so the allowed acceleration is extrapolated that far along its recent trend
(a smoothed slope of its logarithm). On the simulated rig, a sweep at 1 oct/min through the
48 Hz resonance (eta = 0.04) with the limit 6 dB below the unlimited peak stays within +0.5 and
-0.8 dB of the limit while notched; without the extrapolation, within +-1.0 dB.

The abort limit on the response velocity stays above the notch's limit (the protocol is
refused otherwise), so a notch that cannot keep up still ends in an abort, never in damage.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from analysis.steady import relative_phasors
from drivers.base import STANDARD_GRAVITY, Block, Role

#: Notches shallower than this are not reported as notching (dB).
REPORT_DB = 0.1
#: Weight of a new slope measurement in its smoothing.
SLOPE_WEIGHT = 0.1
#: Below this base acceleration (m/s^2) the transmissibility is not measured.
MIN_ACCELERATION = 0.005


@dataclass(frozen=True)
class ResponseLimitSettings:
    """``quantity``: "velocity" (m/s) or "displacement" (m), an amplitude at the drive
    frequency relative to the supports, or "channel": the amplitude of the input ``channel``
    (by name, in its SI ``unit``); ``rate_db_s``: how fast the notch may move. ``profile``:
    the limit against frequency, ((Hz, limit), ...) in rising frequency, interpolated
    log-log and flat beyond its ends (empty: ``limit`` at every frequency)."""

    quantity: str
    limit: float
    rate_db_s: float = 20.0
    channel: str = ""
    unit: str = ""
    profile: tuple[tuple[float, float], ...] = ()

    def limit_at(self, frequency_hz: float) -> float:
        p = self.profile
        if not p:
            return self.limit
        f = np.log([x for x, _ in p])
        return float(np.exp(np.interp(math.log(max(frequency_hz, 1e-9)), f,
                                       np.log([y for _, y in p]))))

    @property
    def name(self) -> str:
        """What it limits, for people: the channel's name or the beam's quantity."""
        return self.channel or f"beam {self.quantity}"

    def shown(self, value: float) -> str:
        if self.quantity == "channel":
            return f"{value / STANDARD_GRAVITY:.3g} g" if self.unit == "m/s^2" else \
                f"{value:.4g} {self.unit}".strip()
        return f"{value * 1e3:.3g} mm/s" if self.quantity == "velocity" else \
            f"{value * 1e3:.3g} mm"


class ResponseLimiter:
    """The notch on the target; see the module docstring."""

    def __init__(self, settings: ResponseLimitSettings, channels, frame: str, rate: float,
                 lookahead_s: float = 0.0) -> None:
        self.settings = settings
        self.rate = rate
        self.lookahead_s = lookahead_s
        roles = [c.role for c in channels]
        self._acc, self._vel = roles.index(Role.BASE_ACCELERATION), roles.index(Role.BEAM_VELOCITY)
        if settings.channel:  # a limit channel of its own
            self._vel = [c.name for c in channels].index(settings.channel)
        self._ac_hz = channels[self._acc].ac_coupling_hz
        self._lab = frame == "lab"
        self.factor = 1.0  # effective target / profile target
        self.response = math.nan  # the latest response amplitude, SI
        self._allowed = math.inf  # base acceleration that puts the response at the limit
        self._slope = 0.0  # smoothed d ln(allowed) / dt, 1/s
        self._seen = -1  # input index of the last measurement of ``_allowed``
        self._trackers = None
        self._deepest = (1.0, 0.0)  # (factor, frequency) while notching
        self._since = -1  # input index the notch began at; -1: not notching
        self.frequency_hz = 0.0  # where the response was last measured

    def restart(self, controller) -> None:
        """A new segment or frequency: fresh trackers against the controller's drive."""
        self._trackers = (controller.new_tracker(), controller.new_tracker())
        self._seen = -1

    def observe(self, controller, block: Block) -> None:
        """Measure the response in this input block (see the module docstring)."""
        if self._trackers is None:
            self.restart(controller)
        ta, tv = self._trackers
        a = controller.track(ta, block.data[self._acc], block.index)
        v = controller.track(tv, block.data[self._vel], block.index)
        if not ta.ready(ta.window):
            return
        f = float(controller.frequency_at(block.index + block.n - controller.latency))
        w = 2 * math.pi * f
        if self.settings.quantity == "channel":  # its own amplitude, as the channel reads it
            resp = abs(v)
        else:
            a, v = relative_phasors(a, v, f, self._ac_hz, self._lab)
            resp = abs(v) if self.settings.quantity == "velocity" else abs(v) / w
        self.response = resp
        self.frequency_hz = f
        if abs(a) > MIN_ACCELERATION and resp > 0:
            allowed = self.settings.limit_at(f) * abs(a) / resp
            if self._seen >= 0 and math.isfinite(self._allowed):
                dt = (block.index - self._seen) / controller.rate
                if dt > 0:
                    d = math.log(allowed / self._allowed) / dt
                    self._slope += SLOPE_WEIGHT * (d - self._slope)
            self._allowed, self._seen = allowed, block.index

    def target(self, profile: float, dt: float) -> float:
        """The target to hold for the next block, given the profile's (m/s^2)."""
        ahead = self._allowed * math.exp(float(np.clip(self._slope * self.lookahead_s, -2, 2)))
        want = min(1.0, ahead / profile) if profile > 0 else 1.0
        step = 10 ** (self.settings.rate_db_s * dt / 20)
        self.factor = float(np.clip(want, self.factor / step, min(1.0, self.factor * step)))
        return profile * self.factor

    def notched(self, lo: float, hi: float, n: int, index: int, frequency_hz: float):
        """The profile's targets across the next ``n``-sample block, lowered: (from, to, the
        notch's start or end at this block or None; see :meth:`transition`)."""
        before = self.factor
        hi = self.target(hi, n / self.rate)
        return lo * before, hi, self.transition(index, frequency_hz)

    @property
    def notch_db(self) -> float:
        return -20 * math.log10(self.factor) if self.factor > 0 else math.inf

    def transition(self, index: int, frequency_hz: float):
        """(kind, message, fields) when notching starts or ends at this block, else None."""
        depth = self.notch_db
        if self._since < 0 and depth > REPORT_DB:
            self._since = index
            self._deepest = (self.factor, frequency_hz)
            st = self.settings
            return ("notch_start", f"response limit: target notched at {frequency_hz:.4g} Hz "
                    f"by {st.name} ({st.shown(self.response)}, limit "
                    f"{st.shown(st.limit_at(frequency_hz))})",
                    {"frequency_hz": frequency_hz, "channel": st.name})
        if self._since >= 0:
            if self.factor < self._deepest[0]:
                self._deepest = (self.factor, frequency_hz)
            if depth <= REPORT_DB:
                deepest, at = self._deepest
                fields = {"deepest_db": -20 * math.log10(deepest), "deepest_at_hz": at,
                          "duration_s": (index - self._since) / self.rate,
                          "channel": self.settings.name}
                self._since = -1
                return ("notch_end", f"response limit ({self.settings.name}) released after "
                        f"{fields['duration_s']:.2f} s; deepest notch "
                        f"{fields['deepest_db']:.2f} dB at {at:.4g} Hz", fields)
        return None


class Limiters:
    """Several limits at once (the beam's response, limit channels): each notches on its own,
    and the target is lowered by the deepest; :attr:`limiting` names it."""

    def __init__(self, limiters: list[ResponseLimiter]) -> None:
        self.limiters = limiters

    def restart(self, controller) -> None:
        for lim in self.limiters:
            lim.restart(controller)

    def observe(self, controller, block: Block) -> None:
        for lim in self.limiters:
            lim.observe(controller, block)

    def notched(self, lo: float, hi: float, n: int, index: int, frequency_hz: float):
        """The targets lowered by every limit, and the notches started or ended (a list)."""
        out = [lim.notched(lo, hi, n, index, frequency_hz) for lim in self.limiters]
        return (min(o[0] for o in out), min(o[1] for o in out),
                [o[2] for o in out if o[2] is not None])

    @property
    def deepest(self) -> ResponseLimiter:
        return min(self.limiters, key=lambda lim: lim.factor)

    @property
    def notch_db(self) -> float:
        return self.deepest.notch_db

    @property
    def response(self) -> float:
        return self.deepest.response

    @property
    def limiting(self) -> str:
        """The limit that lowers the target now ("" while none does)."""
        d = self.deepest
        return d.settings.name if d.notch_db > REPORT_DB else ""
