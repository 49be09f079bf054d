"""The motor model against the paper's numbers and closed forms computed here by hand."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from sim.motor import TABLE1_SPRINGS_N_PER_M, MotorParams, paper_motor, rhs

# Table 1, written out again.
E, RHO, L, H, T = 180e9, 8000.0, 0.147, 12.7e-3, 0.508e-3
MA, RA = 32.5e-3, 5.0e-3


def test_natural_frequency_is_48_2_hz():
    # sections 3.1 and 5.1: "approx. 48.2 Hz"
    assert MotorParams().natural_frequency_hz == pytest.approx(48.2, abs=0.1)


@pytest.mark.parametrize(
    ("spring", "kappa"), zip(TABLE1_SPRINGS_N_PER_M, (0.0053, 0.0126, 0.0426, 0.3), strict=True)
)
def test_kappa_of_the_four_springs(spring, kappa):
    # Figs 5 and 7 print kappa truncated to the digits shown (337 kN/m gives 0.04266, printed
    # 0.0426): the value cut to the paper's decimals is the paper's value.
    got = paper_motor(spring_stiffness=spring).kappa
    decimals = len(f"{kappa}".split(".")[1])
    assert math.floor(got * 10**decimals + 1e-9) / 10**decimals == pytest.approx(kappa, abs=1e-12)


def test_appendix_a_by_hand():
    m = MotorParams()
    area, inertia = H * T, H * T**3 / 12
    k_modal = 0.5 * E * inertia * L * (math.pi / L) ** 4
    mass = 0.5 * RHO * area * L + MA * RA**2 * (math.pi / L) ** 2
    assert_allclose(m.modal_stiffness, k_modal, rtol=1e-12)
    assert_allclose(m.modal_mass, mass, rtol=1e-12)
    assert_allclose(m.critical_load, E * inertia * (math.pi / L) ** 2, rtol=1e-12)
    assert_allclose(m.beta, math.pi**2 / 2, rtol=1e-12)  # A6 reduces to pi^2/2
    assert_allclose(m.gamma, 3 * L**2 / T**2, rtol=1e-12)
    # A8 as printed, magnitude: (48/pi) rho / (E t^2 L) (L/pi)^4 A_a, for A_a = 1 m/s^2
    z_a8 = 48 / math.pi * RHO / (E * T**2 * L) * (L / math.pi) ** 4
    assert_allclose(m.z_from_force(m.modal_force(1.0)), z_a8, rtol=1e-12)
    # A3: eta = (c_b L / 2) / (M omega0)
    assert_allclose(m.damping_per_length * L / 2 / (mass * m.omega0), m.eta, rtol=1e-12)


def test_kinematics_of_rig_md():
    # the rig's kinematics: per 1 g the base moves 0.97 mm at 16 Hz (97.6 mm/s), 0.37 mm at 26 Hz
    for f, disp, vel in ((16, 0.97e-3, 97.6e-3), (26, 0.37e-3, 60e-3)):
        w = 2 * math.pi * f
        assert 9.80665 / w**2 == pytest.approx(disp, rel=0.01)
        assert 9.80665 / w == pytest.approx(vel, rel=0.01)


def test_preload_and_compression_round_trip():
    m = paper_motor(kappa=0.0126, preload_ratio=0.95)
    assert m.preload_ratio == pytest.approx(0.95, rel=1e-12)
    again = m.with_compression(m.compression)
    assert again.preload_ratio == pytest.approx(0.95, rel=1e-12)
    # k_d Delta = 0.95 P_cr
    assert m.spring_stiffness * m.compression == pytest.approx(0.95 * m.critical_load)


def test_modal_force_and_base_acceleration():
    m = MotorParams()
    f_m = m.modal_force(9.80665)
    assert f_m == pytest.approx(2 * RHO * H * T * L * 9.80665 / math.pi, rel=1e-12)
    assert m.base_acceleration(f_m) == pytest.approx(9.80665)


def test_classification():
    assert paper_motor(kappa=0.0053, preload_ratio=0.0).stability_class == "linear"
    assert paper_motor(kappa=0.0053, preload_ratio=0.95).stability_class == "monostable"
    bi = paper_motor(kappa=0.0053, preload_ratio=1.10)
    assert bi.stability_class == "bistable"
    # bistable exactly when k_d Delta / (P_cr (1 + kappa)) > 1
    assert paper_motor(kappa=0.3, preload_ratio=1.10).stability_class == "monostable"
    g = bi.static_offsets[0]
    assert bi.linear_coefficient * g + bi.cubic_coefficient * g**3 == pytest.approx(0, abs=1e-15)


def test_velocity_conversions():
    m = MotorParams()
    # v = L_b * Omega * g1
    assert m.velocity_amplitude(0.01, 16.0) == pytest.approx(L * 2 * math.pi * 16 * 0.01)
    g, gp = m.nondim_state(1e-3, 0.1)
    assert m.displacement(g) == pytest.approx(1e-3)
    assert m.velocity(gp) == pytest.approx(0.1)


def test_rhs_is_eq_4_10():
    m = paper_motor(kappa=0.0053, preload_ratio=1.1)
    c = m.coefficients()
    g, gp, tau, z, w = 0.01, -0.02, 0.3, 1e-4, 0.33
    expected = z * math.cos(w * tau) - c.eta * gp - c.eta_a * gp * abs(gp) - c.a * g - c.b * g**3
    assert_allclose(rhs(tau, np.array([g, gp]), c, z, w), [gp, expected])


@pytest.mark.parametrize(
    "bad", [{"length": 0}, {"thickness": -1}, {"eta": -0.1}, {"compression": -1e-3}]
)
def test_rejects_nonsense(bad):
    with pytest.raises(ValueError, match=next(iter(bad))):
        MotorParams(**bad)
