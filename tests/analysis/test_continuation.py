"""Exact branches by continuation, checked against independent references.

References: scipy's DOP853 on eq 4.10 and on its variational equations written out again in
``tests/reference.py`` (not the compiled RK4 of the product), the linear closed form at small
amplitude, Table 1's natural frequency, and the figures of the issue that asked for this
(found there by an independent integration).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from analysis.exact import excitation_diagram, frequency_diagram
from sim.motor import paper_motor
from tests.reference import period_map_reference, settle

MOTOR_10HZ = paper_motor(spring_stiffness=337e3, preload_ratio=1.10)


@pytest.fixture(scope="module")
def diagram_10hz():
    return excitation_diagram(MOTOR_10HZ, 10.0, 21e-3)


@pytest.mark.slow
def test_ten_hertz_example_asymmetric_pair_stable_symmetric_unstable(diagram_10hz):
    orbits = [o for o in diagram_10hz.orbits_at(20e-3) if o.period == 1]
    sym = [o for o in orbits if o.symmetric]
    asym = [o for o in orbits if not o.symmetric]
    # the issue's independent integration: the symmetric orbit 37.0 mm/s with a multiplier of
    # magnitude 9.4; the asymmetric ones 36.02 mm/s, offset 0.169 mm
    assert len(sym) == 1 and not sym[0].stable
    assert sym[0].velocity_amplitude == pytest.approx(37.0e-3, rel=2e-3)
    assert max(abs(m) for m in sym[0].multipliers) == pytest.approx(9.4, rel=0.01)
    assert len(asym) == 2 and all(o.stable for o in asym)
    assert sorted(o.offset for o in asym) == pytest.approx([-0.169e-3, 0.169e-3], abs=1e-6)
    assert all(o.velocity_amplitude == pytest.approx(36.02e-3, rel=1e-3) for o in asym)


def _check_orbit(motor, f, force, o):
    """The orbit returns to itself under scipy's integration, with the same multipliers."""
    end, mono, start = period_map_reference(motor, f, force, o.start, periods=o.period)
    # the bifurcation point itself: not a stable orbit, but a periodic one
    scale = max(abs(start[0]), abs(start[1]), 1e-9)
    assert np.hypot(*(end - start)) < 1e-6 * scale
    mu_ref = np.sort_complex(np.linalg.eigvals(mono))
    mu = np.sort_complex(np.array(o.multipliers))
    assert np.allclose(mu, mu_ref, atol=2e-4 * max(1.0, abs(mu_ref).max()))
    return mu_ref


def test_orbits_are_periodic_with_their_multipliers_by_an_independent_integration(diagram_10hz):
    for o in diagram_10hz.orbits_at(20e-3):
        _check_orbit(MOTOR_10HZ, 10.0, 20e-3, o)


@pytest.mark.slow
@pytest.mark.parametrize("spring,ratio,f", [(42.1e3, 0.95, 16.0), (337e3, 1.10, 16.0),
                                            (42.1e3, 1.10, 26.0), (337e3, 1.10, 10.0)])
def test_bifurcations_are_where_a_multiplier_crosses_the_unit_circle(spring, ratio, f):
    motor = paper_motor(spring_stiffness=spring, preload_ratio=ratio)
    d = excitation_diagram(motor, f, 40e-3)
    kinds = {b.kind for b in d.bifurcations}
    assert "fold" in kinds and kinds <= {"fold", "pitchfork", "period-doubling"}
    assert "torus" not in kinds  # det M < 1 on every orbit of eq 4.10: no complex pair on |mu|=1
    for b in d.bifurcations[:12]:
        if b.period != 1:
            continue
        mu = _check_orbit(motor, f, b.excitation, b)
        target = -1.0 if b.kind == "period-doubling" else 1.0
        # located to far better than 0.01 mN: the multiplier is on the unit circle
        assert np.min(np.abs(mu - target)) < 2e-3, (b.kind, b.excitation, mu)


def test_folds_of_the_sweep_in_the_issue():
    # 16 Hz, 42.1 kN/m, preload 0.95: an independent integration of the sweep left the branch
    # at about 9.6 mN going up and 5.4 mN going down, past the static folds (a sweep at a
    # finite rate lags its folds); the exact folds lie inside that bracket
    motor = paper_motor(spring_stiffness=42.1e3, preload_ratio=0.95)
    d = excitation_diagram(motor, 16.0, 40e-3)
    folds = sorted(b.excitation for b in d.bifurcations if b.kind == "fold")
    assert len(folds) == 2
    assert 5.4e-3 < folds[0] < 5.9e-3 and 9.1e-3 < folds[1] < 9.6e-3


@pytest.mark.slow
def test_high_branch_exists_below_the_one_term_fold():
    # 26 Hz, 42.1 kN/m, preload 1.10: the one-term high branch starts at 29.1 mN; the exact
    # one exists below it, and a long integration started on it stays there
    motor = paper_motor(spring_stiffness=42.1e3, preload_ratio=1.10)
    d = excitation_diagram(motor, 26.0, 35e-3)
    high = [b for b in d.bifurcations if b.kind == "fold" and b.velocity_amplitude > 0.3]
    assert high and high[0].excitation < 29.1e-3 - 0.3e-3
    force = high[0].excitation + 0.2e-3
    (top,) = [o for o in d.orbits_at(force) if o.stable and o.velocity_amplitude > 0.3]
    v, offset, drift = settle(motor, 26.0, force, (top.start[0] * 1.01, top.start[1]), 200)
    assert v == pytest.approx(top.velocity_amplitude, rel=5e-3)


@pytest.mark.slow
def test_linear_frequency_response_and_natural_frequency():
    # at 0.05 mN the unloaded beam is linear: g1 = z / |a - omega^2 + i eta omega| and the
    # velocity resonance is at the natural frequency (Table 1: 48.2 Hz for 42.1 kN/m)
    motor = paper_motor(spring_stiffness=42.1e3, preload_ratio=0.0)
    force = 0.05e-3
    d = frequency_diagram(motor, force, 20.0, 80.0)
    assert len(d.branches) == 1 and d.branches[0].stable.all()
    c = motor.coefficients()
    z = motor.z_from_force(force)
    for f in (25.0, 45.0, 48.0, 60.0):
        (o,) = d.orbits_at(f)
        w = motor.omega_from_hz(f)
        g1 = z / abs(c.a - w * w + 1j * c.eta * w)
        assert o.velocity_amplitude == pytest.approx(motor.velocity_amplitude(g1, f), rel=2e-3)
    (peak,) = d.resonance_peaks()
    assert peak[1] == pytest.approx(motor.natural_frequency_hz, rel=2e-3)
    assert motor.natural_frequency_hz == pytest.approx(48.2, abs=0.1)


GRID = [(s, r, f, force) for s, r in ((42.1e3, 0.95), (99.8e3, 1.10), (337e3, 1.30))
        for f in (16.0, 40.0) for force in (5e-3, 30e-3)]


@pytest.mark.slow
@pytest.mark.parametrize("spring,ratio,f,force", GRID)
def test_orbits_confirmed_by_long_integration(spring, ratio, f, force):
    """A small grid in CI (the full 300-case grid is tests/bench/bench_exact_grid.py)."""
    from tests.exact_grid import confirm

    motor = paper_motor(spring_stiffness=spring, preload_ratio=ratio)
    d = excitation_diagram(motor, f, force * 1.02)
    counts = confirm(motor, f, force, d)
    assert counts["failed"] == [], counts["failed"]
    chaotic = any(a <= force <= b for a, b in d.no_stable_orbit)
    assert counts["stable_confirmed"] >= 1 or chaotic


@pytest.mark.slow
def test_no_stable_orbit_ranges_are_reported():
    # 10 Hz, 337 kN/m, 1.10: between the fold at 11.7 mN... the asymmetric orbits period-double
    # and no stable orbit of period 1 or 2 remains until the fold of the other asymmetric pair
    d = excitation_diagram(MOTOR_10HZ, 10.0, 21e-3)
    gaps = d.no_stable_orbit
    assert any(a < 13e-3 < b for a, b in gaps)
    for a, b in gaps:
        mid = 0.5 * (a + b)
        assert not any(o.stable for o in d.orbits_at(mid))
    assert math.isfinite(gaps[0][0])
