"""Sweep curves from a simulated sweep, loss identification, eqs 5.1-5.2, plots."""

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from analysis import aero
from analysis.identify import fit_eta_a, ring_down
from analysis.plots import aero_figure, response_figure, save
from analysis.prediction import predict_curve
from analysis.step_figures import dwell_figure
from analysis.sweep import DEFAULT_WINDOWS, sweep_curve, window_response
from analysis.theory import Model, folds_against_excitation
from drivers.base import BackendRequest
from rig.cli import main as rig_main
from rig.control.synthesis import sine
from sim.backend import SimBackend
from sim.config import SimConfig
from sim.motor import paper_motor
from sim.shaker import ShakerParams
from tests.reference import reference

MOTOR = paper_motor(kappa=0.0053, preload_ratio=0.95)


def simulated_sweep(motor, f_hz, f_max, mod_hz, *, cycles=1, ideal=True):
    """Open-loop triangular sweep through the simulated rig; returns records and the target."""
    cfg = SimConfig(motor=motor, shaker=ShakerParams(ideal=ideal))
    b = SimBackend(cfg, BackendRequest())
    rate = b.info.sample_rate_hz
    vpn = 1.0 / (motor.participation * cfg.shaker.ideal_accel_per_volt)
    total = int(cycles / mod_hz * rate) // 256 * 256

    def level(i):
        ph = (i / rate * mod_hz) % 1.0
        return f_max * (1.0 - abs(2.0 * ph - 1.0))

    data = np.empty((3, total))
    b.start(sine(0, 256, rate, f_hz, 0.0, level(256) * vpn))
    for k in range(total // 256):
        s = (k + 1) * 256
        b.write(sine(s, 256, rate, f_hz, level(s) * vpn, level(s + 256) * vpn))
        blk = b.read(256)
        data[:, blk.index:blk.index + 256] = blk.data
    b.stop()
    target = np.array([level(i) for i in range(0, total, 64)]).repeat(64)[:total]
    return data, rate, target, cfg


@pytest.fixture(scope="module")
def paper_sweep():
    # the paper's sweep: 16 Hz, 0 -> 40 mN -> 0 at 0.003 Hz, kappa 0.0053, preload 0.95
    data, rate, target, cfg = simulated_sweep(MOTOR, 16.0, 40e-3, 0.003)
    curve = sweep_curve(data[0], data[1], data[2], rate, 16.0, MOTOR.participation,
                        frame="lab", ac_coupling_hz=cfg.accelerometer.ac_coupling_hz,
                        target=target)
    return curve


def test_sweep_recovers_up_and_down_branches_and_the_jumps(paper_sweep):
    curve = paper_sweep
    up, down = curve.part("up"), curve.part("down")
    assert len(up) > 100 and len(down) > 100
    assert curve.frame == "relative" and curve.source_frame == "lab"
    # jumps: up the sweep near the lower fold, down the sweep near the upper fold
    m = Model.of(MOTOR)
    folds = sorted(f.z for f in folds_against_excitation(m, MOTOR.omega_from_hz(16.0)))
    f_lo, f_hi = (MOTOR.force_from_z(z) for z in folds)
    assert [j.direction for j in curve.jumps].count("up") >= 1
    assert [j.direction for j in curve.jumps].count("down") >= 1
    j_up = max((j for j in curve.jumps if j.direction == "up"),
               key=lambda j: j.velocity_after / j.velocity_before)
    j_dn = max((j for j in curve.jumps if j.direction == "down"),
               key=lambda j: j.velocity_before / j.velocity_after)
    assert j_up.velocity_after > 1.5 * j_up.velocity_before
    assert j_dn.velocity_before > 1.5 * j_dn.velocity_after
    assert j_up.excitation == pytest.approx(f_hi, rel=0.15)
    assert j_dn.excitation == pytest.approx(f_lo, rel=0.15)
    # between the folds the up sweep is on the low branch and the down sweep on the high one
    mid = 0.5 * (f_lo + f_hi)
    up_order = np.argsort(up.excitation)
    v_up = np.interp(mid, up.excitation[up_order], up.velocity_amplitude[up_order])
    dn_order = np.argsort(down.excitation)
    v_dn = np.interp(mid, down.excitation[dn_order], down.velocity_amplitude[dn_order])
    assert v_dn > 2 * v_up
    assert np.all(curve.symmetric[curve.excitation > 2e-3])


@pytest.mark.slow
def test_sweep_points_agree_with_time_integration(paper_sweep):
    # spot checks of the quasi-static sweep against steady states of eq 4.10 (independent)
    up = paper_sweep.part("up")
    for force in (4e-3, 20e-3, 35e-3):
        i = int(np.argmin(np.abs(up.excitation - force)))
        ref = reference(MOTOR, 16.0, float(up.excitation[i]), t_end_s=8.0)
        if force > 10e-3:  # past the jump the up sweep is on the high branch
            ref = reference(MOTOR, 16.0, float(up.excitation[i]), (0.03, 0.0), t_end_s=8.0)
        assert up.velocity_amplitude[i] == pytest.approx(ref.velocity, rel=0.03)


def test_the_live_window_is_the_sweep_curves_last_window():
    """The live view's one-window response (what /response logs) against the whole-record
    analysis with its sliding windows, unfiltered as live: the same window, the same numbers."""
    data, rate, _target, _cfg = simulated_sweep(MOTOR, 26.0, 20e-3, 0.05)
    n = DEFAULT_WINDOWS.samples(rate, 26.0)
    end = n + 9 * DEFAULT_WINDOWS.step(n)  # the tenth window's end
    rec = data[:, 1000:1000 + end]
    curve = sweep_curve(*rec, rate, 26.0, MOTOR.participation, ac_coupling_hz=0.5,
                        first_index=1000, lowpass=False, displacement_reference=1e-4)
    live = window_response(rec, rate, 26.0, MOTOR.participation, ac_coupling_hz=0.5,
                           first_index=1000, displacement_reference=1e-4)
    assert curve.excitation.size == 10 and live.excitation.size == 1
    for got, want in ((live.excitation, curve.excitation), (live.offset, curve.offset),
                      (live.velocity_amplitude, curve.velocity_amplitude),
                      (live.velocity_harmonics, curve.velocity_harmonics)):
        np.testing.assert_allclose(got[-1], want[-1], rtol=1e-9)
    assert live.velocity_amplitude[-1] > 1e-3  # a real response, not two zeros
    with pytest.raises(ValueError, match="frame"):
        window_response(rec, rate, 26.0, MOTOR.participation, frame="moon")


def test_table_frame_needs_no_base_removal():
    data, rate, target, cfg = simulated_sweep(MOTOR, 26.0, 20e-3, 0.05)
    lab = sweep_curve(data[0], data[1], data[2], rate, 26.0, MOTOR.participation, frame="lab",
                      ac_coupling_hz=0.5, target=target)
    # the same records read as if table-frame give the base velocity added in
    tab = sweep_curve(data[0], data[1], data[2], rate, 26.0, MOTOR.participation,
                      frame="table", target=target)
    big = lab.excitation > 5e-3
    assert np.mean(np.abs(tab.velocity_amplitude[big] - lab.velocity_amplitude[big])) > 1e-3


def test_windows_json_shape(paper_sweep):
    w = paper_sweep.windows()[10]
    assert set(w) == {"time_s", "excitation_mN", "velocity_amplitude_mm_s", "offset_mm",
                      "direction", "symmetric", "periodic"}
    json.dumps(w)


def test_ring_down_recovers_eta_within_2_percent():
    # simulated free decay of the uncompressed motor (eta_a = 0: viscous loss only)
    # the softest spring: its cubic stiffening is negligible at this amplitude (B g^2 ~ 0.2%)
    motor = replace(paper_motor(kappa=0.0053, preload_ratio=0.0), eta_a=0.0)
    cfg = SimConfig(motor=motor, shaker=ShakerParams(ideal=True), initial_displacement=2e-4)
    b = SimBackend(cfg, BackendRequest())
    rate = b.info.sample_rate_hz
    b.start(np.zeros(256))
    rec = []
    for _ in range(int(1.5 * rate / 256)):
        b.write(np.zeros(256))
        rec.append(b.read(256).data[1])
    b.stop()
    v = np.concatenate(rec)
    rd = ring_down(v - v.mean(), rate)
    assert rd.eta(motor.omega0) == pytest.approx(motor.eta, rel=0.02)
    assert rd.eta(motor.omega0, fit=False) == pytest.approx(motor.eta, rel=0.02)
    assert rd.frequency_hz == pytest.approx(motor.natural_frequency_hz * math.sqrt(1 - 0.02**2),
                                            rel=0.005)


@pytest.mark.slow
def test_eta_a_fit_recovers_the_papers_value():
    # "measured" points: steady states of eq 4.10 with eta_a = 1.0 (time integration) at the
    # uncompressed motor's resonance, where the drag matters and the response is harmonic
    motor = paper_motor(kappa=0.0053, preload_ratio=0.0)
    forces = np.linspace(1e-3, 5e-3, 5)
    f = 48.0
    g1 = []
    for force in forces:
        ref = reference(motor, f, force, t_end_s=6.0)
        g1.append(ref.velocity / (motor.length * 2 * math.pi * f))
    m = Model.of(replace(motor, eta_a=3.0))  # the model's own eta_a is not used
    fit = fit_eta_a(m, motor.omega_from_hz(f), motor.z_from_force(forces), np.array(g1))
    assert fit.eta_a == pytest.approx(1.0, rel=0.02)
    assert fit.rms_relative_error < 1e-3


def test_aero_equations_by_hand():
    wing = aero.Wing.of_beam(0.147)
    assert wing.length == pytest.approx(0.588)
    phi, n = 0.4, 20.0
    m = aero.supported_mass(phi, n, wing)
    assert m == pytest.approx(0.387 * phi**2 * n**2 * 0.588**4 * 2.5 / 7)
    re = 4 * phi * n * 0.588**2 / (15.68e-6 * 7)
    p = 14.0 * n * 0.588 * math.sqrt(phi * 2.5 / 7) + 18.2 * phi * n * 0.588 * 7 / math.sqrt(
        re) / 2.5
    assert aero.specific_power(phi, n, wing) == pytest.approx(p)
    assert aero.stroke_angle(0.05) == pytest.approx(0.1)


@pytest.mark.parametrize(
    ("n_soft", "n_stiff", "claim"),
    [(10.0, 30.0, 1.7), (33.0, 57.0, 1.0), (14.0, 48.0, 1.8)],
)
def test_power_ratios_quoted_in_section_5_2_follow_from_the_frequencies(n_soft, n_stiff, claim):
    # the same supported mass at two frequencies: Phi scales as 1/n (eq 5.1), so the induced
    # power grows as sqrt(n) and the profile power is unchanged
    wing = aero.Wing.of_beam(0.147)
    phi_soft = 0.5
    mass = aero.supported_mass(phi_soft, n_soft, wing)
    phi_stiff = phi_soft * n_soft / n_stiff
    assert aero.supported_mass(phi_stiff, n_stiff, wing) == pytest.approx(mass)
    ratio = aero.specific_power(phi_stiff, n_stiff, wing) / aero.specific_power(
        phi_soft, n_soft, wing)
    assert ratio > claim  # "more than 70% greater", "requires less", "almost twice"
    assert ratio < math.sqrt(n_stiff / n_soft) * 1.0001


def test_plots_are_written(tmp_path, paper_sweep):
    branches = predict_curve(MOTOR, 16.0, 40e-3, points=200)
    p1 = save(response_figure(branches, paper_sweep, title="t"), tmp_path / "r.png")
    t = np.linspace(0, 1, 500)
    p2 = save(dwell_figure(t, 1e-3 * np.sin(50 * t), 0.05 * np.cos(50 * t)),
              tmp_path / "t.png")
    f = np.linspace(10, 60, 20)
    p3 = save(aero_figure(f, [("k", f * 1e-6, f)]), tmp_path / "a.png")
    for p in (p1, p2, p3):
        assert p.stat().st_size > 10_000
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_rig_predict_json_and_notes(capsys, tmp_path):
    code = rig_main(["predict", "--frequency", "26Hz", "--kappa", "0.0426", "--preload-ratio",
                     "1.10", "--excitation", "30.4mN", "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    sols = out["orbits"]
    for s in sols:
        assert {"excitation_mN", "velocity_amplitude_mm_s", "offset_mm", "symmetric",
                "stable", "one_term_velocity_amplitude_mm_s"} <= set(s)
    asym = [s for s in sols if not s["symmetric"] and s["period"] == 1]
    # the slow flow calls the asymmetric pair unstable; the exact orbits are stable
    assert len(asym) == 2 and all(s["stable"] and not s["one_term_stable"] for s in asym)
    assert sorted(round(s["offset_mm"], 3) for s in asym) == [-0.108, 0.108]
    assert {b["kind"] for b in out["diagram"]["bifurcations"]} >= {"fold", "period-doubling"}
    code = rig_main(["predict", "--frequency", "26Hz", "--kappa", "0.0426", "--preload-ratio",
                     "1.10", "--excitation", "30.4mN", "--plot", str(tmp_path / "p.png")])
    out = capsys.readouterr().out
    assert "one-term slow flow says unstable" in out and (tmp_path / "p.png").exists()


def test_rig_predict_range_with_spring(capsys):
    code = rig_main(["predict", "--frequency", "16Hz", "--spring", "42.1kN/m",
                     "--preload-ratio", "0.95", "--excitation", "0mN:40mN:41", "--json",
                     "--one-term-only"])
    assert code == 0
    sols = json.loads(capsys.readouterr().out)
    levels = sorted({round(s["excitation_mN"], 6) for s in sols})
    assert levels[0] == pytest.approx(1.0) and levels[-1] == pytest.approx(40.0)


def test_irregular_stretch_is_reported_not_taken_for_jumps():
    # Fig. 7 conditions, 26 Hz, 99.8 kN/m, preload 1.10: between about 16 and 36 mN the
    # Floquet check finds no stable orbit of small amplitude (the asymmetric one period-doubles),
    # so a sweep that stays low there cannot be periodic at the drive frequency
    motor = paper_motor(spring_stiffness=99.8e3, preload_ratio=1.10)
    from analysis.prediction import predict_levels

    small_stable = [p for p in predict_levels(motor, 26.0, np.array([25e-3]))
                    if p.stable and p.velocity_amplitude < 0.15]
    assert small_stable == []
    data, rate, target, cfg = simulated_sweep(motor, 26.0, 50e-3, 0.003)
    curve = sweep_curve(data[0], data[1], data[2], rate, 26.0, motor.participation,
                        frame="lab", ac_coupling_hz=0.5, target=target)
    up = [s for s in curve.aperiodic if s.direction == "up"]
    assert up and any(s.excitation_from < 25e-3 < s.excitation_to for s in up)
    for j in (j for j in curve.jumps if j.direction == "up"):  # none inside the stretch
        assert not any(s.excitation_from < j.excitation < s.excitation_to for s in up)
    i = np.argmin(np.abs(curve.excitation - 25e-3) + (curve.direction != "up") * 1.0)
    assert not curve.periodic[i]


def test_fig8_curves_follow_the_papers_trend():
    # section 5.2: softer axial suspensions reach their best lift at lower flapping frequency
    # and need less aerodynamic power there (compressed, monostable: preload 0.95, 50 mN)
    from analysis.aero import Wing, aero_curves
    from sim.motor import MotorParams

    base = replace(MotorParams(), eta=0.24)
    kappas = [0.001, 0.01, 0.1]
    motors = [base.with_kappa(k).with_preload_ratio(0.95) for k in kappas]
    freqs = np.linspace(5, 60, 221)
    curves = aero_curves(motors, [str(k) for k in kappas], 50e-3, freqs, Wing.of_beam(0.147))
    peaks = [freqs[np.nanargmax(c.mass)] for c in curves]
    assert peaks == sorted(peaks)  # the peak moves up in frequency with kappa
    powers = [c.power[np.nanargmax(c.mass)] for c in curves]
    assert powers == sorted(powers)  # and costs more power
    assert all(np.isfinite(c.mass).all() for c in curves)


def test_rig_aero_command(capsys, tmp_path):
    assert rig_main(["aero", "--frequencies", "10Hz:40Hz:31", "--plot",
                     str(tmp_path / "f8.png")]) == 0
    out = capsys.readouterr().out
    assert "Phi = peak-to-peak" in out and (tmp_path / "f8.png").exists()
