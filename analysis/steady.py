"""The steady-state response of the beam at one drive frequency, from sensor records.

Reports the fundamental-harmonic velocity amplitude (the "amplitude" of harmonic balance),
half the peak-to-peak velocity (what a scope shows; they differ by tens of percent near the
3:1 superharmonic resonance), the mean offset, and whether the response is symmetric and
periodic at the drive frequency at all.

The response is the beam relative to its supports. A lab-frame vibrometer sees base plus beam;
the base motion is then taken out harmonic by harmonic, using the accelerometer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from analysis.harmonics import fit_harmonics

#: Harmonics used to describe a steady state (the 100 Hz analysis filter would keep fewer).
N_HARMONICS = 15
#: The least share of the (low-passed) velocity's power in the drive harmonics that is
#: called periodic.
MIN_HARMONIC_SHARE = 0.95


@dataclass(frozen=True)
class SteadyResponse:
    """Steady-state response, SI units inside; ``as_report`` gives people's units.

    Attributes
    ----------
    velocity_amplitude : float
        Fundamental-harmonic velocity amplitude at the drive frequency, m/s.
    velocity_half_pp : float
        Half the peak-to-peak velocity, m/s.
    offset : float
        Mean displacement of the beam centre relative to the flat beam, m.
    displacement_amplitude : float
        Fundamental-harmonic displacement amplitude, m.
    third_harmonic_ratio : float
        Third-harmonic velocity amplitude over the fundamental.
    symmetric, periodic : bool
    frame : str
        ``"relative"``: beam relative to its supports (what every number here is).
    """

    frequency_hz: float
    velocity_amplitude: float
    velocity_half_pp: float
    offset: float
    displacement_amplitude: float
    third_harmonic_ratio: float
    symmetric: bool
    periodic: bool
    aperiodic_fraction: float
    harmonic_power_share: float = 1.0  # of the low-passed velocity, in the drive harmonics
    frame: str = "relative"

    def as_report(self) -> dict:
        return {
            "frequency_hz": self.frequency_hz,
            "velocity_amplitude_mm_s": self.velocity_amplitude * 1e3,
            "velocity_half_pp_mm_s": self.velocity_half_pp * 1e3,
            "offset_mm": self.offset * 1e3,
            "displacement_amplitude_mm": self.displacement_amplitude * 1e3,
            "third_harmonic_ratio": self.third_harmonic_ratio,
            "symmetric": self.symmetric,
            "periodic": self.periodic,
            "aperiodic_fraction": self.aperiodic_fraction,
            "harmonic_power_share": self.harmonic_power_share,
            "frame": self.frame,
        }


def ac_coupling_response(
    frequency_hz: float | np.ndarray, corner_hz: float | None
) -> complex | np.ndarray:
    """Response of an analog first-order AC coupling, ``j f/f_c / (1 + j f/f_c)``; 1 for a
    DC-coupled channel (``corner_hz`` 0 or None: the limit as the corner goes to 0 Hz), so
    that every caller can divide by it whatever the channel."""
    f = np.asarray(frequency_hz)
    if corner_hz is None or corner_hz <= 0:
        return np.ones(f.shape, complex) if f.ndim else complex(1.0)
    r = 1j * f / corner_hz
    return r / (1.0 + r)


def relative_phasors(acceleration: complex, velocity: complex, frequency_hz: float,
                     ac_coupling_hz: float, lab: bool) -> tuple[complex, complex]:
    """The base acceleration's phasor with its AC coupling undone (``ac_coupling_hz`` 0: DC
    coupled), and the beam velocity's relative to its supports (a lab-frame vibrometer's with
    the base velocity ``A / j omega`` taken out), at one frequency: a controller's form of
    :func:`relative_motion`."""
    a = acceleration / complex(ac_coupling_response(frequency_hz, ac_coupling_hz))
    v = velocity - a / (2j * math.pi * frequency_hz) if lab else velocity
    return a, v


def phase_deg(velocity: complex, acceleration: complex, frequency_hz: float,
              ac_coupling_hz: float) -> float:
    """The velocity fundamental's phase to the base acceleration's, degrees, the
    accelerometer's AC coupling taken out (``ac_coupling_hz`` 0: none)."""
    acceleration = acceleration / ac_coupling_response(frequency_hz, ac_coupling_hz)
    if abs(acceleration) == 0:
        return math.nan
    return float(np.degrees(np.angle(velocity / acceleration)))


def base_acceleration_amplitude(
    accel: np.ndarray,
    sample_rate_hz: float,
    frequency_hz: float,
    *,
    first_index: int = 0,
    ac_coupling_hz: float | None = None,
) -> float:
    """Fundamental amplitude of the base acceleration (m/s^2), the IEPE AC coupling's gain
    at the drive frequency taken out (the excitation a modal force is computed from)."""
    return coupled_out(fit_harmonics(accel, sample_rate_hz, frequency_hz, n_harmonics=3,
                                     first_index=first_index).amplitude,
                       frequency_hz, ac_coupling_hz)


def coupled_out(amplitude: float, frequency_hz: float, ac_coupling_hz: float | None) -> float:
    """An accelerometer's fundamental amplitude with the AC coupling's gain taken out."""
    return amplitude / abs(ac_coupling_response(frequency_hz, ac_coupling_hz))


def base_motion(
    accel: np.ndarray,
    sample_rate_hz: float,
    frequency_hz: float,
    *,
    first_index: int = 0,
    ac_coupling_hz: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Base velocity and displacement (zero mean) from the accelerometer, harmonic by harmonic.

    Exact for a base that moves periodically at the drive frequency. With ``ac_coupling_hz``
    the phase and gain of the IEPE input's AC coupling are taken out first (1.8 degrees at
    16 Hz for a 0.5 Hz corner: worth about 2% of a small response in the lab frame).
    """
    fit = fit_harmonics(
        accel, sample_rate_hz, frequency_hz, n_harmonics=N_HARMONICS, first_index=first_index
    )
    t = (first_index + np.arange(accel.size)) / sample_rate_hz
    return motion_of(base_phasors(fit, ac_coupling_hz), t, frequency_hz)


def base_phasors(fit, ac_coupling_hz: float | None) -> np.ndarray:
    """The base acceleration's harmonic phasors from its fit, the AC coupling taken out."""
    ks = np.arange(1, fit.phasors.size + 1)
    return fit.phasors / ac_coupling_response(ks * fit.frequency_hz, ac_coupling_hz)


def motion_of(phasors: np.ndarray, t: np.ndarray, frequency_hz: float
              ) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and displacement (zero mean) at the times ``t`` (s) of an acceleration with
    these harmonic phasors: harmonic k, ``P_k exp(j k W t)``, integrates to velocity
    ``Im(P_k z^k) / (k W)`` and displacement ``-Re(P_k z^k) / (k W)^2`` with
    ``z = exp(j W t)``, whose powers are made by multiplication (two trigonometric calls a
    sample, not two a harmonic; the rounding grows as k, about 1e-15)."""
    w = 2.0 * math.pi * frequency_hz
    vel = np.zeros(t.size)
    disp = np.zeros(t.size)
    z1 = np.exp(1j * w * t)
    z = z1
    for k, ph_k in enumerate(phasors, start=1):
        c = ph_k * z
        vel += c.imag / (k * w)
        disp -= c.real / (k * w) ** 2
        z = z * z1
    return vel, disp


def relative_motion(
    accel: np.ndarray,
    velocity: np.ndarray,
    displacement: np.ndarray,
    sample_rate_hz: float,
    frequency_hz: float,
    *,
    frame: str,
    first_index: int = 0,
    ac_coupling_hz: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Beam velocity and displacement relative to the supports.

    ``frame`` is the vibrometer's: ``"table"`` (already relative) or ``"lab"`` (the base motion
    from the accelerometer is subtracted).
    """
    if frame == "table":
        return velocity, displacement
    if frame != "lab":
        raise ValueError(f"frame must be 'lab' or 'table', got {frame!r}")
    bv, bd = base_motion(
        accel, sample_rate_hz, frequency_hz, first_index=first_index, ac_coupling_hz=ac_coupling_hz
    )
    return velocity - bv, displacement - bd


def steady_response(
    velocity: np.ndarray,
    displacement: np.ndarray,
    sample_rate_hz: float,
    frequency_hz: float,
    *,
    displacement_reference: float = 0.0,
    first_index: int = 0,
    periodic_tolerance: float = 0.1,
    min_harmonic_share: float = MIN_HARMONIC_SHARE,
) -> SteadyResponse:
    """Describe a steady state from relative velocity and displacement records.

    Parameters
    ----------
    velocity, displacement : ndarray
        Beam-centre motion relative to the supports (m/s, m), a few drive cycles or more.
    displacement_reference : float
        Where the displacement reading was zeroed, relative to the flat beam (m): a fringe
        counter counts from its reset, so the offset is reading + reference.
    periodic_tolerance : float
        Five times the largest change of the amplitude between the record's halves, for a
        periodic verdict.
    min_harmonic_share : float
        The least share of the velocity's power (after the 100 Hz low-pass, which takes out
        the broadband sensor noise but no drive harmonic of interest) in the harmonics of the
        drive, for a periodic verdict: so a response of 0.5 mm/s is judged like one of
        500 mm/s, and only motion that is not periodic at the drive frequency is called so.
    """
    fit_v = fit_harmonics(
        velocity, sample_rate_hz, frequency_hz, n_harmonics=N_HARMONICS, first_index=first_index
    )
    fit_d = fit_harmonics(
        displacement, sample_rate_hz, frequency_hz, n_harmonics=N_HARMONICS,
        first_index=first_index,
    )
    filtered = _lowpassed(velocity, sample_rate_hz)
    fit_f = fit_harmonics(filtered, sample_rate_hz, frequency_hz, n_harmonics=N_HARMONICS,
                          first_index=first_index)
    half = velocity.size // 2
    a1 = fit_harmonics(filtered[:half], sample_rate_hz, frequency_hz, n_harmonics=N_HARMONICS,
                       first_index=first_index).amplitude
    a2 = fit_harmonics(filtered[half:], sample_rate_hz, frequency_hz, n_harmonics=N_HARMONICS,
                       first_index=first_index + half).amplitude
    return steady_verdict(fit_v, fit_d, fit_f, (a1, a2),
                          displacement_reference=displacement_reference,
                          periodic_tolerance=periodic_tolerance,
                          min_harmonic_share=min_harmonic_share)


def steady_verdict(fit_v, fit_d, fit_f, halves: tuple[float, float], *,
                   displacement_reference: float = 0.0, periodic_tolerance: float = 0.1,
                   min_harmonic_share: float = MIN_HARMONIC_SHARE) -> SteadyResponse:
    """The steady response from the fits :func:`steady_response` makes: of the velocity, the
    displacement and the low-passed velocity (each with :data:`N_HARMONICS`), and the
    low-passed velocity's fundamental amplitude over each half of the record (however the
    fits were made: of the whole record, or a piece at a time)."""
    frequency_hz = fit_v.frequency_hz
    a1, a2 = halves
    drift = abs(a1 - a2) / max(a1, a2, 1e-300)
    share = 1.0 - (fit_f.residual_rms / max(fit_f.rms, 1e-300)) ** 2
    aperiodic = 1.0 - share
    periodic = share >= min_harmonic_share and drift < periodic_tolerance / 5
    offset = fit_d.offset + displacement_reference
    symmetric = abs(offset) < 0.1 * fit_d.amplitude
    return SteadyResponse(
        frequency_hz=frequency_hz,
        velocity_amplitude=fit_v.amplitude,
        velocity_half_pp=_half_peak_to_peak(fit_v),
        offset=offset,
        displacement_amplitude=fit_d.amplitude,
        third_harmonic_ratio=fit_v.harmonic_ratio(3),
        symmetric=bool(symmetric),
        periodic=bool(periodic),
        aperiodic_fraction=float(max(aperiodic, drift)),
        harmonic_power_share=float(share),
    )


def _lowpassed(x: np.ndarray, sample_rate_hz: float) -> np.ndarray:
    """The 100 Hz zero-phase low-pass (analysis.filters), where the rate allows it."""
    from analysis.filters import CUTOFF_HZ, zero_phase_lowpass

    if sample_rate_hz <= 2.5 * CUTOFF_HZ or x.size < 64:
        return x
    return zero_phase_lowpass(x, sample_rate_hz)


def _half_peak_to_peak(fit) -> float:
    """Half the peak-to-peak of the fitted periodic waveform (free of the sensor noise)."""
    phase = np.linspace(0.0, 2.0 * math.pi, 2048, endpoint=False)
    wave = np.zeros_like(phase)
    for k, (amp, ph) in enumerate(zip(fit.amplitudes, fit.phases, strict=True), start=1):
        wave += amp * np.cos(k * phase + ph)
    return 0.5 * float(wave.max() - wave.min())
