"""The census's compiled integration (``analysis.attractors._settle``) against eq 4.10's RK4
written out in Python with the drive's cosine computed at every stage, as the equation reads:
the kernel takes the drive from a table made once per call, and must give the same states."""

from __future__ import annotations

import math

import numpy as np
import pytest

from analysis.attractors import _settle


def _reference(start, eta, eta_a, a, b, z, omega, periods, steps, keep):
    """Sections and peak |g'| of the last ``keep`` periods, the drive computed in the loop."""
    def f(tau, g, v):
        return v, z * math.cos(omega * tau) - eta * v - eta_a * v * abs(v) - a * g - b * g ** 3

    h = 2.0 * math.pi / omega / steps
    g, v = start
    sections, peaks = [], []
    for n in range(periods):
        last = n >= periods - keep
        if last:
            sections.append((g, v))
            peaks.append(abs(v))
        tau = 0.0
        for _ in range(steps):
            k1 = f(tau, g, v)
            k2 = f(tau + 0.5 * h, g + 0.5 * h * k1[0], v + 0.5 * h * k1[1])
            k3 = f(tau + 0.5 * h, g + 0.5 * h * k2[0], v + 0.5 * h * k2[1])
            k4 = f(tau + h, g + h * k3[0], v + h * k3[1])
            g += h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
            v += h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
            tau += h
            if last:
                peaks[-1] = max(peaks[-1], abs(v))
    return np.array(sections), np.array(peaks)


@pytest.mark.parametrize(("a", "z", "omega"), [(1.0, 0.3, 1.2), (-1.0, 0.8, 0.7),
                                               (0.2, 1.5, 2.1)])
def test_the_census_integration_is_eq_4_10s_rk4_with_the_drive_computed_in_the_loop(a, z, omega):
    starts = np.array([[0.5, -0.2], [-1.1, 0.9], [0.0, 0.0]])
    eta, eta_a, b, periods, steps, keep = 0.05, 0.02, 1.0, 6, 128, 3
    out, peaks = np.zeros((3, keep, 2)), np.zeros((3, keep))
    _settle(starts, eta, eta_a, a, b, z, omega, periods, steps, keep, out, peaks)
    for i, start in enumerate(starts):
        sections, top = _reference(start, eta, eta_a, a, b, z, omega, periods, steps, keep)
        np.testing.assert_allclose(out[i], sections, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(peaks[i], top, rtol=1e-12, atol=1e-14)
