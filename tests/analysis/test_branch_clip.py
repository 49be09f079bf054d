"""Branches continued beyond the range asked, clipped to it for what is shown (issue 24, item 2).

References: scipy's DOP853 integrations of eq 4.10 (tests.reference), and the paper's Fig 6
specimen (16 Hz, 42.1 kN/m, preload 0.95), whose S-curve folds at 5.71 mN (jump-down) and
9.39 mN (jump-up)."""

from __future__ import annotations

import numpy as np
import pytest

import analysis.diagram as dg
from analysis import diagram_starts
from analysis.exact import excitation_diagram, frequency_diagram
from sim.motor import MotorParams
from tests.reference import period_map_reference, reference

FIG6 = MotorParams().with_spring(42.1e3).with_preload_ratio(0.95)


@pytest.fixture
def only_from_rest(monkeypatch):
    """No starts but the rest state's branch: what continuation alone reaches."""
    monkeypatch.setattr(diagram_starts, "seed_values", lambda bounds, asked: np.array([]))
    monkeypatch.setattr(diagram_starts, "census_values", lambda *args: [])


def _high_orbits(d, force):
    return [o for o in d.orbits_at(force) if o.stable and o.velocity_amplitude > 0.06]


@pytest.mark.slow
def test_a_branch_turning_back_above_the_range_brings_its_high_orbit_into_it(only_from_rest):
    # 0-8 mN: the low branch leaves the range, folds at 9.39 mN (above it) and comes back
    # along the unstable middle branch to the high one, all from the rest state
    d = excitation_diagram(FIG6, 16.0, 8e-3)
    high = _high_orbits(d, 8e-3)
    assert len(high) == 1
    ref = reference(FIG6, 16.0, 8e-3, FIG6.nondim_state(*high[0].start), t_end_s=20.0)
    assert ref.strobe_spread < 1e-9  # scipy stays on it: a stable orbit
    assert abs(high[0].velocity_amplitude / ref.velocity - 1) < 1e-3


def test_without_the_continuation_beyond_it_that_orbit_is_not_reached(only_from_rest,
                                                                      monkeypatch):
    monkeypatch.setattr(dg, "BEYOND", 0.0)
    assert _high_orbits(excitation_diagram(FIG6, 16.0, 8e-3), 8e-3) == []


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["level", "frequency"])
def test_what_is_shown_lies_in_the_range_and_ends_on_exact_orbits_at_its_bounds(kind):
    if kind == "level":
        d, lo, hi = excitation_diagram(FIG6, 16.0, 8e-3), 0.0, 8e-3
        values = [b.excitation for b in d.branches]
    else:
        d, lo, hi = frequency_diagram(FIG6, 5.82e-3, 12.0, 17.0), 12.0, 17.0
        values = [b.frequency_hz for b in d.branches]
    span = hi - lo
    for v in values:
        assert v.min() >= lo - 1e-6 * span and v.max() <= hi + 1e-6 * span
    for b in d.bifurcations:
        value = b.excitation if kind == "level" else b.frequency_hz
        assert lo <= value <= hi
    # each end at the top bound is an exact orbit there: scipy's period map returns it
    raw = d.raw
    ends = [(br, i) for br in raw.branches for i in (0, -1)
            if abs(br.p[i] - raw.bounds[1]) < 1e-9 * (raw.bounds[1] - raw.bounds[0])]
    assert ends
    for br, i in ends:
        force = hi if kind == "level" else 5.82e-3
        f = 16.0 if kind == "level" else hi
        periods = 2 if br.family == dg.PERIOD_2 else 1
        state = (FIG6.displacement(br.x[i, 0]), FIG6.velocity(br.x[i, 1]))
        end, _, start = period_map_reference(FIG6, f, force, state, periods)
        assert np.max(np.abs(end - start)) < 1e-6 * max(np.max(np.abs(start)), 1e-6)
