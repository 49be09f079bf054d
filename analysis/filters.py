"""The paper's sixth-order 100 Hz low-pass IIR (Butterworth, second-order sections).

Two forms of one design: a streaming filter that carries its state across blocks (the same
output as filtering the whole record at once) for live use, and a zero-phase forward-backward
filter for offline reanalysis, where the phase of the response matters.

The streaming filter runs scipy's recurrence (direct form II transposed, scipy's state layout)
in a compiled loop: ``scipy.signal.sosfilt`` spends about 70 us a call checking and moving
axes for about 5 us of arithmetic on a block of 4 x 256 samples, and the log filters every
block (the plotted ``/signals``). It is tested against ``sosfilt`` of the whole record.

The design is the textbook one, written out in numpy (:func:`lowpass_sos`: the analogue
Butterworth poles, pre-warped, through the bilinear transform, paired into sections), so that a
run, which filters from its first block, does not import ``scipy.signal`` (1.3 s of start-up);
it is tested against ``scipy.signal.butter``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba
import numpy as np

ORDER = 6
CUTOFF_HZ = 100.0


def lowpass_sos(sample_rate_hz: float, *, order: int = ORDER, cutoff_hz: float = CUTOFF_HZ):
    """Second-order sections of the Butterworth low-pass (-3 dB at ``cutoff_hz``)."""
    if not 0 < cutoff_hz < sample_rate_hz / 2:
        raise ValueError(f"cut-off {cutoff_hz:g} Hz must be below Nyquist ({sample_rate_hz / 2:g})")
    fs = float(sample_rate_hz)
    warped = 2.0 * fs * math.tan(math.pi * cutoff_hz / fs)  # the analogue cut-off, pre-warped
    k = np.arange(order)
    analogue = warped * np.exp(1j * math.pi * (2 * k + order + 1) / (2 * order))
    poles = (1 + analogue / (2 * fs)) / (1 - analogue / (2 * fs))  # bilinear transform
    pairs = sorted((p for p in poles if p.imag > 1e-12), key=abs)  # unit circle's nearest last
    sections = []
    if order % 2:  # the real pole: a first-order section, zero at z = -1
        r = float(poles[np.argmin(np.abs(poles.imag))].real)
        sections.append([(1 - r) / 2, (1 - r) / 2, 0.0, 1.0, -r, 0.0])
    for p in pairs:  # each a conjugate pair, double zero at z = -1, unit gain at DC
        a1, a2 = -2.0 * p.real, abs(p) ** 2
        g = (1.0 + a1 + a2) / 4.0
        sections.append([g, 2.0 * g, g, 1.0, a1, a2])
    return np.array(sections)


@dataclass
class StreamingLowpass:
    """Block-by-block low-pass of a (channels, n) stream with explicit state.

    ``filter(block)`` over consecutive blocks equals ``scipy.signal.sosfilt`` of the whole
    record (to rounding), whatever the block sizes.
    """

    sample_rate_hz: float
    channels: int = 1
    order: int = ORDER
    cutoff_hz: float = CUTOFF_HZ
    sos: np.ndarray = field(init=False)
    state: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.sos = lowpass_sos(self.sample_rate_hz, order=self.order, cutoff_hz=self.cutoff_hz)
        self.state = np.zeros((self.sos.shape[0], self.channels, 2))
        # the compiled loop is loaded (or compiled) now: a live run's first block must not
        # wait for it
        _sosfilt_rows(self.sos, np.zeros((self.channels, 1)), self.state.copy())

    def filter(self, block: np.ndarray) -> np.ndarray:
        x = np.atleast_2d(block)
        if x.shape[0] != self.channels:
            raise ValueError(f"expected {self.channels} channels, got {x.shape[0]}")
        y = np.array(x, dtype=np.float64)  # filtered in place
        _sosfilt_rows(self.sos, y, self.state)
        return y if np.ndim(block) == 2 else y[0]

    def reset(self) -> None:
        self.state[...] = 0.0


@numba.njit(cache=True)
def _sosfilt_rows(sos, y, state):  # pragma: no cover - compiled
    """Filter each row of ``y`` in place through the sections ``sos`` (S, 6), carrying
    ``state`` (S, rows, 2) as ``scipy.signal.sosfilt``'s ``zi`` along the last axis. The rows
    advance together: independent recurrences side by side."""
    rows, n = y.shape
    z = np.empty((rows, 2))
    for s in range(sos.shape[0]):
        b0, b1, b2 = sos[s, 0], sos[s, 1], sos[s, 2]
        a1, a2 = sos[s, 4], sos[s, 5]  # a0 is 1
        for r in range(rows):  # element by element (a slice assignment compiles numba's
            z[r, 0], z[r, 1] = state[s, r, 0], state[s, r, 1]  # shape-error formatting)
        for k in range(n):
            for r in range(rows):
                x = y[r, k]
                out = b0 * x + z[r, 0]
                z[r, 0] = b1 * x - a1 * out + z[r, 1]
                z[r, 1] = b2 * x - a2 * out
                y[r, k] = out
        for r in range(rows):
            state[s, r, 0], state[s, r, 1] = z[r, 0], z[r, 1]


def zero_phase_lowpass(
    x: np.ndarray, sample_rate_hz: float, *, order: int = ORDER, cutoff_hz: float = CUTOFF_HZ
) -> np.ndarray:
    """Forward-backward filtering along the last axis: no phase shift, squared magnitude.

    ``scipy.signal.sosfiltfilt``'s method (tested against it): the record is extended at each
    end by its odd reflection (``3 (2 S + 1)`` samples for ``S`` sections), each pass starts
    from the filter's steady state for its first sample, and the extension is cut off again.
    Run by the compiled loop of the streaming filter, so that ``rig analyze`` does not import
    ``scipy.signal`` (1.3 s) for it."""
    sos = lowpass_sos(sample_rate_hz, order=order, cutoff_hz=cutoff_hz)
    y = np.array(np.atleast_2d(x), dtype=np.float64)
    pad = 3 * (2 * sos.shape[0] + 1 - min(int((sos[:, 2] == 0).sum()),
                                          int((sos[:, 5] == 0).sum())))
    if y.shape[-1] <= pad:
        raise ValueError(f"a record of {y.shape[-1]} samples is too short to filter both ways "
                         f"(more than {pad} needed)")
    y = np.concatenate([2 * y[:, :1] - y[:, pad:0:-1], y,
                        2 * y[:, -1:] - y[:, -2:-pad - 2:-1]], axis=1)
    zi = _steady_state(sos)
    for _ in range(2):  # forward, then backward over the reversed output
        _sosfilt_rows(sos, y, zi[:, None, :] * y[None, :, 0, None])
        y = np.ascontiguousarray(y[:, ::-1])
    out = y[:, pad:-pad]
    return out if np.ndim(x) == 2 else out[0]


def _steady_state(sos: np.ndarray) -> np.ndarray:
    """Each section's state (S, 2) once a unit step has settled (``scipy.signal.sosfilt_zi``):
    for ``y = b0 x + z0``, ``z0' = b1 x - a1 y + z1``, ``z1' = b2 x - a2 y`` at rest with
    ``x = u`` and ``y = g u`` (``g`` the section's DC gain); ``u`` is the gain before it."""
    zi = np.zeros((sos.shape[0], 2))
    u = 1.0
    for k, (b0, b1, b2, _, a1, a2) in enumerate(sos):
        g = (b0 + b1 + b2) / (1.0 + a1 + a2)
        z1 = (b2 - a2 * g) * u
        zi[k] = ((b1 - a1 * g) * u + z1, z1)
        u *= g
    return zi
