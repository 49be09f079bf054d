"""analysis.closing_in: a start that has not settled is put on the orbit it is closing in on,
and only then. References: scipy's DOP853 integrations of eq 4.10 (tests.reference)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from analysis.attractors import census
from analysis.closing_in import closing_in
from analysis.exact import excitation_diagram
from analysis.theory import Model
from sim.motor import MotorParams
from tests.reference import integrate_eq410

#: A lightly damped case of the census bench: its stable orbit's multipliers are -0.89 +- 0.07i,
#: so a start off it alternates from one period to the next while it closes in.
SPIRAL = (55.37, 99.8e3, 0.662, 8.05e-3)


def _strobes(motor, f, force, y0, periods, rtol=1e-11):
    """States at drive phase 0 after each of ``periods`` periods (non-dimensional), by scipy."""
    omega = motor.omega_from_hz(f)
    period = 2 * math.pi / omega
    sol = integrate_eq410(motor, f, force, periods * period / motor.omega0, y0, rtol=rtol)
    return sol.sol(period * np.arange(periods + 1)).T


def _motor(spring, ratio):
    return MotorParams().with_spring(spring).with_preload_ratio(ratio)


@pytest.mark.slow
def test_a_spiral_is_put_on_the_orbit_a_long_integration_settles_on():
    f, spring, ratio, force = SPIRAL
    motor = _motor(spring, ratio)
    model, omega = Model.of(motor), motor.omega_from_hz(f)
    start = (2e-4, 0.0)  # off the orbit (its amplitude is about 7.5 mm/s)
    early = _strobes(motor, f, force, start, 30)[-12:]
    spread = np.max(np.abs(early[1:] - early[:-1])) / np.max(np.abs(early))
    assert spread > 1e-3  # not settled: the period test could not call it period 1
    found = closing_in(model, -motor.z_from_force(force), omega, early)
    assert found is not None and found[0] == 1
    late = _strobes(motor, f, force, start, 600)[-1]  # where scipy settles, much later
    assert np.max(np.abs(found[1][0] - late)) < 1e-7 * np.max(np.abs(late))


@pytest.mark.slow
def test_a_settled_period_2_orbit_is_not_called_period_1():
    motor = _motor(42.1e3, 1.10)
    force, f = 25.0e-3, 26.0
    d = excitation_diagram(motor, f, 27e-3)
    orbit = next(o for o in d.orbits_at(force) if o.stable and o.period == 2)
    strobes = _strobes(motor, f, force, motor.nondim_state(*orbit.start), 300)[-12:]
    size = np.max(np.abs(strobes))
    # scipy's own reading: repeats every other period, not every period
    assert np.max(np.abs(strobes[2:] - strobes[:-2])) < 1e-7 * size
    assert np.max(np.abs(strobes[1:] - strobes[:-1])) > 1e-2 * size
    found = closing_in(Model.of(motor), -motor.z_from_force(force), motor.omega_from_hz(f),
                       strobes)
    assert found is None or found[0] == 2


@pytest.mark.slow
def test_the_census_reads_the_spiral_case_as_its_one_orbit():
    f, spring, ratio, force = SPIRAL
    motor = _motor(spring, ratio)
    model, omega, z = Model.of(motor), motor.omega_from_hz(f), motor.z_from_force(force)
    c = census(model, -z, omega, z, periods=40)  # far too short to settle by itself
    assert [a.period for a in c.attractors] == [1]
    late = _strobes(motor, f, force, (0.0, 0.0), 600)[-1]
    assert np.max(np.abs(c.attractors[0].sections[0] - late)) < 1e-5 * np.max(np.abs(late))


def test_a_census_on_two_cores_reaches_what_it_reaches_on_one(monkeypatch):
    """Half the starts integrated in a second thread: the same attractors, bit for bit, as the
    one call on one core (each start's integration is its own). A bistable motor, whose
    starts reach both wells, so that the halves differ in what they hold."""
    from analysis import attractors

    motor = _motor(42.1e3, 1.10)
    model, omega = Model.of(motor), motor.omega_from_hz(16.0)
    z = motor.z_from_force(2e-3)
    monkeypatch.setattr(attractors, "SPLIT_STARTS", 10**9)  # one call
    one = census(model, z, omega, 2e-3)
    monkeypatch.setattr(attractors, "SPLIT_STARTS", 8)
    monkeypatch.setattr(attractors.os, "sched_getaffinity", lambda pid: {0, 1})
    threads = []
    real = attractors.threading.Thread

    class Counted(real):
        def start(self):
            threads.append(self.name)
            super().start()

    monkeypatch.setattr(attractors.threading, "Thread", Counted)
    two = census(model, z, omega, 2e-3)
    assert threads == ["census-half"]
    assert len(one.attractors) >= 2  # the two wells at least
    assert [(a.period, a.starts, a.peak_velocity) for a in one.attractors] == \
        [(a.period, a.starts, a.peak_velocity) for a in two.attractors]
    for a, b in zip(one.attractors, two.attractors, strict=True):
        assert np.array_equal(a.sections, b.sections)
