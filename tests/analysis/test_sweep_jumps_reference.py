"""``rig analyze``'s jump levels on the shipped 16 Hz sweeps against an independent integration.

Each shipped sweep is run on the simulated rig (closed loop, as an operator would) and analysed
from its log. The reference integrates eq 4.10 again with scipy's DOP853, forced by the logged
base acceleration itself (low-passed, interpolated), from rest before each reported jump,
where the start can reach only the old branch. It leaves its branch where its per-period
velocity amplitude first differs from the exact orbit of the old branch at the same level by
more than 5% towards the new branch (past the fold, from the fold's orbit). The analysis must
find each jump within 0.1 mN of that level.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from analysis.filters import zero_phase_lowpass
from analysis.recording import read
from drivers.base import Role
from rig.cli import main as rig_main
from rig.offline.analyze import analyze

PROTOCOLS = Path(__file__).resolve().parents[2] / "protocols"
#: Where the reference starts from rest before the jump: 20 s before a down jump (above the
#: upper fold: only the high branch exists), 10 s before an up jump (the low branch is the one
#: a start from rest reaches); and how long after it goes on.
LEAD_S = {"down": 20.0, "up": 10.0}
AFTER_S = 3.0


def _run(tmp_path, name):
    out = tmp_path / "log.mcap"
    assert rig_main(["run", str(PROTOCOLS / name), "--yes", "--quiet", "--out", str(out)]) == 0
    rec = read(out)
    (sweep,) = [r for r in analyze(rec) if r.kind == "level_sweep"]
    return rec, sweep


def _reference_departure(rec, motor, f_hz, jump, diagram):
    """The level (N) where the independent integration leaves its branch near ``jump``."""
    rate = rec.sample_rate_hz
    accel = zero_phase_lowpass(rec.channel(Role.BASE_ACCELERATION), rate)
    t_log = rec.index / rate
    t0, t1 = jump["time_s"] - LEAD_S[jump["direction"]], jump["time_s"] + AFTER_S
    sel = (t_log >= t0 - 1) & (t_log <= t1 + 1)
    ts, acc = t_log[sel], accel[sel]
    c = motor.coefficients()
    omega0 = motor.omega0
    z_per_accel = -motor.z_from_force(motor.modal_force(1.0))  # A8's sign

    def rhs(tau, y):
        t = tau / omega0
        i = min(max(int((t - ts[0]) * rate), 0), ts.size - 2)
        w = (t - ts[i]) * rate
        z = z_per_accel * (acc[i] * (1 - w) + acc[i + 1] * w)
        g, gp = y
        return [gp, z - c.eta * gp - c.eta_a * gp * abs(gp) - c.a * g - c.b * g**3]

    period = 1.0 / f_hz
    n = int((t1 - t0) / period)
    t_eval = t0 + np.arange(n * 64) * period / 64
    sol = solve_ivp(rhs, (t0 * omega0, t_eval[-1] * omega0), [0.0, 0.0], method="DOP853",
                    rtol=1e-7, atol=1e-10, t_eval=t_eval * omega0,
                    max_step=period * omega0 / 16)  # the forcing is a sampled sine
    gp = sol.y[1].reshape(n, 64)
    v = motor.velocity(2 * np.abs(np.fft.rfft(gp, axis=1)[:, 1]) / 64)
    t_mid = t0 + (np.arange(n) + 0.5) * period
    # the level of each period from the logged excitation's own fundamental amplitude
    level = np.interp(t_mid, *_excitation(ts, acc, motor, f_hz))
    fold = min((b for b in diagram.bifurcations if b.kind == "fold" and b.period == 1),
               key=lambda b: abs(b.excitation - jump["excitation_mN"] * 1e-3))
    old = _old_branch(diagram, jump, fold)
    settled = t_mid > t0 + 5.0  # the start from rest has died away
    rising = jump["velocity_after_mm_s"] > jump["velocity_before_mm_s"]
    for k in np.nonzero(settled)[0]:
        r = v[k] / old(level[k])
        if (r > 1.05) if rising else (r < 0.95):  # 5% off the old branch, towards the new one
            return float(level[k])
    raise AssertionError("the reference never left its branch")


def _excitation(ts, acc, motor, f_hz):
    """(times, modal force amplitude) per drive period of the logged base acceleration."""
    rate = 1.0 / np.median(np.diff(ts))
    per = int(round(rate / f_hz * 8))  # 8 periods, as the analysis' windows
    starts = np.arange(0, ts.size - per, per // 2)
    tt = np.array([ts[s + per // 2] for s in starts])
    ph = np.exp(-2j * math.pi * f_hz * ts)
    amp = np.array([2 * abs(np.mean(acc[s:s + per] * ph[s:s + per])) for s in starts])
    return tt, motor.modal_force(amp)


def _old_branch(diagram, jump, fold):
    """Velocity amplitude of the branch the sweep leaves at a level; past the fold (and within
    0.02 mN of it, where the branch turns), the fold's own orbit. The exact orbits are found on
    a grid of levels up to the fold and interpolated."""
    low = jump["velocity_before_mm_s"] < jump["velocity_after_mm_s"]
    up = jump["direction"] == "up"
    edge = fold.excitation - 2e-5 if up else fold.excitation + 2e-5
    grid = np.linspace(edge - 3e-3 if up else edge, edge if up else edge + 3e-3, 61)
    values = []
    for force in grid:
        stable = [o.velocity_amplitude for o in diagram.orbits_at(force)
                  if o.stable and o.period == 1]
        values.append(min(stable) if low else max(stable))

    def v(force):
        if (force > edge) if up else (force < edge):
            return fold.velocity_amplitude
        return float(np.interp(force, grid, values))

    return v


@pytest.mark.slow
@pytest.mark.parametrize("name", ["sweep-16hz-k42.1kN-p0.95.yaml", "sweep-16hz-k99.8kN-p0.95.yaml"])
def test_jump_levels_agree_with_an_independent_integration_of_the_logged_sweep(tmp_path, name):
    rec, sweep = _run(tmp_path, name)
    motor = sweep.theory.motor  # the logged specimen's
    f_hz = sweep.frequency_hz
    assert {j["direction"] for j in sweep.jumps} == {"up", "down"}
    for j in sweep.jumps:
        ref = _reference_departure(rec, motor, f_hz, j, sweep.theory)
        print(f"{name} {j['direction']}: analysis {j['excitation_mN']:.3f} mN, independent "
              f"integration {ref * 1e3:.3f} mN, exact fold {j['exact_fold_mN']:.3f} mN")
        assert abs(j["excitation_mN"] * 1e-3 - ref) < 0.1e-3, (j, ref * 1e3)
        # and the sweep passed the fold before leaving: up above it, down below it
        assert j["lag_mN"] >= 0 and j["exact_fold_mN"] == pytest.approx(
            j["excitation_mN"], abs=0.3)


@pytest.mark.slow
def test_the_bistable_sweep_reports_its_non_periodic_stretch(tmp_path):
    _, sweep = _run(tmp_path, "sweep-16hz-k337kN-p1.10.yaml")
    down = [s for s in sweep.aperiodic if s["direction"] == "down"]
    # the stretch: 27 windows from 3.45 to 1.87 mN, not one "jump"
    assert down and down[0]["windows"] >= 20
    assert down[0]["excitation_from_mN"] == pytest.approx(3.45, abs=0.2)
    assert down[0]["excitation_to_mN"] == pytest.approx(1.87, abs=0.2)
    assert not any(j["direction"] == "down" and 1.8 < j["excitation_mN"] < 3.5
                   for j in sweep.jumps)
