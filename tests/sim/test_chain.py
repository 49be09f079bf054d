"""The whole simulated chain (amplifier, stiff shaker, beam, sensors, ADC, analysis) against
independent integrations of eq 4.10 and the closed-form linear response.

Cases are those of the paper: Fig. 4 (26 Hz, 30.4 mN, preload ratio 1.10, the four springs of
Table 1) and Fig. 6 (16 Hz, 5.82 mN, kappa = 0.0053, preload ratios 0.75, 0.95, 1.10).
"""

import json
import math
from dataclasses import replace

import pytest

from rig.cli import main as rig_main
from rig.offline.simulate import run_open_loop
from sim.config import SimConfig
from sim.motor import TABLE1_SPRINGS_N_PER_M, paper_motor
from sim.sensors import VibrometerParams
from sim.shaker import ShakerParams
from tests.reference import reference

STIFF = ShakerParams(ideal=True)


def chain(motor, frequency_hz, force, *, x0=None, v0=0.0, duration=20.0, frame="lab", **kw):
    cfg = SimConfig(
        motor=motor, shaker=STIFF, initial_displacement=x0, initial_velocity=v0,
        vibrometer=VibrometerParams(frame=frame),
    )
    return run_open_loop(cfg, frequency_hz, motor.base_acceleration(force), duration_s=duration,
                         **kw)


@pytest.mark.slow
@pytest.mark.parametrize("ratio", [0.75, 0.95])
def test_fig6_monostable_from_rest(ratio):
    m = paper_motor(kappa=0.0053, preload_ratio=ratio)
    ref = reference(m, 16.0, 5.82e-3)
    assert ref.strobe_spread < 1e-6  # the reference itself is periodic
    res = chain(m, 16.0, 5.82e-3).response
    assert res.periodic and res.symmetric
    assert res.velocity_amplitude == pytest.approx(ref.velocity, rel=0.01)


# Starting states (non-dimensional g, g') from which eq 4.10 reaches each of the four
# asymmetric responses of Fig. 6 at preload 1.10: found by a scan of initial conditions.
FIG6_BISTABLE_STARTS = [(-0.06, -0.06), (-0.06, -0.04), (-0.06, 0.04), (-0.06, 0.06)]


@pytest.mark.slow
def test_fig6_bistable_coexisting_asymmetric_responses():
    m = paper_motor(kappa=0.0053, preload_ratio=1.10)
    found = []
    for y0 in FIG6_BISTABLE_STARTS:
        ref = reference(m, 16.0, 5.82e-3, y0)
        assert ref.strobe_spread < 1e-6
        res = chain(m, 16.0, 5.82e-3, x0=ref.orbit_displacement, v0=ref.orbit_velocity,
                    duration=10.0).response
        assert res.periodic and not res.symmetric
        assert res.velocity_amplitude == pytest.approx(ref.velocity, rel=0.01)
        assert res.offset == pytest.approx(ref.offset, rel=0.02)
        found.append((round(res.velocity_amplitude * 1e3), math.copysign(1, res.offset)))
    # two asymmetric responses (low and high amplitude), each with an offset of either sign
    amplitudes = sorted({a for a, _ in found})
    assert len(amplitudes) == 2 and amplitudes[1] > 2 * amplitudes[0]
    assert sorted(found) == sorted({(a, s) for a in amplitudes for s in (-1.0, 1.0)})


@pytest.mark.slow
@pytest.mark.parametrize("spring", TABLE1_SPRINGS_N_PER_M[2:])
def test_fig4_stiff_springs_from_rest(spring):
    m = paper_motor(spring_stiffness=spring, preload_ratio=1.10)
    ref = reference(m, 26.0, 30.4e-3)
    assert ref.strobe_spread < 1e-6
    res = chain(m, 26.0, 30.4e-3).response
    assert res.periodic
    assert res.velocity_amplitude == pytest.approx(ref.velocity, rel=0.01)


# The two softest springs: from rest eq 4.10 gives cross-well motion that never settles;
# a large symmetric periodic branch is reached from this start (found by a scan).
FIG4_SOFT_START = (-0.06, -0.04)


@pytest.mark.slow
@pytest.mark.parametrize("spring", TABLE1_SPRINGS_N_PER_M[:2])
def test_fig4_soft_springs(spring, capsys):
    m = paper_motor(spring_stiffness=spring, preload_ratio=1.10)
    # from rest: the reference does not settle, and `rig simulate` says so
    assert reference(m, 26.0, 30.4e-3).strobe_spread > 1e-3
    code = rig_main([
        "simulate", "--frequency", "26Hz", "--excitation", "30.4mN", "--spring",
        f"{spring / 1e3}kN/m", "--preload-ratio", "1.10", "--ideal-shaker", "--json",
        "--initial", "0mm,0mm/s",
    ])
    out = json.loads(capsys.readouterr().out)
    assert code == 0
    assert out["periodic"] is False and out["velocity_amplitude_mm_s"] is None
    # the periodic branch reached from a suitable state
    ref = reference(m, 26.0, 30.4e-3, FIG4_SOFT_START)
    assert ref.strobe_spread < 1e-6
    res = chain(m, 26.0, 30.4e-3, x0=ref.orbit_displacement, v0=ref.orbit_velocity,
                duration=10.0).response
    assert res.periodic and res.symmetric
    assert res.velocity_amplitude == pytest.approx(ref.velocity, rel=0.01)


@pytest.mark.slow
@pytest.mark.parametrize("frequency", [16.0, 26.0, 40.0])
def test_uncompressed_small_amplitude_is_the_linear_closed_form(frequency):
    # eta_a = 0 so that the linear closed form is exact but for the (negligible) cubic term
    m = replace(paper_motor(kappa=0.0053, preload_ratio=0.0), eta_a=0.0)
    force = 10e-3
    w = m.omega_from_hz(frequency)
    z = m.z_from_force(force)
    v_closed = m.length * 2 * math.pi * frequency * z / math.hypot(1 - w * w, m.eta * w)
    for frame in ("table", "lab"):
        res = chain(m, frequency, force, duration=20.0, analyse_s=10.0, frame=frame).response
        assert res.velocity_amplitude == pytest.approx(v_closed, rel=0.005), frame
