"""Measured against predicted (``rig analyze``): each steady window of a level sweep sits on
the exact stable orbit it is labelled with, and a specimen that is not what the log declares
is seen at once.

References: the simulated rig integrates eq 4.10 with its own integrator behind the sensors'
models, the labels come from the exact continuation (a second method); the orbits the labels
interpolate along the branches are checked against orbits Newton-corrected at the level.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from analysis.exact import excitation_diagram
from analysis.orbit_match import orbits_at, stable_at
from analysis.recording import read
from rig.cli import main as rig_main
from rig.offline import analyze as offline
from rig.planning.steps.orbit_labels import KEY
from sim.motor import MotorParams

PROTOCOLS = Path(__file__).resolve().parents[2] / "protocols"
SWEEPS = ["sweep-16hz-k42.1kN-p0.95.yaml", "sweep-26hz-k42.1kN-p1.10.yaml"]


@pytest.fixture(scope="module", params=SWEEPS)
def sweep_log(request, tmp_path_factory):
    out = tmp_path_factory.mktemp("orbits") / "log.mcap"
    assert rig_main(["run", str(PROTOCOLS / request.param), "--yes", "--quiet",
                     "--out", str(out)]) == 0
    return read(out)


def sweep_of(rec):
    (sweep,) = [r for r in offline.analyze(rec) if r.kind == "level_sweep"]
    return sweep


@pytest.mark.slow
def test_every_steady_window_of_a_shipped_sweep_sits_on_a_predicted_stable_orbit(sweep_log):
    sweep = sweep_of(sweep_log)
    s = sweep.extra[KEY]
    steady = [w for w in sweep.windows if w["steady"]]
    assert s["labelled"] == len(steady) > 0.4 * len(sweep.windows)
    assert s["share_on"] >= 0.98, s
    dist = np.array([w["orbit"]["distance"] for w in steady if w["orbit"]["on_orbit"]])
    assert np.percentile(dist, 99) < 0.1  # well inside 5% and 0.1 mm
    # what is not on a stable orbit is where a ramp lags past a fold or a loss of stability
    for o in s["off_orbit"]:
        assert "beside" in o, o
    # the labels are the continuation's: asymmetric windows on asymmetric orbits of their sign
    for w in steady:
        o = w["orbit"]["orbit"]
        if w["orbit"]["on_orbit"] and not o["symmetric"]:
            assert np.sign(o["offset_mm"]) == np.sign(w["offset_mm"])


@pytest.mark.slow
def test_a_specimen_unlike_its_declared_one_is_seen_at_once(sweep_log, monkeypatch):
    # the same log analysed as if its preload ratio were 0.75: the measured windows sit on
    # the orbits of the real specimen, not on the declared one's
    real = offline.motor_of
    monkeypatch.setattr(offline, "motor_of", lambda rec: real(rec).with_preload_ratio(0.75))
    s = sweep_of(sweep_log).extra[KEY]
    assert s["share_on"] < 0.5, s
    assert sum(o["share"] for o in s["off_orbit"]) > 0.5


@pytest.mark.slow
def test_interpolated_orbits_are_the_orbits_newton_finds_at_the_level():
    m = MotorParams().with_spring(42.1e3).with_preload_ratio(1.10)
    d = excitation_diagram(m, 26.0, 40e-3)
    folds = [b.excitation for b in d.bifurcations]
    for force in np.linspace(1e-3, 39e-3, 17):
        if min(abs(force - f) for f in folds) < 0.3e-3:
            continue  # beside a bifurcation the stability is the bifurcation's to say
        def key(t):  # mirror images apart by the sign of their offset
            return round(t[1] * 1e5), t[0]

        exact = sorted(((o.velocity_amplitude, o.offset) for o in d.orbits_at(force)
                        if o.stable and o.period == 1), key=key)
        mine = sorted(((c.velocity, c.offset) for c in stable_at(d, force) if c.period == 1),
                      key=key)
        assert len(mine) == len(exact), (force, mine, exact)
        for (v, off), (ve, oe) in zip(mine, exact, strict=True):
            assert abs(v / ve - 1) < 5e-3 and abs(off - oe) < 0.01e-3
        assert len(orbits_at(d, force)) >= len(mine)


@pytest.mark.slow
def test_a_window_past_a_loss_of_stability_is_said_to_be_on_the_unstable_orbit():
    # Fig 7d's specimen: the asymmetric orbit loses stability by period doubling at 24.83 mN;
    # a window on it just above is on no stable orbit, on the unstable one
    from analysis.orbit_match import label

    m = MotorParams().with_spring(42.1e3).with_preload_ratio(1.10)
    d = excitation_diagram(m, 26.0, 40e-3)
    (pd,) = {round(b.excitation, 6) for b in d.bifurcations if b.kind == "period-doubling"
             and b.period == 1}
    force = pd + 0.45e-3  # nearer, the new period-2 orbit is within the tolerance of it
    (o,) = [o for o in d.orbits_at(force) if o.family == "asymmetric"
            and o.offset > 0]
    assert not o.stable
    lab = label(orbits_at(d, force), o.velocity_amplitude, o.offset)
    assert not lab["on_orbit"]
    assert lab["unstable_orbit"]["orbit"]["family"] == "asymmetric"
    assert lab["unstable_orbit"]["distance"] < 0.1
