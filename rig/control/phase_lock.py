"""The phase-locked loop on the drive frequency: pure, no I/O.

**What is held.** The phase of the beam's displacement, relative to its supports, against the
modal force that drives it, both at the drive frequency: ``phi = arg(X / F)`` with
``F = -P A`` (eq 4.10's base excitation: the inertia of the moving supports, the minus sign of
A8 included) and ``X = V / (j omega)`` from the vibrometer's velocity. A linear mode has
``phi = 0`` far below resonance, ``-90 deg`` at it (phase resonance: the nonlinear normal mode's
criterion too) and ``-180 deg`` far above.

**Why it holds an unstable branch.** With the frequency held, the middle branch of a fold is
unstable. With the phase held instead, the amplitude obeys a first-order equation with a single
stable equilibrium at each phase, so stepping the phase target traces the whole S-shaped curve
(experimental continuation). Near a phase ``phi*`` the slow flow (the complex envelope of the
mode) gives, from frequency (rad/s) to phase (rad), the plant ``-1 / (s + zeta omega_n)``: an
integrator at high frequency whatever the branch, a lag of time constant ``1 / (zeta omega_n)``
(the mode's decay time) at low frequency.

**The estimator** is the tracking DFT the controller measures with
(:class:`analysis.chirp.ReferenceTracker`: each channel against the drive's own phase over
``cycles`` whole drive cycles). It was chosen over an adaptive (LMS) filter because it rejects
the offset and every harmonic exactly at a steady state, needs no step size tuned to the signal
and has a known lag: half its window, ``cycles / (2 f)``.

**The gains, in closed form** (:func:`gains`): the SIMC rules (Skogestad 2003) for the plant
``K e^(-theta s) / (tau s + 1)`` with ``K = tau = 1 / (zeta omega_n)``: ``Kc = tau / (K (tc +
theta)) = 1 / (2 theta)`` with the closed-loop time constant ``tc = theta``, and
``Ti = min(tau, 4 (tc + theta))``. ``theta`` is the loop's delay: the drive queued ahead of the
inputs and the AO-to-AI latency, half a block (the loop acts once a block) and half the
estimator's window. Only the identified mode (natural frequency, damping) and the rig's timing
enter; nobody tunes by trial.

**Limits and lock.** The frequency stays within ``f_min .. f_max`` and moves at most
``rate_hz_s``; the integrator stops while a limit holds (no wind-up). Locked: the error within
``lock_band`` for ``lock_time``. After a lock, an error beyond the band is an alarm, and if it
lasts ``loss_hold_s`` the loss of lock ends the run (:meth:`PhaseLoop.update` says so; the
player aborts).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def wrap(angle: float) -> float:
    """``angle`` (rad) in [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def displacement_phase(acceleration: complex, velocity: complex) -> float:
    """The beam displacement's phase against the modal force (rad), from the phasors of the
    base acceleration and of the beam velocity relative to its supports: ``arg(X / F)`` with
    ``X = V / j omega``, ``F = -P A``."""
    return wrap(math.atan2(velocity.imag, velocity.real) - math.pi / 2
                - math.atan2(acceleration.imag, acceleration.real) - math.pi)


@dataclass(frozen=True)
class Gains:
    """``kp_hz_per_rad``: frequency change (Hz) per radian of phase error; ``ti_s``: integral
    time; with the figures they come from."""

    kp_hz_per_rad: float
    ti_s: float
    delay_s: float  # theta
    mode_time_s: float  # tau = 1 / (zeta omega_n)

    def as_dict(self) -> dict:
        return {"kp_hz_per_rad": self.kp_hz_per_rad, "ti_s": self.ti_s,
                "delay_s": self.delay_s, "mode_time_s": self.mode_time_s}


def loop_delay(queue_samples: int, latency_samples: int, block_size: int, rate_hz: float,
               cycles: int, frequency_hz: float) -> float:
    """The loop's delay theta (s): queued drive and latency, half a block, half the window."""
    return (queue_samples + latency_samples + 0.5 * block_size) / rate_hz + \
        0.5 * cycles / frequency_hz


def gains(mode_time_s: float, delay_s: float) -> Gains:
    """The PI gains of the module docstring (SIMC, ``tc = theta``) for a mode of decay time
    ``mode_time_s`` (``1 / (zeta omega_n)``) and the loop's delay ``delay_s``."""
    if not (mode_time_s > 0 and delay_s > 0):
        raise ValueError("gains need a positive decay time and delay")
    tau = mode_time_s
    kc = 1.0 / (2.0 * delay_s)  # rad/s per rad
    return Gains(kp_hz_per_rad=kc / (2 * math.pi), ti_s=min(tau, 8.0 * delay_s),
                 delay_s=delay_s, mode_time_s=tau)


def plant(s: np.ndarray, phase: float, mode_time_s: float) -> np.ndarray:
    """The linearised slow flow of the mode from frequency (rad/s) to phase (rad) at the phase
    ``phase`` (rad), sign dropped: ``(s + a) / ((s + a)^2 + (a cot phase)^2)``, ``a = 1/tau``.
    At resonance (cot = 0) it is ``1 / (s + a)``; away from it the static gain falls as
    ``sin^2 phase`` and a lightly damped pole pair appears at the beat ``a |cot phase|``."""
    a = 1.0 / mode_time_s
    c = a / math.tan(phase) if math.sin(phase) != 0 else math.inf
    return (s + a) / ((s + a) ** 2 + c * c)


def schedule(phase: float, gains: Gains) -> float:
    """The factor on ``kp`` at a target phase: ``1 / sin^2 phase`` (the static gain's fall away
    from resonance made up), lowered until the loop, with its delay, keeps a 45 deg phase
    margin at every gain crossover and 6 dB of gain margin at every phase crossover (checked on
    a grid of 0.01-1000 rad/s)."""
    w = np.logspace(-2, 3, 1500)
    s = 1j * w
    base = gains.kp_hz_per_rad * 2 * math.pi * (1 + 1 / (gains.ti_s * s)) * \
        plant(s, phase, gains.mode_time_s) * np.exp(-gains.delay_s * s)

    def ok(g: float) -> bool:
        loop = g * base
        mag, lag = np.abs(loop), np.unwrap(np.angle(loop))
        cross = np.flatnonzero(np.diff(np.sign(mag - 1.0)))  # gain crossovers
        turns = np.flatnonzero(np.diff(np.floor((lag + math.pi) / (2 * math.pi))))  # -180 deg
        return bool(np.all(lag[cross] + math.pi > math.radians(45.0))
                    and np.all(mag[turns] < 0.5))

    hi = 1.0 / max(math.sin(phase) ** 2, 1e-6)
    if ok(hi):
        return hi
    lo = 1.0
    for _ in range(30):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


@dataclass(frozen=True)
class PhaseLockSettings:
    """The loop's gains, limits and lock criteria (SI: Hz, rad, s)."""

    kp_hz_per_rad: float
    ti_s: float
    f_min: float
    f_max: float
    rate_hz_s: float = 2.0
    lock_band: float = math.radians(10.0)
    lock_time_s: float = 0.25
    loss_hold_s: float = 1.0
    cycles: int = 2

    def __post_init__(self) -> None:
        if not (self.kp_hz_per_rad > 0 and self.ti_s > 0 and 0 < self.f_min < self.f_max):
            raise ValueError("phase lock: gains must be > 0 and 0 < f_min < f_max")


@dataclass(frozen=True)
class LoopState:
    frequency_hz: float
    phase: float  # rad, measured
    target: float  # rad
    error: float  # rad, measured - target, wrapped
    locked: bool
    alarm: bool  # locked once, now beyond the band
    lost: bool  # beyond the band for the hold time: the lock is lost


class PhaseLoop:
    """PI control of the drive frequency on the phase error (see the module docstring)."""

    def __init__(self, settings: PhaseLockSettings, frequency_hz: float) -> None:
        self.settings = settings
        self.frequency_hz = float(np.clip(frequency_hz, settings.f_min, settings.f_max))
        self._base = self.frequency_hz  # the integrator's value: frequency without P action
        self.target = -math.pi / 2
        self._in_band_s = 0.0
        self._out_s = 0.0
        self.locked = False
        self.error = math.nan
        self.phase = math.nan

    def retarget(self, target: float, predicted_hz: float = 0.0) -> None:
        """A new phase target (rad): the lock is to be found again. ``predicted_hz``: the
        frequency change the new target is expected to need (a continuation's predictor),
        added to the integrator at once, so that the loop has only the rest to correct."""
        if target != self.target:
            self.target = float(target)
            s = self.settings
            self._base = float(np.clip(self._base + predicted_hz, s.f_min, s.f_max))
            self.locked = False
            self._in_band_s = 0.0
            self._out_s = 0.0

    def update(self, phase: float, dt: float) -> LoopState:
        """One measurement of the phase (rad) over the last ``dt`` s: the frequency to drive
        next."""
        s = self.settings
        e = wrap(phase - self.target)
        self.phase, self.error = phase, e
        kp = s.kp_hz_per_rad
        integral = self._base + kp * e * dt / s.ti_s
        want = integral + kp * e
        step = s.rate_hz_s * dt
        prev = self.frequency_hz
        f = float(np.clip(want, max(s.f_min, prev - step), min(s.f_max, prev + step)))
        if f == want or (want > f and e < 0) or (want < f and e > 0):
            self._base = float(np.clip(integral, s.f_min, s.f_max))  # no wind-up
        self.frequency_hz = f
        inside = abs(e) <= s.lock_band
        if inside:
            self._in_band_s += dt
            self._out_s = 0.0
            if self._in_band_s >= s.lock_time_s:
                self.locked = True
        else:
            self._in_band_s = 0.0
            if self.locked:
                self._out_s += dt
        alarm = self.locked and not inside
        return LoopState(f, phase, self.target, e, self.locked, alarm,
                         alarm and self._out_s >= s.loss_hold_s)
