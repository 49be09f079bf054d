"""Basins of attraction of eq 4.10: which attractor a grid of initial states reaches.

Each initial state (beam-centre displacement and velocity relative to the supports, at drive
phase 0) is integrated over ``periods`` drive periods by the compiled RK4 of
:mod:`analysis.periodic_map` (``sample_orbit``, 1024 steps per period), with A8's sign of the
drive. The states at
the start of the last :data:`SECTIONS` periods (a Poincare section) tell the attractor: period 1
when consecutive ones agree, period 2 when every other one does, else *non-periodic* (chaotic,
of a higher period, or not settled within ``periods``). A periodic attractor is named by the
exact orbit (:mod:`analysis.exact`) whose phase-0 state it sits on: its period, symmetry,
velocity amplitude and offset; one that matches no exact orbit is named by its own section.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from analysis.periodic_map import sample_orbit

#: Periods at the end whose sections classify the attractor.
SECTIONS = 8
#: Sections agreeing to this (non-dimensional state, relative to the orbit's size) are equal.
TOLERANCE = 1e-4


@dataclass(frozen=True)
class Attractor:
    label: str
    periodic: bool
    period: int | None
    velocity_mm_s: float | None  # fundamental amplitude of the matched exact orbit
    offset_mm: float | None
    section: tuple[float, float]  # (m, m/s) at drive phase 0, the last period's start


def sections(motor, frequency_hz: float, force: float, states, periods: int,
             keep: int = SECTIONS) -> np.ndarray:
    """(N, keep, 2) Poincare sections (m, m/s) of each start state (m, m/s)."""
    from analysis.theory import Model

    m = Model.of(motor)
    s = np.asarray(states, dtype=float).reshape(-1, 2)
    z, w = -float(motor.z_from_force(force)), float(motor.omega_from_hz(frequency_hz))
    out = np.empty((s.shape[0], keep, 2))
    g, gp = np.empty(periods), np.empty(periods)  # the state at each period's start
    for i, (x0, v0) in enumerate(s):
        sample_orbit(x0 / motor.length, v0 / (motor.length * motor.omega0), m.eta, m.eta_a,
                     m.a, m.b, z, w, int(periods), int(periods), g, gp)
        out[i, :, 0], out[i, :, 1] = g[-keep:], gp[-keep:]
    out[:, :, 0] *= motor.length
    out[:, :, 1] *= motor.length * motor.omega0
    return out


def classify_states(motor, frequency_hz: float, force: float, states, periods: int
                    ) -> list[Attractor]:
    """The attractor each start state (m, m/s) reaches; see the module docstring."""
    from analysis.exact import excitation_diagram

    sec = sections(motor, frequency_hz, force, states, periods)
    orbits = excitation_diagram(motor, frequency_hz, force * 1.05).orbits_at(force)
    scale = np.array([motor.length, motor.length * motor.omega0])
    out = []
    for s in sec:
        n = s / scale
        size = max(float(np.max(np.abs(n))), 1e-6)
        d1 = float(np.max(np.abs(n[1:] - n[:-1]))) / size
        d2 = float(np.max(np.abs(n[2:] - n[:-2]))) / size
        period = 1 if d1 < TOLERANCE else 2 if d2 < TOLERANCE else None
        last = (float(s[-1, 0]), float(s[-1, 1]))
        if period is None:
            out.append(Attractor("non-periodic", False, None, None, None, last))
            continue
        match = None
        for o in orbits:
            if o.period != period or not o.stable:
                continue
            start = np.array(o.start)
            dist = float(np.max(np.abs((start - s[-1]) / scale)))
            if period == 2:  # either phase of a period-2 orbit
                dist = min(dist, float(np.max(np.abs((start - s[-2]) / scale))))
            if dist < 1e-3 * max(1.0, size) and (match is None or dist < match[0]):
                match = (dist, o)
        if match is None:
            out.append(Attractor(f"P{period} (no exact orbit matched) at {last[0] * 1e3:+.3f} "
                                 f"mm, {last[1] * 1e3:+.1f} mm/s", True, period, None, None,
                                 last))
            continue
        o = match[1]
        kind = "symmetric" if o.symmetric else "asymmetric" if o.period == 1 else "period-2"
        out.append(Attractor(f"P{o.period} {kind} {o.velocity_amplitude * 1e3:.1f} mm/s, "
                             f"offset {o.offset * 1e3:+.2f} mm", True, o.period,
                             o.velocity_amplitude * 1e3, o.offset * 1e3, last))
    return out
