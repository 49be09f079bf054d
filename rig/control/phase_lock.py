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
(experimental continuation), provided the loop acts faster than the branch leaves a fixed
frequency. The plant, from frequency to phase, and the gains that hold it are in
:mod:`rig.control.lock_design`.

**The estimator** is the tracking DFT the controller measures with
(:class:`analysis.chirp.ReferenceTracker`: each channel against the drive's own phase over
``cycles`` whole drive cycles). It was chosen over an adaptive (LMS) filter because it rejects
the offset and every harmonic exactly at a steady state, needs no step size tuned to the signal
and has a known lag: half its window, ``cycles / (2 f)``.

**The delay** the gains are designed for (:func:`loop_delay`): the drive queued ahead of the
inputs and the AO-to-AI latency, half a block (the loop acts once a block) and half the
estimator's window.

**Limits and lock.** The frequency stays within ``f_min .. f_max`` and moves at most
``rate_hz_s``; the integrator stops while a limit holds (no wind-up). A new target is
approached at ``phase_rate``. Locked: the target reached and the error within ``lock_band`` for
``lock_time``. After a lock, an error beyond the band is an alarm, and if it lasts
``loss_hold_s`` the loss of lock ends the run (:meth:`PhaseLoop.update` says so; the player
aborts).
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


def loop_delay(queue_samples: int, latency_samples: int, block_size: int, rate_hz: float,
               cycles: int, frequency_hz: float) -> float:
    """The loop's delay theta (s): queued drive and latency, half a block, half the window."""
    return (queue_samples + latency_samples + 0.5 * block_size) / rate_hz + \
        0.5 * cycles / frequency_hz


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
    phase_rate: float = math.radians(10.0)  # rad/s: how fast a new target is approached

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
        self.target = -math.pi / 2  # what the loop holds now
        self.goal = self.target  # where a retarget sends it
        self._ramp = (self.target, 0.0, 0.0)  # (from, predicted Hz, predicted Hz applied)
        self._in_band_s = 0.0
        self._out_s = 0.0
        self.locked = False
        self.error = math.nan
        self.phase = math.nan

    def retarget(self, target: float, predicted_hz: float = 0.0) -> None:
        """A new phase target (rad): the lock is to be found again. The target moves there at
        ``phase_rate`` (a step would kick the loop far off a branch it cannot hold at a fixed
        frequency). ``predicted_hz``: the frequency change the new target is expected to need
        (a continuation's predictor), added to the integrator along the way, so that the loop
        has only the rest to correct."""
        if target != self.goal:
            self.goal = float(target)
            self._ramp = (self.target, float(predicted_hz), 0.0)
            if math.isnan(self.phase):  # nothing held yet, nothing to kick off: go at once
                self.target = self.goal
                s = self.settings
                self._base = float(np.clip(self._base + predicted_hz, s.f_min, s.f_max))
            self.locked = False
            self._in_band_s = 0.0
            self._out_s = 0.0

    def shift(self, predicted_hz: float) -> None:
        """Move the integrator by ``predicted_hz`` (a level step's predictor); the rate limit
        takes the frequency there."""
        s = self.settings
        self._base = float(np.clip(self._base + predicted_hz, s.f_min, s.f_max))

    def _advance(self, dt: float) -> bool:
        """Move the target towards the goal; whether it is there."""
        if self.target == self.goal:
            return True
        start, predicted, applied = self._ramp
        step = self.settings.phase_rate * dt
        d = self.goal - self.target
        self.target = self.goal if abs(d) <= step else self.target + math.copysign(step, d)
        span = self.goal - start
        share = predicted * ((self.target - start) / span if span else 1.0)
        s = self.settings
        self._base = float(np.clip(self._base + share - applied, s.f_min, s.f_max))
        self._ramp = (start, predicted, share)
        return self.target == self.goal

    def update(self, phase: float, dt: float) -> LoopState:
        """One measurement of the phase (rad) over the last ``dt`` s: the frequency to drive
        next."""
        s = self.settings
        arrived = self._advance(dt)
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
        if inside and arrived:
            self._in_band_s += dt
            self._out_s = 0.0
            if self._in_band_s >= s.lock_time_s:
                self.locked = True
        elif not inside:
            self._in_band_s = 0.0
            if self.locked:
                self._out_s += dt
        alarm = self.locked and not inside
        return LoopState(f, phase, self.target, e, self.locked, alarm,
                         alarm and self._out_s >= s.loss_hold_s)
