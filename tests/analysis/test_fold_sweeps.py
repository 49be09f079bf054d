"""Folds located by continuation against slow quasi-static sweeps of the simulated rig.

A sweep at a finite rate passes a fold before the response leaves its branch; the lag shrinks
like the rate to the power 2/3 (slow passage through a saddle-node). Swept at 0.005 mN/s within
0.4 mN of each fold (faster elsewhere, on the stable branches), the lag is below 0.05 mN: the
jump the sweep analysis finds must lie past the exact fold, within 0.05 mN of it. The sweep is
the simulated rig's own integration of eq 4.10 through its shaker, sensors and ADC, open loop,
analysed from its recorded signals: independent of the continuation.
"""

from __future__ import annotations

import numpy as np
import pytest

from analysis.exact import excitation_diagram
from analysis.sweep import sweep_curve
from drivers.base import BackendRequest
from rig.control.synthesis import sine
from sim.backend import SimBackend
from sim.config import SimConfig
from sim.motor import paper_motor
from sim.shaker import ShakerParams

FAST = 0.5e-3  # N/s, on the branches away from the folds
NEAR = 0.4e-3  # N, the slow stretch on each side of a fold
BLOCK = 256


def slow_sweep(motor, f_hz, fold_down, fold_up, slow):
    """Up from below ``fold_down`` to past ``fold_up`` and back, slow near both folds."""
    lo, hi = fold_down - 1e-3, fold_up + 1e-3
    knots = [(0.0, lo), (5.0, lo)]
    for target, rate in ((fold_up - NEAR, FAST), (fold_up + NEAR, slow), (hi, FAST),
                         (hi, 0.0), (fold_down + NEAR, FAST), (fold_down - NEAR, slow),
                         (lo, FAST)):
        t, x = knots[-1]
        knots.append((t + (abs(target - x) / rate if rate else 5.0), target))
    kt, kf = np.array(knots).T
    cfg = SimConfig(motor=motor, shaker=ShakerParams(ideal=True))
    b = SimBackend(cfg, BackendRequest())
    rate = b.info.sample_rate_hz
    volts = 1.0 / (motor.participation * cfg.shaker.ideal_accel_per_volt)
    total = int(kt[-1] * rate) // BLOCK * BLOCK

    def level(i):
        return float(np.interp(i / rate, kt, kf)) * volts

    data = np.empty((3, total))
    b.start(sine(0, BLOCK, rate, f_hz, level(0), level(BLOCK)))
    for k in range(total // BLOCK):
        s = (k + 1) * BLOCK
        b.write(sine(s, BLOCK, rate, f_hz, level(s), level(s + BLOCK)))
        blk = b.read(BLOCK)
        data[:, blk.index:blk.index + BLOCK] = blk.data
    b.stop()
    target = np.interp(np.arange(total) / rate, kt, kf)
    return sweep_curve(data[0], data[1], data[2], rate, f_hz, motor.participation,
                       frame="lab", ac_coupling_hz=cfg.accelerometer.ac_coupling_hz,
                       target=target)


def _folds(motor, f):
    d = excitation_diagram(motor, f, 60e-3)
    folds = sorted(b.excitation for b in d.bifurcations if b.kind == "fold" and b.period == 1)
    assert len(folds) == 2
    return folds


@pytest.mark.slow
@pytest.mark.parametrize("spring,ratio,f", [
    # four specimens at 16 Hz and four at 26 Hz, each with a fold on both ends of a hysteresis
    (42.1e3, 0.95, 16.0), (99.8e3, 0.95, 16.0), (42.1e3, 1.0, 16.0), (99.8e3, 1.0, 16.0),
    (337e3, 0.95, 26.0), (337e3, 0.85, 26.0), (42.1e3, 0.85, 26.0), (99.8e3, 0.95, 26.0)])
def test_sweeps_jump_just_past_the_exact_folds(spring, ratio, f):
    motor = paper_motor(spring_stiffness=spring, preload_ratio=ratio)
    fold_down, fold_up = _folds(motor, f)
    curve = slow_sweep(motor, f, fold_down, fold_up, 0.005e-3)
    up = [j.excitation for j in curve.jumps if j.direction == "up"]
    down = [j.excitation for j in curve.jumps if j.direction == "down"]
    assert len(up) == 1 and len(down) == 1, curve.jumps
    assert curve.aperiodic == []
    print(f"{spring / 1e3:g} kN/m, {ratio}, {f:g} Hz: folds {fold_up * 1e3:.3f} (up sweep "
          f"jumps at {up[0] * 1e3:.3f}) and {fold_down * 1e3:.3f} mN (down: {down[0] * 1e3:.3f})")
    assert 0.0 <= up[0] - fold_up < 0.05e-3
    assert 0.0 <= fold_down - down[0] < 0.05e-3


@pytest.mark.slow
def test_the_lag_shrinks_with_the_rate():
    motor = paper_motor(spring_stiffness=42.1e3, preload_ratio=0.95)
    fold_down, fold_up = _folds(motor, 16.0)
    lags = []
    for slow in (0.02e-3, 0.005e-3):
        c = slow_sweep(motor, 16.0, fold_down, fold_up, slow)
        (up,) = [j.excitation for j in c.jumps if j.direction == "up"]
        (down,) = [j.excitation for j in c.jumps if j.direction == "down"]
        lags.append((up - fold_up, fold_down - down))
    # a quarter of the rate: the lag falls by about 4^(2/3) = 2.5 (at least by 1.5 here)
    assert lags[1][0] < lags[0][0] / 1.5 and lags[1][1] < lags[0][1] / 1.5
