"""Short FFT windows at the drive frequency, and a streaming tracking estimator.

Each window's amplitude and phase at the drive frequency and its harmonics are its discrete
Fourier transform evaluated at exactly those frequencies (the FFT "zoomed" onto the drive), so
there is no scalloping loss whether or not the drive falls on an FFT bin, as at 4266.67 S/s.
Amplitudes are scaled by the window's coherent gain (sum of the weights), so every window type
reads the amplitude of a sine directly.

Window types and what they need: ``rect`` over a whole number of drive cycles (the exact
choice for a steady periodic signal: harmonics and offset fall on zeros of its response),
``hann`` (4 cycles or more), ``flattop`` (8 cycles or more: its main lobe is wide).

Phases refer to the run's clock: t = index / rate from the run's start, ``x ~ offset +
sum_k A_k cos(k W t + phi_k)``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

WINDOW_KINDS = ("rect", "hann", "flattop")
MIN_CYCLES = {"rect": 1.0, "hann": 4.0, "flattop": 8.0}


@dataclass(frozen=True)
class WindowSpec:
    """How a record is cut into short windows.

    Give the length as ``cycles`` of the drive or as ``seconds``; ``overlap`` is the fraction
    of a window shared with the next (0 to 0.9).
    """

    kind: str = "rect"
    cycles: float | None = 8.0
    seconds: float | None = None
    overlap: float = 0.5

    def __post_init__(self) -> None:
        if self.kind not in WINDOW_KINDS:
            raise ValueError(f"window kind must be one of {WINDOW_KINDS}, got {self.kind!r}")
        if (self.cycles is None) == (self.seconds is None):
            raise ValueError("give the window length as cycles or as seconds, not both")
        if not 0.0 <= self.overlap <= 0.9:
            raise ValueError(f"overlap must be within 0..0.9, got {self.overlap!r}")

    def samples(self, sample_rate_hz: float, frequency_hz: float) -> int:
        """Window length in samples (a whole number of cycles, rounded to the sample)."""
        if self.cycles is not None:
            cycles = self.cycles
            if self.kind == "rect" and abs(cycles - round(cycles)) > 1e-9:
                raise ValueError("a rectangular window must span a whole number of cycles")
        else:
            cycles = self.seconds * frequency_hz
        if cycles < MIN_CYCLES[self.kind]:
            raise ValueError(
                f"a {self.kind} window needs at least {MIN_CYCLES[self.kind]:g} drive cycles, "
                f"got {cycles:g}"
            )
        n = round(cycles * sample_rate_hz / frequency_hz)
        if n < 4:
            raise ValueError(f"window of {n} samples is too short")
        return n

    def step(self, n: int) -> int:
        return max(1, round(n * (1.0 - self.overlap)))


def window_weights(kind: str, n: int) -> np.ndarray:
    if kind == "rect":
        return np.ones(n)
    from scipy import signal  # the tapered windows of the analysis (a run uses "rect")

    return signal.get_window(kind, n, fftbins=False)


@dataclass(frozen=True)
class WindowedSpectrum:
    """Per-window results for one or more channels.

    Attributes
    ----------
    start : (W,) first sample index of each window (run's clock)
    centre_s : (W,) centre time of each window, s
    amplitude, phase : (C, W, H) at harmonics 1..H of the drive
    offset : (C, W) weighted mean of each window
    power : (C, W) weighted mean square about the offset (what the harmonics must explain)
    """

    frequency_hz: float
    sample_rate_hz: float
    window_samples: int
    start: np.ndarray
    centre_s: np.ndarray
    amplitude: np.ndarray
    phase: np.ndarray
    offset: np.ndarray
    power: np.ndarray

    @property
    def phasor(self) -> np.ndarray:
        return self.amplitude * np.exp(1j * self.phase)

    @classmethod
    def joined(cls, parts: list[WindowedSpectrum]) -> WindowedSpectrum:
        """The windows of consecutive pieces of one record, as one (same drive and window)."""
        if len(parts) == 1:
            return parts[0]
        p = parts[0]
        return cls(p.frequency_hz, p.sample_rate_hz, p.window_samples,
                   *(np.concatenate([getattr(q, k) for q in parts],
                                    axis=0 if k in ("start", "centre_s") else 1)
                     for k in ("start", "centre_s", "amplitude", "phase", "offset", "power")))

    @property
    def explained(self) -> np.ndarray:
        """(C, W) share of each window's power in the drive's harmonics: about 1 for a
        response periodic at the drive frequency, well below for cross-well chaos,
        subharmonics or transients."""
        harm = 0.5 * np.sum(self.amplitude**2, axis=2)
        return harm / np.maximum(self.power, 1e-300)


def windowed_harmonics(
    x: np.ndarray,
    sample_rate_hz: float,
    frequency_hz: float,
    spec: WindowSpec = WindowSpec(),
    *,
    n_harmonics: int = 3,
    first_index: int = 0,
) -> WindowedSpectrum:
    """Amplitude, phase and offset of every short window of ``x`` (shape (n,) or (C, n))."""
    data = np.atleast_2d(np.asarray(x, dtype=np.float64))
    total = data.shape[1]
    n, theta, w, basis = _window(data, sample_rate_hz, frequency_hz, spec, n_harmonics)
    step = spec.step(n)
    gain = w.sum()
    h = n_harmonics
    k = np.arange(1, h + 1)
    starts = np.arange(0, total - n + 1, step)
    views = np.lib.stride_tricks.sliding_window_view(data, n, axis=1)[:, starts, :]
    prod = views @ basis  # (C, W, 2H + 1): one product for cosines, sines and the mean
    re, im = prod[..., :h], prod[..., h:2 * h]
    # X_k = sum x_n w_n e^{-j k theta (i0 + n)}: rotate each window to the run's clock
    i0 = first_index + starts
    rot = np.exp(-1j * np.outer(i0, k) * theta)  # (W, H)
    ph = (re - 1j * im) * rot[None, :, :]
    amp = 2.0 * np.abs(ph) / gain
    phase = np.angle(ph)
    offset = prod[..., 2 * h] / gain
    power = (views**2) @ w / gain - offset**2
    centre = (i0 + (n - 1) / 2.0) / sample_rate_hz
    return WindowedSpectrum(frequency_hz, sample_rate_hz, n, i0, centre, amp, phase, offset,
                            power)


def window_phasors(
    x: np.ndarray,
    sample_rate_hz: float,
    frequency_hz: float,
    spec: WindowSpec = WindowSpec(),
    *,
    n_harmonics: int = 3,
    first_index: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """The first window of ``x`` (shape (C, n)) alone: its harmonics as complex amplitudes
    ``A_k e^{j phi_k}`` (C, H) and its offsets (C,), what :func:`windowed_harmonics` gives as
    its first window's ``phasor`` and ``offset`` (to rounding), without the polar form and
    the power that the live response does not use."""
    data = np.asarray(x, dtype=np.float64)
    if data.ndim != 2:
        raise ValueError(f"records of shape {data.shape}: one window needs (C, n)")
    n, theta, w, basis = _window(data, sample_rate_hz, frequency_hz, spec, n_harmonics)
    h = n_harmonics
    prod = data[:, :n] @ basis  # (C, 2H + 1)
    rot = np.exp(-1j * (first_index * np.arange(1, h + 1)) * theta)  # to the run's clock
    gain = w.sum()
    return (prod[:, :h] - 1j * prod[:, h:2 * h]) * (rot * (2.0 / gain)), prod[:, 2 * h] / gain


def _window(data, sample_rate_hz, frequency_hz, spec, n_harmonics):
    """A window's length ``n`` (checked against the records ``data``), the drive's angle a
    sample, the weights and the harmonic basis."""
    n = spec.samples(sample_rate_hz, frequency_hz)
    if data.shape[1] < n:
        raise ValueError(f"record of {data.shape[1]} samples is shorter than one window ({n})")
    if n_harmonics * frequency_hz >= sample_rate_hz / 2:
        raise ValueError("a harmonic lies at or above the Nyquist frequency")
    theta = 2.0 * math.pi * frequency_hz / sample_rate_hz
    return n, theta, *_basis(spec.kind, n, n_harmonics, theta)


@functools.lru_cache(maxsize=64)
def _basis(kind: str, n: int, n_harmonics: int, theta: float):
    """The window ``w`` and the (n, 2H + 1) products ``w cos(k theta i)``, ``w sin(k theta
    i)`` (k = 1..H) and ``w`` itself, read-only: the live response asks for the same ones
    every window of a segment (they were two thirds of its time)."""
    w = window_weights(kind, n)
    arg = np.outer(np.arange(1, n_harmonics + 1), np.arange(n)) * theta  # (H, n)
    rows = np.vstack([w * np.cos(arg), w * np.sin(arg), w])  # (2H + 1, n), contiguous
    for a in (w, rows):
        a.flags.writeable = False
    # its transpose: BLAS multiplies one record by it in half the time of a contiguous
    # (n, 2H + 1) copy, and many windows in the same time, to the same bits
    return w, rows.T


def amplitude_spectrum(x: np.ndarray, sample_rate_hz: float, kind: str = "hann"):
    """One-sided amplitude spectrum of one record (for looking at harmonics and noise)."""
    x = np.asarray(x, dtype=np.float64)
    w = window_weights(kind, x.size)
    spec = np.fft.rfft((x - x.mean()) * w)
    return np.fft.rfftfreq(x.size, 1.0 / sample_rate_hz), 2.0 * np.abs(spec) / w.sum()


class Tracker:
    """Streaming estimate of amplitude and phase at the drive frequency, block by block.

    A tracking filter for the controller: over the latest ``cycles`` whole drive cycles it
    evaluates the DFT at the drive frequency (rectangular window over whole cycles, so the
    harmonics and the offset are rejected). The reference phase comes from the sample index,
    so each update costs two dot products whatever the run's length.

    Parameters
    ----------
    sample_rate_hz, frequency_hz : the actual rate and the drive frequency
    cycles : window length in drive cycles (the loop's measurement delay is half of it)
    """

    def __init__(self, sample_rate_hz: float, frequency_hz: float, cycles: int = 4) -> None:
        if cycles < 1:
            raise ValueError("cycles must be >= 1")
        self.sample_rate_hz = sample_rate_hz
        self.frequency_hz = frequency_hz
        self.n = max(4, round(cycles * sample_rate_hz / frequency_hz))
        self._theta = 2.0 * math.pi * frequency_hz / sample_rate_hz
        n = np.arange(self.n)
        self._cos = np.cos(self._theta * n)
        self._sin = np.sin(self._theta * n)
        self._buf = np.zeros(self.n)
        self._filled = 0
        self._end = 0  # sample index just past the newest sample in the buffer
        self.amplitude = 0.0
        self.phase = 0.0
        self.offset = 0.0

    @property
    def ready(self) -> bool:
        """True once a whole window of samples has been seen."""
        return self._filled >= self.n

    def update(self, block: np.ndarray, first_index: int) -> float:
        """Take the next samples (index of the first one given); return the amplitude."""
        b = np.asarray(block, dtype=np.float64)
        m = b.size
        if m >= self.n:
            self._buf[:] = b[-self.n :]
        else:
            self._buf[:-m] = self._buf[m:]
            self._buf[-m:] = b
        self._filled = min(self.n, self._filled + m)
        self._end = first_index + m
        i0 = self._end - self.n
        re = float(self._buf @ self._cos)
        im = float(self._buf @ self._sin)
        cycles = i0 * self.frequency_hz / self.sample_rate_hz
        ang = 2.0 * math.pi * (cycles - math.floor(cycles))
        rot = complex(math.cos(ang), -math.sin(ang))
        ph = complex(re, -im) * rot
        self.amplitude = 2.0 * abs(ph) / self.n
        self.phase = math.atan2(ph.imag, ph.real)
        self.offset = float(self._buf.sum()) / self.n  # np.mean to the bit, 2 us sooner
        return self.amplitude
