"""The closed-loop random controller: pure, no I/O. It shapes a Gaussian drive so that the
base acceleration's PSD follows a reference profile (:class:`analysis.psd.Profile`), as
commercial random-vibration controllers do (IEC 60068-2-64 is the usual reference).

Synthesis (time-domain randomisation): every ``N / 2`` samples a new frame of ``N`` samples is
made from the drive's amplitude spectrum with independent uniform random phases (an inverse
real FFT), multiplied by a sine window and overlap-added by half; the squares of two
half-overlapping sine windows sum to one, so the sum of independent frames is stationary with
the frame's variance, and frames join without steps. The drive is then clipped at
``clip_sigma`` times its rms (sigma clipping), which bounds its crest factor.

Measurement: Hann-windowed periodograms of the control channel over frames of ``N`` samples,
overlapping by half, exponentially averaged (``averages`` frames: about ``2 averages``
degrees of freedom). The commanded drive PSD of the same frames (each input frame paired with
the drive frame synthesised nearest its centre, ``latency`` samples earlier) is averaged the
same way, so their ratio is the plant's ``|H(f)|^2`` with no lag between the two, whatever the
level did in between.

Equalisation: each update the drive PSD moves towards ``reference / |H|^2``, geometrically by
``correction`` of the way, at most ``max_step_db`` per update; the specimen's reaction on the
shaker (the beam's resonance, its jumps) changes ``|H|`` and the drive follows. The drive's
rms is clamped so that its clipped peak stays within the drive limit (a second line: the
safety monitor checks every block); then the controller says it is saturated.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from analysis.psd import Profile


@dataclass(frozen=True)
class RandomSettings:
    """Tuning of the random controller (SI units).

    Attributes
    ----------
    profile : the reference PSD at full level, (m/s^2)^2/Hz
    nfft : frame length, samples (the line spacing is ``rate / nfft``)
    drive_limit_v : the clipped drive's peak never exceeds this, V
    clip_sigma : the drive is clipped at this many times its rms
    averages : frames in the exponential average of the measurement
    correction : share of the way to the equalised drive taken per update (0, 1]
    max_step_db : the largest change of a line's drive per update, dB
    seed : the random phases' generator seed
    """

    profile: Profile
    nfft: int
    drive_limit_v: float
    clip_sigma: float = 3.0
    averages: int = 16
    correction: float = 0.5
    max_step_db: float = 3.0
    seed: int = 0


@dataclass(frozen=True)
class RandomUpdate:
    """What one measurement update says (for the log, the console and the checks)."""

    index: int  # input sample index just after the frame
    frames: int  # frames averaged so far
    settled: int  # frames measured since the last change of level
    target_rms: float  # m/s^2, the reference over the band at the current level
    measured_rms: float  # m/s^2, the control channel's estimate over the band
    drive_rms: float  # V, commanded (before clipping)
    deviation_db: np.ndarray  # per band line: estimate against reference, dB
    saturated: bool

    @property
    def rms_error_db(self) -> float:
        if not (self.target_rms > 0 and self.measured_rms > 0):
            return math.nan
        return 20 * math.log10(self.measured_rms / self.target_rms)


class RandomController:
    """See the module docstring. ``prior_gain``: |drive-to-acceleration gain| (m/s^2 per V)
    against frequency before any measurement (the rig file's shaker model)."""

    def __init__(self, rate: float, settings: RandomSettings, latency_samples: int,
                 prior_gain) -> None:
        self.rate = rate
        self.settings = settings
        self.latency = latency_samples
        n = self.nfft = settings.nfft
        self.df = rate / n
        f = np.fft.rfftfreq(n, 1.0 / rate)
        lo, hi = settings.profile.band
        self.band = (f >= lo) & (f <= hi)
        if not self.band.any():
            raise ValueError(f"no line of {self.df:.3g} Hz spacing in the band {lo:g}-{hi:g} Hz")
        self.frequencies = f
        self.reference = settings.profile(f)  # at full level
        gain = np.array([prior_gain(x) if b else 1.0 for x, b in zip(f, self.band,
                                                                      strict=True)])
        self.drive_psd = np.where(self.band, self.reference / gain ** 2, 0.0)  # V^2/Hz, full
        self.level = 1.0  # amplitude factor of the reference (0 dB)
        self.saturated = False
        self._rng = np.random.default_rng(settings.seed)
        k = np.arange(n)
        self._synth_window = np.sin(np.pi * (k + 0.5) / n)
        self._tail = np.zeros(n // 2)
        self._pending = np.zeros(0)
        self._next_synth = 0  # drive index of the next synthesised frame's first sample
        self._snapshots: deque = deque()  # (centre drive index, commanded PSD) per frame
        self._hann = 0.5 - 0.5 * np.cos(2 * np.pi * k / n)  # periodic, as scipy's Welch
        self._hann_power = float(np.sum(self._hann ** 2))
        self._inputs = np.zeros(0)
        self._inputs_start = 0  # input index of self._inputs[0]
        self._measured: np.ndarray | None = None  # averaged control PSD
        self._commanded: np.ndarray | None = None  # averaged commanded drive PSD
        self.frames = 0
        self.settled = 0  # frames measured since the last change of level

    # ---- drive ---------------------------------------------------------------------------

    @property
    def drive_rms(self) -> float:
        """The commanded drive's rms (V) at the current level, before clipping."""
        return self.level * math.sqrt(float(np.sum(self.drive_psd)) * self.df)

    @property
    def peak(self) -> float:
        """The clipped drive's peak (V): the clip level."""
        return self.settings.clip_sigma * self.drive_rms

    def set_level(self, db: float) -> None:
        """Play the reference ``db`` decibels (of PSD: 10 log10) from its full level. The
        averages are scaled by the same factor (the drive scales so, and with it a linear
        plant's response), so the estimate is about right at once; :attr:`settled` counts the
        frames since."""
        level = 10 ** (db / 20)
        if self._measured is not None and level != self.level:
            r = (level / self.level) ** 2
            self._measured = self._measured * r
            self._commanded = self._commanded * r
        self.level = level
        self.settled = 0
        self._limit()

    def next(self, n: int) -> np.ndarray:
        """The next ``n`` drive samples (V)."""
        while self._pending.size < n:
            self._pending = np.concatenate([self._pending, self._frame()])
        out, self._pending = self._pending[:n], self._pending[n:]
        return out

    def _frame(self) -> np.ndarray:
        """N / 2 more samples: one new frame overlap-added to the tail of the last."""
        n, half = self.nfft, self.nfft // 2
        amp = self.level * np.sqrt(2.0 * self.drive_psd * self.df)
        phase = self._rng.uniform(0.0, 2 * np.pi, amp.size)
        x = np.fft.irfft(0.5 * n * amp * np.exp(1j * phase), n) * self._synth_window
        out = self._tail + x[:half]
        self._tail = x[half:].copy()
        clip = self.peak
        np.clip(out, -clip, clip, out=out)
        centre = self._next_synth + half
        self._snapshots.append((centre, self.level ** 2 * self.drive_psd.copy()))
        self._next_synth += half
        while len(self._snapshots) > 64:
            self._snapshots.popleft()
        return out

    def _limit(self) -> None:
        """Scale the drive down so that its clipped peak stays within the drive limit."""
        limit = self.settings.drive_limit_v
        self.saturated = self.peak > limit
        if self.saturated:
            self.drive_psd *= (limit / self.peak) ** 2

    # ---- measurement and equalisation ----------------------------------------------------

    def measure(self, x: np.ndarray, first_index: int, *, equalise: bool) -> list[RandomUpdate]:
        """Take control-channel samples (from input index ``first_index``); one update per
        completed frame. ``equalise``: correct the drive (off during fades)."""
        if self._inputs.size == 0:
            self._inputs_start = first_index
        elif first_index != self._inputs_start + self._inputs.size:  # a gap: start afresh
            self._inputs = np.zeros(0)
            self._inputs_start = first_index
        self._inputs = np.concatenate([self._inputs, np.asarray(x, dtype=float)])
        n, half = self.nfft, self.nfft // 2
        out = []
        while self._inputs.size >= n:
            frame = self._inputs[:n]
            out.append(self._update(frame, self._inputs_start + n, equalise))
            self._inputs = self._inputs[half:]
            self._inputs_start += half
        return out

    def restart_average(self) -> None:
        """Forget the averages (after a gap in the inputs)."""
        self._measured = self._commanded = None
        self.frames = self.settled = 0

    def _commanded_for(self, end_index: int) -> np.ndarray | None:
        """The commanded drive PSD of the frame nearest the input frame ending at
        ``end_index`` (its drive was ``latency`` samples earlier)."""
        centre = end_index - self.nfft // 2 - self.latency
        best = None
        for c, psd in self._snapshots:
            if best is None or abs(c - centre) < abs(best[0] - centre):
                best = (c, psd)
        return None if best is None else best[1]

    def _update(self, frame: np.ndarray, end_index: int, equalise: bool) -> RandomUpdate:
        s = self.settings
        spec = np.fft.rfft(self._hann * (frame - frame.mean()))
        p = 2.0 * np.abs(spec) ** 2 / (self.rate * self._hann_power)
        cmd = self._commanded_for(end_index)
        if self._measured is None or cmd is None:
            self._measured = p
            self._commanded = cmd if cmd is not None else self.level ** 2 * self.drive_psd
            self.frames = 1
        else:
            self.frames += 1
            beta = 1.0 / min(self.frames, s.averages)  # a plain mean until the average fills
            self._measured = self._measured + beta * (p - self._measured)
            self._commanded = self._commanded + beta * (cmd - self._commanded)
        self.settled += 1
        band = self.band
        target = self.level ** 2 * self.reference
        est = self._measured
        if equalise and self.frames >= 2:
            with np.errstate(divide="ignore", invalid="ignore"):
                h2 = np.where(band & (self._commanded > 0), est / self._commanded, np.nan)
                want = target / h2 / self.level ** 2  # full-level drive PSD wanted
            ok = band & np.isfinite(want) & (want > 0)
            step = np.ones_like(want)
            step[ok] = (want[ok] / self.drive_psd[ok]) ** s.correction
            lim = 10 ** (s.max_step_db / 10)
            self.drive_psd[ok] *= np.clip(step[ok], 1 / lim, lim)
            self._limit()
        with np.errstate(divide="ignore", invalid="ignore"):
            dev = 10 * np.log10(est[band] / target[band])
        return RandomUpdate(
            index=end_index, frames=self.frames, settled=self.settled,
            target_rms=math.sqrt(float(np.sum(target[band])) * self.df),
            measured_rms=math.sqrt(float(np.sum(est[band])) * self.df),
            drive_rms=self.drive_rms, deviation_db=dev, saturated=self.saturated)
