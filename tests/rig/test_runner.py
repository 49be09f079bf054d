"""Running protocols on the simulated rig: control accuracy, limits, faults, interruptions."""

import os
import signal
from dataclasses import replace

import numpy as np
import pytest

from analysis.prediction import predict_curve
from analysis.recording import read
from rig.offline.analyze import analyze
from rig.run.prompts import AutoConfirm
from sim.motor import paper_motor
from tests.rig.helpers import make_run, protocol_text, run


def control_errors(rec, segments=("sweep",), min_mn=1.0):
    p = float(rec.metadata["run"]["participation_kg"])
    out = []
    for c in rec.control:
        if c["segment"] not in segments or c["target_g"] is None:
            continue
        if c["target_g"] * 9.80665 * p * 1e3 <= min_mn or c["measured_g"] <= 0:
            continue
        out.append((c["t"], 20 * np.log10(c["measured_g"] / c["target_g"])))
    return np.array(out)


def assert_ramped_to_zero(rec, backend, ramp_s=1.0):
    """The drive ends at 0 V and never steps: consecutive samples differ by no more than the
    sine's own slope at the largest amplitude plus the ramp's."""
    assert backend.output_voltage == 0.0
    d = rec.drive
    assert np.all(np.abs(d[-256:]) < 1e-12)
    peak = np.max(np.abs(d))
    f = max(c["frequency_hz"] for c in rec.control) if rec.control else 50.0
    max_step = 2 * np.pi * f / rec.sample_rate_hz * peak * 1.05 + 1e-9
    assert np.max(np.abs(np.diff(d))) <= max_step


@pytest.fixture(scope="module")
def paper_sweep_run(tmp_path_factory):
    """The paper's sweep: 16 Hz, 0 -> 40 mN -> 0 at 0.003 Hz, kappa 0.0053, preload 0.95."""
    tmp = tmp_path_factory.mktemp("sweep")
    text = protocol_text("""\
        - prompt: confirm
        - level_sweep: {frequency: 16 Hz, excitation: {from: 0 mN, to: 40 mN},
                        modulation_frequency: 0.003 Hz, cycles: 1}
        """)
    return run(tmp, text)


@pytest.mark.slow
def test_sweep_holds_the_target_within_half_a_db(paper_sweep_run):
    result, backend, rec, _ = paper_sweep_run
    assert result.outcome == "completed" and rec.complete and rec.outcome == "completed"
    err = control_errors(rec)
    assert err.shape[0] > 4000
    settled = err[err[:, 0] > 2.0]  # after the loop check and the tracker's first window
    assert np.max(np.abs(settled[:, 1])) < 0.5
    assert_ramped_to_zero(rec, backend)


@pytest.mark.slow
def test_analyze_agrees_with_predict_on_the_stable_branches(paper_sweep_run):
    _, _, rec, _ = paper_sweep_run
    steps = analyze(rec)
    sweep = next(s for s in steps if s.kind == "level_sweep")
    motor = paper_motor(spring_stiffness=42.1e3, preload_ratio=0.95)
    branches = predict_curve(motor, 16.0, 41e-3, points=600)
    # the stable stretches of every branch, each monotonic in excitation
    pieces = []
    for b in branches:
        st = b.stable & b.orbit_found
        edges = np.flatnonzero(np.diff(np.concatenate([[0], st.astype(int), [0]])))
        for lo, hi in zip(edges[::2], edges[1::2], strict=True):
            if hi - lo >= 2:
                xs, ys = b.excitation[lo:hi], b.velocity_amplitude[lo:hi]
                order = np.argsort(xs)
                pieces.append((xs[order], ys[order]))
    jumps = [j["excitation_mN"] for j in sweep.jumps]
    assert any(j["direction"] == "up" for j in sweep.jumps)
    assert any(j["direction"] == "down" for j in sweep.jumps)
    checked = 0
    for w in sweep.windows:
        f = w["excitation_mN"] * 1e-3
        if f < 1e-3 or any(abs(w["excitation_mN"] - j) < 1.0 for j in jumps):
            continue
        cands = []
        for xs, ys in pieces:
            if xs[0] <= f <= xs[-1]:
                cands.append(float(np.interp(f, xs, ys)))
        if not cands:
            continue
        v = w["velocity_amplitude_mm_s"] * 1e-3
        best = min(cands, key=lambda c: abs(c - v))
        assert abs(v - best) / best < 0.05, (w, best)
        checked += 1
    assert checked > 1000


@pytest.mark.slow
def test_dwell_reaches_its_target_within_the_settle_time_and_holds(tmp_path):
    text = protocol_text("""\
        - dwell: {frequency: 26 Hz, excitation: 30.4 mN, settle: 3 s, record: 5 s}
        """, spring="337 kN/m", preload="1.10")
    result, backend, rec, _ = run(tmp_path, text)
    assert result.outcome == "completed"
    err = control_errors(rec, segments=("record",))
    assert err.size and np.max(np.abs(err[:, 1])) < 0.25
    settle = control_errors(rec, segments=("settle",))
    assert abs(settle[-1, 1]) < 0.25  # on target by the end of the settle time
    steps = analyze(rec)
    dwell = next(s for s in steps if s.kind == "dwell")
    assert dwell.results[0]["excitation_mN"] == pytest.approx(30.4, rel=0.01)
    assert_ramped_to_zero(rec, backend)


SWEEP = """\
    - level_sweep: {frequency: 16 Hz, excitation: {from: 0 mN, to: 40 mN},
                    modulation_frequency: 0.02 Hz, cycles: 1}
    """
DWELL = """\
    - dwell: {frequency: 16 Hz, excitation: 20 mN, settle: 2 s, record: 10 s}
    """


def check_abort(result, backend, rec, words, outcome="aborted"):
    assert result.outcome == outcome, result.reason
    assert words in result.reason
    assert rec.complete and rec.outcome == outcome and words in rec.end["reason"]
    kinds = [e["kind"] for e in rec.events]
    assert kinds[-1] == "run_end"
    assert_ramped_to_zero(rec, backend)


def test_acceleration_limit_aborts(tmp_path):
    runner, backend, log = make_run(tmp_path, protocol_text(SWEEP))
    runner.safety.limits = replace(runner.safety.limits, base_acceleration=0.3 * 9.80665)
    result = runner.run()
    check_abort(result, backend, read(log), "base acceleration")


def test_velocity_limit_aborts(tmp_path):
    runner, backend, log = make_run(tmp_path, protocol_text(SWEEP))
    runner.safety.limits = replace(runner.safety.limits, response_velocity=0.05)
    result = runner.run()
    check_abort(result, backend, read(log), "response velocity")


def test_drive_limit_holds_and_a_starved_loop_aborts_at_the_drive_limit(tmp_path):
    # the amplifier clips at 0.1 V: the controller saturates at its drive limit, the
    # acceleration cannot follow the target: an alarm, then after the rig file's hold time
    # (1 s by default) the abort, which names the drive limit
    text = protocol_text(DWELL, limits={"base_acceleration": "2 g", "drive": "0.3 V",
                                        "response_velocity": "2500 mm/s"})
    result, backend, rec, _ = run(tmp_path, text, spec="sim:faults=amplifier_clip@2.5s=0.1")
    check_abort(result, backend, rec, "drive limit reached: the drive at its limit of 0.3 V")
    assert any(e["kind"] == "alarm" and "at its limit" in e["message"] for e in rec.events)
    at_limit = [c for c in rec.control if c.get("saturated")]
    assert at_limit and rec.control[-1]["t"] - at_limit[0]["t"] >= 1.0 - 0.07  # a block
    assert np.max(np.abs(rec.drive)) <= 0.3 * (1 + 1e-6)  # the log keeps float32 volts


def test_vibrometer_overrange_aborts(tmp_path):
    def small_range(cfg):
        return replace(cfg, vibrometer=replace(cfg.vibrometer, velocity_scale=0.005))

    result, backend, rec, _ = run(tmp_path, protocol_text(SWEEP), sim=small_range)
    check_abort(result, backend, rec, "sensor overrange: vibrometer velocity")


def test_accelerometer_fault_aborts(tmp_path):
    result, backend, rec, _ = run(tmp_path, protocol_text(SWEEP),
                                  spec="sim:faults=accel_open@5s")
    check_abort(result, backend, rec, "sensor fault: accelerometer")


def test_open_loop_fails_the_loop_check(tmp_path):
    # the amplifier passes nothing from the start: the loop check finds no acceleration
    result, backend, rec, _ = run(tmp_path, protocol_text(SWEEP),
                                  spec="sim:faults=amplifier_clip@0s=0.00001")
    check_abort(result, backend, rec, "loop check failed: loop open")
    assert not any(e["kind"] == "segment" and e["segment"]["label"] == "sweep" for e in rec.events)


def test_open_loop_mid_run_aborts(tmp_path):
    result, backend, rec, _ = run(tmp_path, protocol_text(DWELL),
                                  spec="sim:faults=amplifier_clip@6s=0.00001")
    assert result.outcome == "aborted"
    assert any(w in result.reason for w in ("loop open", "out of tolerance",
                                              "drive limit reached"))
    check_abort(result, backend, rec, result.reason.split(":")[0])


def test_ctrl_c_mid_sweep_ramps_down_and_marks_the_log_interrupted(tmp_path):
    def progress(p):
        if p.elapsed_s > 20 and not fired:
            fired.append(True)
            os.kill(os.getpid(), signal.SIGINT)

    fired = []
    result, backend, rec, _ = run(tmp_path, protocol_text(SWEEP), progress=progress,
                                  handle_signals=True)
    assert fired
    check_abort(result, backend, rec, "interrupted by SIGINT", outcome="interrupted")
    assert rec.duration_s < 30
    assert any(e["kind"] == "ramp_down" for e in rec.events)


def test_sigterm_is_handled_like_ctrl_c(tmp_path):
    def progress(p):
        if p.elapsed_s > 10 and not fired:
            fired.append(True)
            os.kill(os.getpid(), signal.SIGTERM)

    fired = []
    result, backend, rec, _ = run(tmp_path, protocol_text(SWEEP), progress=progress,
                                  handle_signals=True)
    check_abort(result, backend, rec, "interrupted by SIGTERM", outcome="interrupted")


def test_an_exception_in_the_loop_ramps_down_and_logs_the_error(tmp_path):
    runner, backend, log = make_run(tmp_path, protocol_text(SWEEP))
    measure = runner.controller.measure

    def failing(accel, first_index):  # the engine's own code fails once, 8 s into the run
        if first_index > 8 * runner.rate and not failed:
            failed.append(first_index)
            raise RuntimeError("controller crashed")
        return measure(accel, first_index)

    failed = []

    runner.controller.measure = failing
    with pytest.raises(RuntimeError, match="controller crashed"):
        runner.run()
    rec = read(log)
    assert rec.complete and rec.outcome == "error" and "controller crashed" in rec.end["reason"]
    assert_ramped_to_zero(rec, backend)


def test_a_subscriber_that_raises_stops_the_run_with_a_ramp_and_the_log_says_which(tmp_path):
    # (before the engine and its subscribers, an exception in the progress callback escaped
    # from the run; now a subscriber's exception is caught, recorded and ramps the run down)
    def progress(p):
        if p.elapsed_s > 8:
            raise RuntimeError("display crashed")

    runner, backend, log = make_run(tmp_path, protocol_text(SWEEP), progress=progress)
    result = runner.run()
    rec = read(log)
    assert result.outcome == "error" and "display crashed" in result.reason
    assert rec.complete and rec.outcome == "error" and "display crashed" in rec.end["reason"]
    assert "ProgressTracker" in rec.end["reason"]
    assert any(e["kind"] == "subscriber_failed" for e in rec.events)
    assert_ramped_to_zero(rec, backend)


def test_a_device_error_ends_the_run_with_its_code(tmp_path):
    result, backend, rec, _ = run(tmp_path, protocol_text(SWEEP),
                                  spec="sim:faults=device_error@7s=-200361")
    assert result.outcome == "error" and "-200361" in result.reason
    assert rec.complete and rec.outcome == "error"
    assert backend.output_voltage == 0.0


def test_a_declined_prompt_stops_before_any_drive(tmp_path):
    class No(AutoConfirm):
        def answer(self):
            return False

    text = protocol_text("    - prompt: set the micrometer\n" + SWEEP)
    result, backend, rec, _ = run(tmp_path, text, prompter=No())
    assert result.outcome == "aborted" and "declined" in result.reason
    assert np.all(rec.drive == 0.0)


@pytest.mark.slow
def test_stepped_sine_and_ring_down(tmp_path):
    text = protocol_text("""\
        - stepped_sine: {frequencies: [16 Hz, 20 Hz], excitation: 5 mN, settle: 2 s,
                         record: 2 s}
        - ring_down: {frequency: 48 Hz, excitation: 2 mN, settle: 2 s, record: 2 s}
        """, spring="2370 kN/m", preload="0")
    result, backend, rec, _ = run(tmp_path, text)
    assert result.outcome == "completed", result.reason
    steps = analyze(rec)
    stepped = next(s for s in steps if s.kind == "stepped_sine")
    assert [round(r["frequency_hz"]) for r in stepped.results] == [16, 20]
    for r in stepped.results:
        assert r["excitation_mN"] == pytest.approx(5.0, rel=0.02)
    ring = next(s for s in steps if s.kind == "ring_down")
    # eta_a = 1 adds some drag at the start of the decay; the viscous eta dominates
    decay = next(r for r in ring.results if "eta" in r)
    assert decay["eta"] == pytest.approx(0.04, rel=0.15)
