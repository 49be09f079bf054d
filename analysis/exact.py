"""Exact orbits and bifurcation diagrams of eq 4.10 in physical units, beside the one-term ones.

:mod:`analysis.diagram` works in the equation's own variables; this module asks it in the
operator's: excitation as modal force (N), frequency in Hz, velocities in m/s, displacements
in m. Three amplitudes describe an orbit:

* ``velocity_amplitude``: the fundamental (drive-frequency) harmonic of the beam velocity,
  ``L_b Omega g1``, the amplitude the paper's harmonic balance and the sweep analysis use;
* ``velocity_half_range``: half the peak-to-peak velocity, what an oscilloscope shows;
* ``offset``: the mean displacement (0 for a symmetric orbit).

Symmetry is the exact orbit's: a symmetric orbit is its own mirror image (``g -> -g`` half a
period later), found on the half-period map.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from analysis import diagram as dg
from analysis.theory import ASYMMETRIC, Model, solve
from sim.motor import MotorParams

#: One-term and exact solutions are paired when their amplitudes differ by less than this.
PAIRING_TOLERANCE = 0.3


class _Family:
    """What an orbit's family says of it (``family`` is one of analysis.diagram's three)."""

    family: str

    @property
    def symmetric(self) -> bool:
        return self.family == dg.SYMMETRIC

    @property
    def period(self) -> int:
        return 2 if self.family == dg.PERIOD_2 else 1


@dataclass(frozen=True)
class ExactBranch(_Family):
    """A branch in physical units, its points in order."""

    family: str
    excitation: np.ndarray  # N (modal force)
    frequency_hz: np.ndarray
    velocity_amplitude: np.ndarray  # m/s, fundamental
    velocity_half_range: np.ndarray  # m/s
    offset: np.ndarray  # m
    stable: np.ndarray
    cross_well: np.ndarray
    max_multiplier: np.ndarray  # |mu| largest

    @property
    def unreliable(self) -> np.ndarray:
        """Nothing is approximate on an exact branch (for plots shared with the one-term)."""
        return np.zeros(self.stable.shape, bool)


@dataclass(frozen=True)
class ExactBifurcation:
    kind: str
    excitation: float  # N
    frequency_hz: float
    velocity_amplitude: float  # m/s
    branch: int
    period: int
    multipliers: tuple[complex, complex]
    jump: str  # "jump-up", "jump-down" or "" (for folds: what a sweep does past it)
    start: tuple[float, float]  # (displacement m, velocity m/s) at drive phase 0

    def as_dict(self) -> dict:
        return {"kind": self.kind, "excitation_mN": self.excitation * 1e3,
                "frequency_hz": self.frequency_hz,
                "velocity_amplitude_mm_s": self.velocity_amplitude * 1e3,
                "branch": self.branch, "period": self.period, "jump": self.jump or None,
                "multipliers": [[m.real, m.imag] for m in self.multipliers]}


@dataclass(frozen=True)
class ExactOrbit(_Family):
    family: str
    excitation: float  # N
    frequency_hz: float
    velocity_amplitude: float  # m/s
    velocity_half_range: float
    offset: float  # m
    stable: bool
    cross_well: bool
    multipliers: tuple[complex, complex]
    start: tuple[float, float]  # (displacement m, velocity m/s) at drive phase 0: a run
    # started there, with A8's sign of the drive, is on the orbit


@dataclass(frozen=True)
class ExactDiagram:
    motor: MotorParams
    parameter: str  # "excitation" or "frequency"
    fixed: float  # the frequency (Hz) of an excitation diagram, the force (N) of a frequency one
    branches: list[ExactBranch]
    bifurcations: list[ExactBifurcation]
    no_stable_orbit: list[tuple[float, float]]  # ranges, N or Hz
    raw: dg.Diagram

    def _p(self, value: float) -> float:
        m = self.motor
        return m.z_from_force(value) if self.parameter == "excitation" else \
            m.omega_from_hz(value)

    def orbits_at(self, value: float) -> list[ExactOrbit]:
        """Every orbit at one excitation (N) or frequency (Hz), largest amplitude first."""
        out = [_orbit(self, br) for br in self.raw.orbits_at(self._p(value))]
        return sorted(out, key=lambda o: -o.velocity_amplitude)

    def resonance_peaks(self) -> list[tuple[int, float, float]]:
        """(branch, frequency Hz, velocity amplitude m/s) of each local maximum along a
        branch of a frequency diagram."""
        out = []
        for i, br in enumerate(self.branches):
            v = br.velocity_amplitude
            for j in range(1, v.size - 1):
                if v[j] >= v[j - 1] and v[j] > v[j + 1]:
                    out.append((i, float(br.frequency_hz[j]), float(v[j])))
        return out

    def as_dict(self) -> dict:
        return {
            "parameter": self.parameter,
            ("frequency_hz" if self.parameter == "excitation" else "excitation_mN"):
                self.fixed if self.parameter == "excitation" else self.fixed * 1e3,
            "branches": [{
                "family": b.family, "period": b.period,
                "excitation_mN": (b.excitation * 1e3).tolist(),
                "frequency_hz": b.frequency_hz.tolist(),
                "velocity_amplitude_mm_s": (b.velocity_amplitude * 1e3).tolist(),
                "velocity_half_range_mm_s": (b.velocity_half_range * 1e3).tolist(),
                "offset_mm": (b.offset * 1e3).tolist(),
                "stable": b.stable.tolist(), "cross_well": b.cross_well.tolist(),
            } for b in self.branches],
            "bifurcations": [b.as_dict() for b in self.bifurcations],
            "no_stable_periodic_orbit": [list(r) for r in self.no_stable_orbit],
        }


def excitation_diagram(motor: MotorParams, frequency_hz: float, force_max: float,
                       asked=()) -> ExactDiagram:
    """Every branch from 0 to ``force_max`` (N) at one drive frequency; the forces ``asked``
    (N) are starts of their own (analysis.diagram_starts)."""
    raw = dg.compute(Model.of(motor), "level", motor.omega_from_hz(frequency_hz),
                     (0.0, motor.z_from_force(force_max)),
                     asked=[motor.z_from_force(f) for f in asked])
    return _physical(motor, "excitation", frequency_hz, raw)


def frequency_diagram(motor: MotorParams, force: float, f_lo: float, f_hi: float,
                      asked=()) -> ExactDiagram:
    """Every branch from ``f_lo`` to ``f_hi`` (Hz) at one modal force (N); the frequencies
    ``asked`` (Hz) are starts of their own."""
    raw = dg.compute(Model.of(motor), "omega", motor.z_from_force(force),
                     (motor.omega_from_hz(f_lo), motor.omega_from_hz(f_hi)),
                     asked=[motor.omega_from_hz(f) for f in asked])
    return _physical(motor, "frequency", force, raw)


def _hz(motor: MotorParams, omega):
    return np.asarray(omega) * motor.omega0 / (2 * math.pi)


def _physical(motor, parameter, fixed, raw: dg.Diagram) -> ExactDiagram:
    branches = []
    for b in raw.branches:
        if parameter == "excitation":
            force, freq = motor.force_from_z(b.p), np.full(b.p.size, fixed)
        else:
            force, freq = np.full(b.p.size, fixed), _hz(motor, b.p)
        branches.append(ExactBranch(
            b.family, force, freq, motor.velocity_amplitude(b.g1, freq),
            motor.velocity(b.gp_half_range), motor.displacement(b.g0), b.stable, b.cross_well,
            np.abs(b.multipliers).max(axis=1)))
    bifs = []
    for f in raw.bifurcations:
        br, rb = branches[f.branch], raw.branches[f.branch]
        j = int(np.argmin(np.abs(rb.p - f.parameter)))
        if parameter == "excitation":
            force, freq = float(motor.force_from_z(f.parameter)), float(fixed)
        else:
            force, freq = float(fixed), float(_hz(motor, f.parameter))
        v = motor.velocity_amplitude(f.g1, freq)
        bifs.append(ExactBifurcation(f.kind, force, freq, float(v),
                                     f.branch, f.period, f.multipliers,
                                     _jump(br, j) if f.kind == "fold" else "",
                                     (float(motor.displacement(f.state[0])),
                                      float(motor.velocity(f.state[1])))))
    conv = (motor.force_from_z if parameter == "excitation" else lambda w: float(_hz(motor, w)))
    gaps = [(float(conv(a)), float(conv(b))) for a, b in raw.unstable_ranges]
    key = (lambda b: (b.excitation, b.kind)) if parameter == "excitation" else \
        (lambda b: (b.frequency_hz, b.kind))
    return ExactDiagram(motor, parameter, fixed, branches, sorted(bifs, key=key), gaps, raw)


def _jump(br: ExactBranch, j: int) -> str:
    """At a fold, the stable side meets the unstable one: if the stable side is the larger
    response, a sweep past the fold drops (jump-down), otherwise it rises (jump-up)."""
    lo, hi = max(j - 3, 0), min(j + 3, br.stable.size - 1)
    sides = [(br.stable[k], br.velocity_amplitude[k]) for k in (lo, hi)]
    stable = [v for s, v in sides if s]
    unstable = [v for s, v in sides if not s]
    if not stable or not unstable:
        return ""
    return "jump-down" if stable[0] > unstable[0] else "jump-up"


def _orbit(d: ExactDiagram, b: dg.Branch) -> ExactOrbit:
    m = d.motor
    if d.parameter == "excitation":
        force, freq = float(m.force_from_z(b.p[0])), float(d.fixed)
    else:
        force, freq = float(d.fixed), float(_hz(m, b.p[0]))
    mu = b.multipliers[0]
    return ExactOrbit(b.family, force, freq, float(m.velocity_amplitude(b.g1[0], freq)),
                      float(m.velocity(b.gp_half_range[0])), float(m.displacement(b.g0[0])),
                      bool(b.stable[0]), bool(b.cross_well[0]), (complex(mu[0]), complex(mu[1])),
                      (float(m.displacement(b.x[0, 0])), float(m.velocity(b.x[0, 1]))))


@dataclass(frozen=True)
class Paired:
    """An exact orbit and the one-term solution of the same kind nearest to it (if any)."""

    orbit: ExactOrbit | None
    one_term_velocity: float  # m/s, nan if none
    one_term_stable: bool | None

    @property
    def difference(self) -> float:
        """(one-term - exact) / exact."""
        if self.orbit is None or not np.isfinite(self.one_term_velocity):
            return math.nan
        return self.one_term_velocity / self.orbit.velocity_amplitude - 1.0


def pair_with_one_term(motor: MotorParams, frequency_hz: float, force: float,
                       orbits: list[ExactOrbit]) -> list[Paired]:
    """Pair each period-1 exact orbit with the nearest one-term solution of its symmetry (and
    side); the one-term solutions left over are returned with ``orbit=None``: no exact orbit
    is near them, and no one should expect that response."""
    sol = solve(Model.of(motor), motor.z_from_force(force), motor.omega_from_hz(frequency_hz))
    v1 = motor.velocity_amplitude(sol.g1, frequency_hz)
    used = np.zeros(len(sol), bool)
    out = []
    for o in orbits:
        best, err = -1, PAIRING_TOLERANCE
        for i in range(len(sol)):
            same_kind = (sol.kind[i] != ASYMMETRIC) == o.symmetric and (
                o.symmetric or np.sign(sol.g0[i]) == np.sign(o.offset))
            e = abs(v1[i] / max(o.velocity_amplitude, 1e-300) - 1)
            if o.period == 1 and same_kind and not used[i] and e < err:
                best, err = i, e
        if best >= 0:
            used[best] = True
            out.append(Paired(o, float(v1[best]), bool(sol.stable[best])))
        else:
            out.append(Paired(o, math.nan, None))
    out += [Paired(None, float(v1[i]), bool(sol.stable[i])) for i in np.nonzero(~used)[0]]
    return out
