"""Completeness of the exact predictions (the three cases a physicist found missing): every
stable orbit that long independent integrations reach is reported, whether its level is asked
alone, inside a range or as a point of a frequency response; and what the brute-force census
of analysis.attractors reports is what scipy's integration finds from the same starts.

References: the orbits named by the physicist's check (an independent long integration and
Newton shooting: Fig 6, 109.0 mm/s at 5.82 mN; Fig 7d, 458.9 mm/s at 30 mN with its fold at
28.530 mN; 30 Hz, about 385 mm/s) and scipy's DOP853 (tests.reference.settle).
"""

from __future__ import annotations

import numpy as np
import pytest

from analysis.attractors import _period, census, start_grid
from analysis.census_report import census_at
from analysis.exact import excitation_diagram, frequency_diagram
from analysis.theory import Model
from sim.motor import MotorParams
from tests.reference import settle

# name, frequency Hz, spring N/m, preload ratio, level N, the stable orbit's amplitude m/s
CASES = [
    ("fig6", 16.0, 42.1e3, 0.95, 5.82e-3, 109.0e-3),
    ("fig7d", 26.0, 42.1e3, 1.10, 30.0e-3, 458.9e-3),
    ("30hz", 30.0, 99.8e3, 1.10, 25.0e-3, 385.0e-3),
]
IDS = [c[0] for c in CASES]


def motor(k, preload):
    return MotorParams().with_spring(k).with_preload_ratio(preload)


def stable_amplitudes(orbits):
    return [o.velocity_amplitude for o in orbits if o.stable]


def has(amplitudes, want, rel):
    return any(abs(a / want - 1) < rel for a in amplitudes)


@pytest.mark.slow
@pytest.mark.parametrize(("name", "f", "k", "pr", "force", "want"), CASES, ids=IDS)
def test_the_missing_stable_orbit_is_found_alone_in_a_range_and_in_a_frequency_response(
        name, f, k, pr, force, want):
    m = motor(k, pr)
    rel = 0.005 if name != "30hz" else 0.01  # "about 385 mm/s"
    alone = excitation_diagram(m, f, force * 1.02, asked=[force]).orbits_at(force)
    # a range that holds the level, and one that only passes near it (0 to 1.3x in 5 levels)
    levels = np.unique(np.append(np.linspace(force - 1.5e-3, force + 1.5e-3, 13), force))
    ranged = excitation_diagram(m, f, levels.max() * 1.02, asked=levels).orbits_at(force)
    coarse = np.linspace(0.0, 1.3 * force, 5)
    passing = excitation_diagram(m, f, coarse.max() * 1.02, asked=coarse).orbits_at(force)
    response = frequency_diagram(m, force, 5.0, 80.0).orbits_at(f)
    for where, orbits in (("alone", alone), ("in a range", ranged),
                          ("in a coarse range", passing), ("in a frequency response", response)):
        amps = stable_amplitudes(orbits)
        assert has(amps, want, rel), (where, [a * 1e3 for a in amps])
    # the same stable set however it was asked (to the continuation's accuracy)
    sets = [sorted(stable_amplitudes(o)) for o in (alone, ranged, passing, response)]
    assert all(len(s) == len(sets[0]) for s in sets), sets
    for s in sets[1:]:
        assert np.allclose(s, sets[0], rtol=1e-6), sets


@pytest.mark.slow
def test_fig7d_fold_of_the_high_branch_where_the_check_found_it():
    m = motor(42.1e3, 1.10)
    d = excitation_diagram(m, 26.0, 40e-3, asked=[30.4e-3])
    folds = [b.excitation for b in d.bifurcations
             if b.kind == "fold" and b.velocity_amplitude > 0.4]
    assert any(abs(x - 28.530e-3) < 0.01e-3 for x in folds), [x * 1e3 for x in folds]


#: Periods of scipy's integration for each case: Fig 6's orbits settle fast (|mu| 0.66-0.68),
#: Fig 7d's non-periodic motion is the slowest to tell apart.
SCIPY_PERIODS = {"fig6": 160, "fig7d": 320, "30hz": 320}


@pytest.mark.slow
@pytest.mark.parametrize(("name", "f", "k", "pr", "force", "want"), CASES, ids=IDS)
def test_every_attractor_scipy_reaches_from_the_census_starts_is_reported(
        name, f, k, pr, force, want):
    """Independent integrations (DOP853, 160-320 periods) from every third start of the census's
    grid: each that settles on a period-1 orbit (consecutive strobes within 1e-7) lands on a
    stable orbit that the predictions report (amplitude within 0.5%, offset within 0.01 mm);
    where some do not settle, the census reports an attractor that is not of period 1."""
    m = motor(k, pr)
    model = Model.of(m)
    z, omega = -m.z_from_force(force), m.omega_from_hz(f)
    grid = start_grid(model, z, omega)[::3]
    d = excitation_diagram(m, f, force * 1.02, asked=[force])
    reported = [o for o in d.orbits_at(force) if o.stable]
    settled = unsettled = 0
    for g, gp in grid:
        state = (g * m.length, gp * m.length * m.omega0)
        v, offset, strobe = settle(m, f, force, state, SCIPY_PERIODS[name], rtol=1e-8)
        if strobe > 1e-7:
            unsettled += 1
            continue
        settled += 1
        assert any(abs(v / o.velocity_amplitude - 1) < 5e-3 and abs(offset - o.offset) < 1e-5
                   for o in reported), (state, v * 1e3, offset * 1e3,
                                        [(o.velocity_amplitude * 1e3, o.offset * 1e3)
                                         for o in reported])
    assert settled >= 1  # the check checked something
    if unsettled:
        assert census_at(d, force).others, "scipy found motion that is not of period 1"


@pytest.mark.slow
def test_the_census_groups_starts_as_scipy_does():
    # Fig 6: two coexisting stable orbits; each start's own scipy integration tells which one
    # it reaches, and the census's share of each must be that count
    m = motor(42.1e3, 0.95)
    f, force = 16.0, 5.82e-3
    model = Model.of(m)
    z, omega = -m.z_from_force(force), m.omega_from_hz(f)
    grid = start_grid(model, z, omega)[::2]  # 19 of the 37 (both orbits reached from them)
    c = census(model, z, omega, m.z_from_force(force), starts=grid)
    assert [a.period for a in c.attractors] == [1, 1]
    report = census_at(excitation_diagram(m, f, force * 1.02, asked=[force]), force)
    high = next(r for r in report.reached if r.orbit.velocity_amplitude > 0.1)
    count = 0
    for g, gp in grid:  # |mu| 0.66-0.68: 160 periods settle to 1e-28
        v, _, _ = settle(m, f, force, (g * m.length, gp * m.length * m.omega0), 160,
                         rtol=1e-8)
        count += v > 0.07
    assert 0 < count < len(grid)
    assert next(a for a in c.attractors if a.peak_velocity[0] > 0.07 / (
        m.length * m.omega0)).starts == count
    assert high.share > 0


def test_the_period_of_a_section_is_told_up_to_six_and_beyond_is_not_periodic():
    rng = np.random.default_rng(1)
    for k in range(1, 7):
        pts = rng.normal(size=(k, 2))
        sec = np.array([pts[i % k] for i in range(12)])
        assert _period(sec, 1.0) == k
    assert _period(rng.normal(size=(12, 2)), 1.0) is None


@pytest.mark.slow
def test_a_no_stable_orbit_range_is_printed_with_what_the_integrations_reach(capsys):
    # Fig 7d's specimen at 28.5 mN: no stable orbit of period 1 or 2 (the high branch's fold
    # is at 28.53 mN); the census says what the motion is instead, from its share of starts
    from rig.cli import main

    code = main(["predict", "--frequency", "26Hz", "--spring", "42.1 kN/m", "--preload",
                 "1.10", "--excitation", "28.5mN"])
    out = capsys.readouterr().out
    assert code == 0
    assert "integrated from 37 starts at 28.500 mN" in out
    assert "not periodic" in out and "100% of the starts" in out
    assert "NOT FOUND" not in out
    for line in out.splitlines():
        if "not a response to expect" in line:
            assert "checked by integration" in line
