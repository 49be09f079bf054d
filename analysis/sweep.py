"""Response amplitude against excitation from the time series of a level sweep (Figs 5 and 7).

The records go through the paper's sixth-order 100 Hz low-pass (zero-phase offline) and short
windows; per window the base acceleration gives the excitation as a modal force
(F_m = 2 rho_b A_b L_b A_a / pi), and the vibrometer gives the beam's response relative to its
supports: when the vibrometer sees the lab frame, the base motion computed from the
accelerometer is subtracted harmonic by harmonic first. Windows are split into the up and the
down sweep, jumps between response branches are located, and symmetric and asymmetric
responses are told apart by their offset.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from analysis.filters import zero_phase_lowpass
from analysis.spectral import (
    WindowedSpectrum,
    WindowSpec,
    window_phasors,
    windowed_harmonics,
)
from analysis.steady import ac_coupling_response

#: Eight whole drive cycles per window, half overlapping: 0.5 s at 16 Hz, 0.31 s at 26 Hz.
DEFAULT_WINDOWS = WindowSpec("rect", cycles=8, overlap=0.5)


@dataclass(frozen=True)
class Jump:
    """A jump between response branches, between two steady windows of one direction.

    ``excitation`` is where the response left its branch: the last window on the old branch
    was steady to its end, the first transitional one was not, so the departure lies between
    the two windows' ends; the level is read there (the midpoint, +- ``uncertainty``) from the
    windows' excitation, interpolated in time. The 100 Hz low-pass is zero-phase: it delays
    nothing.
    """

    direction: str
    time_s: float  # the estimated departure
    excitation: float  # N, modal force at the departure
    velocity_before: float  # m/s
    velocity_after: float  # m/s
    uncertainty: float = 0.0  # N, half the bracket


@dataclass(frozen=True)
class Stretch:
    """Consecutive windows of one direction whose response is not periodic at the drive
    frequency (cross-well motion, period doubling, a long transient)."""

    direction: str
    excitation_from: float  # N
    excitation_to: float  # N
    windows: int


@dataclass(frozen=True)
class SweepCurve:
    """One point per window. SI units; ``frame`` says what the response is relative to.

    Attributes
    ----------
    time_s : window centres, s
    excitation : modal force amplitude F_m, N (from the base acceleration's fundamental)
    base_acceleration : fundamental amplitude of the base acceleration, m/s^2
    velocity_amplitude : fundamental-harmonic velocity amplitude of the beam centre, m/s
    velocity_harmonics : (W, H) amplitudes of harmonics 1..H of the relative velocity
    offset : mean displacement relative to the flat beam, m
    displacement_amplitude : fundamental displacement amplitude, m
    direction : "up" or "down" per window
    symmetric : per window
    periodic : per window, the drive's harmonics explain at least 95% of the velocity's power
    frame : "relative" (beam relative to its supports); source_frame: the vibrometer's
    """

    frequency_hz: float
    time_s: np.ndarray
    excitation: np.ndarray
    base_acceleration: np.ndarray
    velocity_amplitude: np.ndarray
    velocity_harmonics: np.ndarray
    offset: np.ndarray
    displacement_amplitude: np.ndarray
    direction: np.ndarray
    symmetric: np.ndarray
    periodic: np.ndarray
    jumps: list[Jump] = field(default_factory=list)
    aperiodic: list[Stretch] = field(default_factory=list)
    frame: str = "relative"
    source_frame: str = "table"

    def __len__(self) -> int:
        return self.time_s.size

    def part(self, direction: str) -> SweepCurve:
        m = self.direction == direction
        return SweepCurve(
            self.frequency_hz, self.time_s[m], self.excitation[m], self.base_acceleration[m],
            self.velocity_amplitude[m], self.velocity_harmonics[m], self.offset[m],
            self.displacement_amplitude[m], self.direction[m], self.symmetric[m],
            self.periodic[m], [j for j in self.jumps if j.direction == direction],
            [s for s in self.aperiodic if s.direction == direction], self.frame,
            self.source_frame,
        )

    def windows(self) -> list[dict]:
        """People's units, one dict per window (what ``rig analyze --json`` prints)."""
        return [
            {
                "time_s": float(t),
                "excitation_mN": float(e * 1e3),
                "velocity_amplitude_mm_s": float(v * 1e3),
                "offset_mm": float(o * 1e3),
                "direction": str(d),
                "symmetric": bool(s),
                "periodic": bool(p),
            }
            for t, e, v, o, d, s, p in zip(
                self.time_s, self.excitation, self.velocity_amplitude, self.offset,
                self.direction, self.symmetric, self.periodic, strict=True,
            )
        ]


def sweep_curve(
    accel: np.ndarray,
    velocity: np.ndarray,
    displacement: np.ndarray,
    sample_rate_hz: float,
    frequency_hz: float,
    participation: float,
    *,
    frame: str = "lab",
    ac_coupling_hz: float | None = None,
    spec: WindowSpec = DEFAULT_WINDOWS,
    n_harmonics: int = 5,
    first_index: int = 0,
    displacement_reference: float = 0.0,
    target: np.ndarray | None = None,
    lowpass: bool = True,
    jump_ratio: float = 1.25,
) -> SweepCurve:
    """The sweep curve of one level sweep at fixed frequency.

    Parameters
    ----------
    accel, velocity, displacement : base acceleration (m/s^2) and vibrometer velocity (m/s)
        and displacement (m), same length, sampled at ``sample_rate_hz``.
    participation : P = 2 rho_b A_b L_b / pi (kg), so that F_m = P A_a.
    frame : the vibrometer's, "lab" or "table".
    ac_coupling_hz : corner of the accelerometer's AC coupling, taken out of its phase.
    target : the planned excitation (any unit) per sample, if known; its slope decides up
        and down. Without it the measured excitation's smoothed slope decides.
    jump_ratio : the least total change of the velocity amplitude across a jump.
    """
    data = np.vstack([accel, velocity, displacement]).astype(np.float64)
    tgt = None if target is None else np.asarray(target, dtype=float)

    def read(c0: int, c1: int):
        return data[:, c0:c1], (None if tgt is None else tgt[c0:c1])

    return sweep_curve_of(read, data.shape[1], sample_rate_hz, frequency_hz, participation,
                          frame=frame, ac_coupling_hz=ac_coupling_hz, spec=spec,
                          n_harmonics=n_harmonics, first_index=first_index,
                          displacement_reference=displacement_reference, lowpass=lowpass,
                          jump_ratio=jump_ratio, by_target=target is not None,
                          piece_windows=1 << 62)


#: Windows per piece in :func:`sweep_curve_of`: 256 windows of 8 cycles at 16 Hz, half
#: overlapping, are 64 s of samples (2 MB a channel at 4096 S/s).
PIECE_WINDOWS = 256
#: The samples each piece is filtered with on either side beyond its windows: the 100 Hz
#: sixth-order low-pass's slowest pole decays as exp(-163 t), so its start-up transient is
#: down by exp(-81) after 2048 samples at 4096 S/s and the pieces join to rounding.
PIECE_MARGIN_S = 0.5


def sweep_curve_of(read, columns: int, sample_rate_hz: float, frequency_hz: float,
                   participation: float, *, frame: str = "lab",
                   ac_coupling_hz: float | None = None, spec: WindowSpec = DEFAULT_WINDOWS,
                   n_harmonics: int = 5, first_index: int = 0,
                   displacement_reference: float = 0.0, lowpass: bool = True,
                   jump_ratio: float = 1.25, by_target: bool = False,
                   piece_windows: int | None = None) -> SweepCurve:
    """:func:`sweep_curve` of records read a piece at a time: ``read(c0, c1)`` gives columns
    [c0, c1) of the ``columns`` as (rows: base acceleration, velocity, displacement; the
    target per column, or None), so that a long sweep is never held whole. The pieces
    are ``piece_windows`` whole windows (default :data:`PIECE_WINDOWS`), filtered with
    ``PIECE_MARGIN_S`` of the samples on either side; the curve equals that of the whole
    records to rounding (tested)."""
    piece_windows = piece_windows or PIECE_WINDOWS
    if frame not in ("lab", "table"):
        raise ValueError(f"frame must be 'lab' or 'table', got {frame!r}")
    n = spec.samples(sample_rate_hz, frequency_hz)
    if columns < n:
        raise ValueError(f"record of {columns} samples is shorter than one window ({n})")
    step = spec.step(n)
    windows = (columns - n) // step + 1
    margin = int(round(PIECE_MARGIN_S * sample_rate_hz))
    parts, slopes = [], []
    for w0 in range(0, windows, piece_windows):
        w1 = min(windows, w0 + piece_windows)
        a, b = w0 * step, (w1 - 1) * step + n
        lo, hi = (max(a - margin, 0), min(b + margin, columns)) if lowpass else (a, b)
        rows, target = read(lo, hi)
        rows = np.asarray(rows, dtype=np.float64)
        if lowpass:
            rows = zero_phase_lowpass(rows, sample_rate_hz)
        part = windowed_harmonics(rows[:, a - lo:b - lo], sample_rate_hz, frequency_hz, spec,
                                  n_harmonics=n_harmonics, first_index=first_index + a)
        parts.append(part)
        if by_target:
            local = part.start - first_index - lo
            slopes.append(target[local + n - 1] - target[local])
    spec_w = WindowedSpectrum.joined(parts)
    r = _responses(spec_w.phasor, spec_w.offset, spec_w.frequency_hz, participation, frame,
                   ac_coupling_hz, displacement_reference)
    excitation, offset, d_amp = r.excitation, r.offset, r.displacement_amplitude
    symmetric = np.abs(offset) < 0.1 * d_amp
    # the lab-frame velocity is periodic exactly when the beam's is (the base is a sine)
    periodic = spec_w.explained[1] >= 0.95
    direction = _directions(excitation, np.concatenate(slopes) if by_target else None)
    curve = SweepCurve(
        frequency_hz=frequency_hz,
        time_s=spec_w.centre_s,
        excitation=excitation,
        base_acceleration=r.base_acceleration,
        velocity_amplitude=r.velocity_amplitude,
        velocity_harmonics=r.velocity_harmonics,
        offset=offset,
        displacement_amplitude=d_amp,
        direction=direction,
        symmetric=symmetric,
        periodic=periodic,
        frame="relative",
        source_frame=frame,
    )
    return _with_jumps(curve, jump_ratio, spec_w.window_samples / sample_rate_hz)


class WindowResponse(NamedTuple):
    """Per window (arrays over windows): the excitation F_m = P A_a (N), the base
    acceleration amplitude (m/s^2), the beam's velocity amplitude relative to its supports
    and that of each harmonic 1..H (m/s), its displacement amplitude and its offset (m)."""

    excitation: np.ndarray
    base_acceleration: np.ndarray
    velocity_amplitude: np.ndarray
    velocity_harmonics: np.ndarray
    displacement_amplitude: np.ndarray
    offset: np.ndarray


def window_response(data: np.ndarray, sample_rate_hz: float, frequency_hz: float,
                    participation: float, *, frame: str = "lab",
                    ac_coupling_hz: float | None = None, n_harmonics: int = 5,
                    first_index: int = 0,
                    displacement_reference: float = 0.0) -> WindowResponse:
    """The response in the one window of ``DEFAULT_WINDOWS`` that the records ``data`` (rows:
    base acceleration, velocity, displacement) fill (their last whole window when longer),
    unfiltered, as :func:`sweep_curve` measures each of its windows: what the live view shows
    while a sweep runs (no directions and no jumps, which need the whole sweep)."""
    if frame not in ("lab", "table"):
        raise ValueError(f"frame must be 'lab' or 'table', got {frame!r}")
    data = np.asarray(data, dtype=np.float64)
    n = DEFAULT_WINDOWS.samples(sample_rate_hz, frequency_hz)
    phasor, offset = window_phasors(data[:, -n:], sample_rate_hz, frequency_hz,
                                    DEFAULT_WINDOWS, n_harmonics=n_harmonics,
                                    first_index=first_index + data.shape[1] - n)
    return _responses(phasor[:, None, :], offset[:, None], frequency_hz, participation, frame,
                      ac_coupling_hz, displacement_reference)


def _responses(ph, offset, f, participation, frame, ac_coupling_hz, displacement_reference):
    """The response in each window (accelerometer, velocity, displacement: their harmonics'
    complex amplitudes ``ph`` (3, W, H) and offsets (3, W) at the drive frequency ``f``):
    the base motion subtracted harmonic by harmonic where the vibrometer sees the lab."""
    h = ph.shape[2]
    acc = ph[0] / ac_coupling_response(np.arange(1, h + 1) * f, ac_coupling_hz)
    vel = ph[1]
    disp = ph[2]
    if frame == "lab":
        w = 2.0 * math.pi * f * np.arange(1, h + 1)
        vel = vel - acc / (1j * w)
        disp = disp + acc / w**2
    base_amp = np.abs(acc[:, 0])
    return WindowResponse(excitation=participation * base_amp, base_acceleration=base_amp,
                          velocity_amplitude=np.abs(vel[:, 0]), velocity_harmonics=np.abs(vel),
                          displacement_amplitude=np.abs(disp[:, 0]),
                          offset=offset[2] + displacement_reference)


def _directions(excitation: np.ndarray, slope: np.ndarray | None) -> np.ndarray:
    """Up or down per window: the planned target's change across the window where it is
    known, else the measured excitation's smoothed slope."""
    if slope is None and excitation.size < 3:
        slope = np.zeros(excitation.size)
    elif slope is None:
        k = max(3, min(31, excitation.size // 20 * 2 + 1))
        pad = np.pad(excitation, k // 2, mode="edge")
        smooth = np.convolve(pad, np.ones(k) / k, mode="valid")
        slope = np.gradient(smooth)
    # windows at a turning point take the direction of their neighbours
    dirs = np.where(slope >= 0, "up", "down").astype(object)
    return dirs


#: A transitional run whose non-periodic windows last longer than this (their count times the
#: windows' spacing) is an irregular stretch, never a jump: the transient of a jump decays in a
#: fraction of a second (the beam's decay time is 0.17 s) plus the slow passage past the fold.
MAX_JUMP_TRANSIENT_S = 2.0


def transitional(curve: SweepCurve) -> np.ndarray:
    """Per window: not a steady state (see :func:`_with_jumps`): not periodic at the drive
    frequency, or on a step where the response changes much faster than the excitation."""
    v, f, d = curve.velocity_amplitude, curve.excitation, curve.direction
    floor = 0.02 * float(np.max(v)) if v.size else 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        dlv = np.abs(np.diff(np.log(np.maximum(v, 1e-300))))
        dlf = np.abs(np.diff(np.log(np.maximum(f, 1e-300))))
    fast = (dlv > 3.0 * dlf + 0.02) & (np.maximum(v[1:], v[:-1]) > floor) & (d[1:] == d[:-1])
    trans = ~curve.periodic & (v > floor)
    trans[:-1] |= fast
    trans[1:] |= fast
    return trans


def _with_jumps(curve: SweepCurve, ratio: float, window_s: float = 0.0) -> SweepCurve:
    """Locate jumps and irregular stretches.

    A window is transitional when its response is not periodic at the drive frequency or it
    sits on a step where the response changes much faster than the excitation
    (|d ln v| > 3 |d ln F|: no steady branch away from a fold does that). A run of transitional
    windows of one direction, with a steady periodic window on each side and within 5% of the
    sweep's excitation range, is a jump when the amplitude differs across it by more than
    ``ratio`` (the transient between may last a few windows and be irregular, for at most
    ``MAX_JUMP_TRANSIENT_S``). A run of three or more non-periodic windows that
    is not a jump is reported as an irregular stretch: its amplitudes are not steady states.
    """
    v = curve.velocity_amplitude
    f = curve.excitation
    d = curve.direction
    per = curve.periodic
    span = float(np.ptp(f)) if f.size else 0.0
    trans = transitional(curve)
    spacing = float(np.median(np.diff(curve.time_s))) if v.size > 1 else 0.0
    jumps, stretches = [], []
    i = 0
    while i < v.size:
        if not trans[i]:
            i += 1
            continue
        j = i
        while j + 1 < v.size and trans[j + 1] and d[j + 1] == d[i]:
            j += 1
        before, after = i - 1, j + 1
        bounded = (before >= 0 and after < v.size and d[before] == d[i] == d[after]
                   and per[before] and per[after])
        a, b = (v[before], v[after]) if bounded else (v[i], v[j])
        # a jump is quick in excitation; a long irregular stretch is not a jump
        quick = bounded and abs(f[after] - f[before]) <= 0.05 * span
        irregular = np.count_nonzero(~per[i:j + 1]) * spacing > MAX_JUMP_TRANSIENT_S
        if quick and not irregular and max(a, b) > ratio * max(min(a, b), 1e-300):
            t = curve.time_s
            lo, hi = t[before] + window_s / 2, t[i] + window_s / 2  # the two windows' ends
            t_dep = 0.5 * (lo + hi)
            if before >= 3:  # the old branch's excitation ramp, past its last window
                run = slice(before - 3, before + 1)
                slope = np.polyfit(t[run], f[run], 1)[0]
                level = float(f[before] + slope * (t_dep - t[before]))
                unc = abs(slope) * 0.5 * (hi - lo)
            else:
                level, unc = float(f[before]), 0.0
            jumps.append(Jump(direction=str(d[i]), time_s=float(t_dep), excitation=level,
                              velocity_before=float(a), velocity_after=float(b),
                              uncertainty=float(unc)))
        elif np.count_nonzero(~per[i:j + 1]) >= 3:
            stretches.append(Stretch(str(d[i]), float(f[i]), float(f[j]),
                                     int(np.count_nonzero(~per[i:j + 1]))))
        i = j + 1
    return SweepCurve(**{**curve.__dict__, "jumps": jumps, "aperiodic": stretches})
