"""A fit by pieces (``analysis.harmonic_sums``) against ``fit_harmonics`` of the whole record."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.harmonic_sums import HarmonicSums
from analysis.harmonics import fit_harmonics


@pytest.mark.parametrize("pieces", [1, 3, 17])
def test_a_fit_by_pieces_is_the_whole_records_fit(pieces):
    rate, f, first = 4266.67, 16.0, 12_345
    rng = np.random.default_rng(pieces)
    t = (first + np.arange(40_000)) / rate
    w = 2 * np.pi * f
    x = (0.3 + 2.0 * np.cos(w * t + 0.4) + 0.2 * np.cos(3 * w * t - 1.0)
         + 0.05 * np.sin(7 * w * t) + 0.01 * rng.standard_normal(t.size))
    whole = fit_harmonics(x, rate, f, n_harmonics=15, first_index=first)
    sums = HarmonicSums(rate, f, 15)
    cuts = np.linspace(0, x.size, pieces + 1).astype(int)
    for a, b in reversed(list(zip(cuts[:-1], cuts[1:], strict=True))):  # in any order
        sums.add(x[a:b], first + a)
    part = sums.fit()
    assert part.amplitudes.shape == whole.amplitudes.shape == (15,)
    np.testing.assert_allclose(part.amplitudes, whole.amplitudes, rtol=1e-9, atol=1e-12)
    big = whole.amplitudes > 1e-3
    np.testing.assert_allclose(part.phases[big], whole.phases[big], rtol=0, atol=1e-9)
    assert part.offset == pytest.approx(whole.offset, rel=1e-9)
    assert part.rms == pytest.approx(whole.rms, rel=1e-9)
    # the residual (the noise, 0.7% of the rms) from the sums, to 1e-6 of itself
    assert part.residual_rms == pytest.approx(whole.residual_rms, rel=1e-6)


def test_harmonics_at_or_above_nyquist_are_dropped_as_fit_harmonics_drops_them():
    rate, f = 1000.0, 140.0
    x = np.cos(2 * np.pi * f * np.arange(2000) / rate)
    sums = HarmonicSums(rate, f, 15)
    sums.add(x, 0)
    assert sums.fit().amplitudes.size == fit_harmonics(x, rate, f, n_harmonics=15).amplitudes.size


def test_records_sharing_a_design_fewer_harmonics_and_a_second_half():
    """Several records at once, the leading block for fewer harmonics, and the whole less the
    first half: each the fit_harmonics of its own record."""
    rate, f, first = 4266.67, 26.0, 777
    rng = np.random.default_rng(5)
    t = (first + np.arange(30_001)) / rate
    w = 2 * np.pi * f
    x = np.vstack([np.cos(w * t) + 0.3 * np.sin(2 * w * t) + 0.02 * rng.standard_normal(t.size),
                   -0.5 + 0.1 * np.cos(3 * w * t + 1.0) + 0.01 * rng.standard_normal(t.size)])
    half = t.size // 2
    both, first_half = HarmonicSums(rate, f, 15, signals=2), HarmonicSums(rate, f, 15)
    for a in range(0, t.size, 7000):
        b = min(a + 7000, t.size)
        both.add(x[:, a:b], first + a)
        if a < half:
            first_half.add(x[1, a:min(b, half)], first + a)
    cases = [(both.fit(0), fit_harmonics(x[0], rate, f, n_harmonics=15, first_index=first)),
             (both.fit(1, 3), fit_harmonics(x[1], rate, f, n_harmonics=3, first_index=first)),
             (both.fit(0, 1), fit_harmonics(x[0], rate, f, n_harmonics=1, first_index=first)),
             (both.signal(1).minus(first_half).fit(),
              fit_harmonics(x[1, half:], rate, f, n_harmonics=15, first_index=first + half))]
    for part, whole in cases:
        assert part.amplitudes.size == whole.amplitudes.size
        np.testing.assert_allclose(part.amplitudes, whole.amplitudes, rtol=1e-9, atol=1e-12)
        assert part.offset == pytest.approx(whole.offset, rel=1e-9)
        assert part.residual_rms == pytest.approx(whole.residual_rms, rel=1e-6)
