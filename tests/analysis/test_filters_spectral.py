"""The 100 Hz low-pass and the short-window amplitude estimates, against closed forms."""

import math

import numpy as np
import pytest
from scipy import signal

from analysis.filters import StreamingLowpass, lowpass_sos, zero_phase_lowpass
from analysis.spectral import Tracker, WindowSpec, amplitude_spectrum, windowed_harmonics

RATES = (4096.0, 51200 / 12)


@pytest.mark.parametrize("rate", RATES)
def test_lowpass_is_sixth_order_with_minus_3db_at_100hz(rate):
    sos = lowpass_sos(rate)
    assert sos.shape == (3, 6)  # three second-order sections: order 6
    _, h = signal.sosfreqz(sos, worN=[100.0, 1000.0, 2000.0], fs=rate)
    assert 20 * np.log10(abs(h[0])) == pytest.approx(-3.0103, abs=1e-3)
    # far above the cut-off a sixth-order low-pass falls 6 x 6.02 dB per octave (bilinear
    # warping steepens it near Nyquist, so compare with a margin)
    assert 20 * np.log10(abs(h[1]) / abs(h[2])) > 36.0


@pytest.mark.parametrize("rate", RATES)
def test_streaming_filter_equals_whole_record(rate):
    rng = np.random.default_rng(3)
    x = rng.standard_normal((3, 20000))
    whole = signal.sosfilt(lowpass_sos(rate), x, axis=-1)
    f = StreamingLowpass(rate, channels=3)
    cuts = np.unique(np.concatenate([[0], rng.integers(1, x.shape[1], size=60), [x.shape[1]]]))
    parts = [f.filter(x[:, a:b]) for a, b in zip(cuts[:-1], cuts[1:], strict=True)]
    np.testing.assert_allclose(np.concatenate(parts, axis=1), whole, rtol=0, atol=1e-12)


def test_zero_phase_filter_keeps_the_phase_of_a_16hz_sine():
    rate = 4096.0
    t = np.arange(40960) / rate
    x = np.cos(2 * math.pi * 16 * t + 0.3)
    y = zero_phase_lowpass(x, rate)
    mid = slice(4096, -4096)
    assert np.max(np.abs(y[mid] - x[mid])) < 1e-6


def test_window_spec_validation():
    with pytest.raises(ValueError, match="whole number"):
        WindowSpec("rect", cycles=2.5).samples(4096, 16)
    with pytest.raises(ValueError, match="at least 8"):
        WindowSpec("flattop", cycles=4).samples(4096, 16)
    with pytest.raises(ValueError, match="not both"):
        WindowSpec(cycles=4, seconds=1.0)
    assert WindowSpec("hann", cycles=None, seconds=0.5).samples(4096, 16) == 2048


@pytest.mark.parametrize("rate", RATES)
@pytest.mark.parametrize("freq", [16.0, 26.0])
@pytest.mark.parametrize(
    "spec",
    [WindowSpec("rect", cycles=8), WindowSpec("hann", cycles=8), WindowSpec("flattop", cycles=16)],
    ids=["rect", "hann", "flattop"],
)
def test_window_amplitude_of_a_known_sine_within_0_1_percent(rate, freq, spec):
    rng = np.random.default_rng(7)
    n = int(rate * 12)
    t = np.arange(n) / rate
    amp, phase, sigma = 1.0, 0.4, 0.003
    x = (0.3 + amp * np.cos(2 * math.pi * freq * t + phase)
         + 0.2 * np.cos(2 * math.pi * 3 * freq * t + 1.0)
         + 0.05 * np.cos(2 * math.pi * 2 * freq * t) + sigma * rng.standard_normal(n))
    r = windowed_harmonics(x, rate, freq, spec)
    a1 = r.amplitude[0, :, 0]
    assert np.max(np.abs(a1 - amp)) < 1e-3 * amp
    np.testing.assert_allclose(r.phase[0, :, 0], phase, atol=2e-3)
    np.testing.assert_allclose(r.amplitude[0, :, 2], 0.2, rtol=5e-3)
    np.testing.assert_allclose(r.offset[0], 0.3, atol=2e-3)


def test_phases_refer_to_the_runs_clock():
    rate, f = 4096.0, 16.0
    idx = np.arange(100_000, 120_000)
    x = np.cos(2 * math.pi * f * idx / rate + 1.1)
    r = windowed_harmonics(x, rate, f, WindowSpec("rect", cycles=4), first_index=100_000)
    np.testing.assert_allclose(r.phase[0, :, 0], 1.1, atol=1e-9)


@pytest.mark.parametrize("rate", RATES)
def test_tracker_follows_amplitude_and_phase_block_by_block(rate):
    f = 26.0
    tr = Tracker(rate, f, cycles=4)
    n = int(rate * 3)
    idx = np.arange(n)
    x = 0.7 * np.cos(2 * math.pi * f * idx / rate - 0.8) + 0.3 * np.cos(2 * math.pi * 2 * f * idx /
                                                                         rate) + 0.05
    for i in range(0, n, 256):
        tr.update(x[i:i + 256], i)
    assert tr.ready
    assert tr.amplitude == pytest.approx(0.7, rel=2e-3)
    assert tr.phase == pytest.approx(-0.8, abs=3e-3)


def test_amplitude_spectrum_peak():
    rate = 4096.0
    t = np.arange(8192) / rate
    freqs, amp = amplitude_spectrum(np.cos(2 * math.pi * 64 * t), rate)
    assert freqs[np.argmax(amp)] == pytest.approx(64.0)
    assert amp.max() == pytest.approx(1.0, rel=1e-3)


@pytest.mark.parametrize("spec", [WindowSpec("rect", cycles=8), WindowSpec("hann", cycles=8),
                                  WindowSpec("flattop", cycles=16)], ids=["rect", "hann",
                                                                            "flattop"])
def test_one_windows_phasors_are_the_sliding_windows_first(spec):
    """The live response's one window against the whole-record analysis's first window:
    the same complex amplitudes and offsets, and the amplitude and phase of a known sine."""
    from analysis.spectral import window_phasors

    rate, f, i0 = 51200 / 12, 16.0, 987_654
    n = spec.samples(rate, f)
    idx = np.arange(i0, i0 + n + 300)
    x = np.vstack([0.2 + 0.7 * np.cos(2 * math.pi * f * idx / rate - 0.8),
                   np.cos(2 * math.pi * 3 * f * idx / rate + 1.0)])
    ph, offset = window_phasors(x, rate, f, spec, n_harmonics=5, first_index=i0)
    whole = windowed_harmonics(x[:, :n], rate, f, spec, n_harmonics=5, first_index=i0)
    np.testing.assert_allclose(ph, whole.phasor[:, 0, :], rtol=0, atol=1e-12)
    np.testing.assert_allclose(offset, whole.offset[:, 0], rtol=0, atol=1e-12)
    assert abs(ph[0, 0]) == pytest.approx(0.7, rel=1e-3)
    assert np.angle(ph[0, 0]) == pytest.approx(-0.8, abs=1e-3)
    assert abs(ph[1, 2]) == pytest.approx(1.0, rel=1e-3)
    assert offset[0] == pytest.approx(0.2, abs=1e-3)
    with pytest.raises(ValueError, match="shorter than one window"):
        window_phasors(x[:, :n - 1], rate, f, spec)


@pytest.mark.parametrize("rate", [1000.0, 4096.0, 4266.666666666667, 51200.0])
@pytest.mark.parametrize("order", [1, 2, 5, 6])
def test_the_numpy_butterworth_is_scipys(rate, order):
    """The design written out in numpy (so a run imports no scipy.signal) has the frequency
    response of scipy.signal.butter's, to rounding."""
    mine = lowpass_sos(rate, order=order, cutoff_hz=100.0)
    ref = signal.butter(order, 100.0, btype="low", fs=rate, output="sos")
    _, h_mine = signal.sosfreqz(mine, worN=4096, fs=rate)
    _, h_ref = signal.sosfreqz(ref, worN=4096, fs=rate)
    assert np.max(np.abs(h_mine - h_ref)) < 1e-11
    assert abs(h_mine[0]) == pytest.approx(1.0, abs=1e-12)  # unit gain at DC


@pytest.mark.parametrize("shape", [(5000,), (3, 20000)])
def test_the_zero_phase_filter_is_scipys_sosfiltfilt(shape):
    """Forward-backward on the compiled loop (no scipy.signal at analysis time) against
    scipy.signal.sosfiltfilt itself: odd extension, steady-state start, both ways."""
    rng = np.random.default_rng(3)
    rate = 4266.666666666667
    x = rng.normal(size=shape) + np.linspace(0, 5, shape[-1]) + 2.0  # an offset and a drift
    ref = signal.sosfiltfilt(lowpass_sos(rate), x, axis=-1)
    assert np.max(np.abs(zero_phase_lowpass(x, rate) - ref)) < 1e-10
