"""The swept sine and the response limit, on the simulated rig.

References: the sweep's phase against a numerical integral of its frequency; the linear mode
against Table 1 of the paper (48.2 Hz, eta = 0.04); the response against its limit measured
offline by the tracking filter from the logged signals (not the controller's own estimate).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from analysis.chirp import SweepLaw, tracking_filter
from analysis.swept import swept_response
from rig.files.yamlfile import FileError
from rig.offline.analyze import analyze, step_data
from tests.rig.helpers import protocol_text, run

MOTOR = {"spring": "2370 kN/m", "preload": "0"}


@pytest.mark.parametrize("law", [SweepLaw("log", 5.0, 80.0, 1 / 60),
                                 SweepLaw("log", 80.0, 5.0, 2 / 60),
                                 SweepLaw("linear", 10.0, 30.0, 0.5),
                                 SweepLaw("linear", 30.0, 10.0, 0.5)])
def test_sweep_phase_is_the_integral_of_its_frequency(law):
    for t in (0.0, 1.7, law.duration_s / 2, law.duration_s, law.duration_s + 3.0):
        ref, _ = integrate.quad(lambda s: float(law.frequency(s)), 0, t, limit=200)
        assert float(law.cycles(t)) == pytest.approx(ref, rel=1e-9, abs=1e-9)
    assert float(law.frequency(law.duration_s)) == pytest.approx(law.f_end, rel=1e-12)
    assert float(law.cycles(-2.0)) == pytest.approx(-2.0 * law.f_start)


def test_tracking_filter_reads_a_chirp_amplitude_and_phase():
    rate, law = 4096.0, SweepLaw("log", 10.0, 40.0, 1 / 30)
    t = np.arange(int(law.duration_s * rate)) / rate
    amp = 0.3 + 0.1 * t / t[-1]
    x = amp * np.cos(2 * np.pi * law.cycles(t) + 0.7) + 0.05 * np.cos(6 * np.pi * law.cycles(t))
    est = tracking_filter(x + 0.2, 2 * np.pi * law.cycles(t), rate, 1.0)
    mid = slice(int(2 * rate), t.size - int(2 * rate))
    assert np.max(np.abs(np.abs(est[mid]) - amp[mid])) < 2e-3
    assert np.max(np.abs(np.angle(est[mid]) - 0.7)) < 5e-3


def _sweep_text(steps, **kw):
    return protocol_text(steps, **MOTOR, limits={"base_acceleration": "1 g", "drive": "1 V",
                                                 "response_velocity": "1000 mm/s"}, **kw)


@pytest.mark.slow
def test_swept_sine_finds_table_1_mode(tmp_path):
    """5-80 Hz up and down at 1 oct/min at 0.02 g on the uncompressed beam (linear at this
    level): the fitted linear mode against Table 1 (48.2 Hz, eta 0.04)."""
    text = _sweep_text("- swept_sine: {from: 5 Hz, to: 80 Hz, rate: 1 oct/min, "
                       "direction: both, excitation: 0.02 g}\n")
    result, _, rec, _ = run(tmp_path, text)
    assert result.outcome == "completed", result.reason
    [res] = analyze(rec)
    modes = {m["direction"]: m for m in res.extra["modes"]}
    assert set(modes) == {"up", "down"}
    # the up sweep reads the peak late (above), the down sweep early: their mean cancels it
    assert modes["up"]["natural_frequency_hz"] > modes["down"]["natural_frequency_hz"]
    mean = res.extra["mode_mean"]
    assert mean["natural_frequency_hz"] == pytest.approx(48.2, rel=0.005)
    assert mean["eta"] == pytest.approx(0.04, rel=0.05)
    for m in modes.values():
        assert m["natural_frequency_hz"] == pytest.approx(48.2, rel=0.006)
        assert m["eta"] == pytest.approx(0.04, rel=0.05)
    # transmissibility (beam over base, absolute motion): 0 dB well below the mode, its peak
    # at the mode, and each row's value what its own amplitude and phase columns give
    # (X_r / X_b = j omega V / A for base motion X_b = -A / omega^2)
    for r in res.results:
        w = 2 * math.pi * r["frequency_hz"]
        ratio = w * r["velocity_amplitude_mm_s"] * 1e-3 / (r["base_acceleration_g"] * 9.80665)
        expected = abs(1 + 1j * ratio * np.exp(1j * math.radians(r["velocity_phase_deg"])))
        assert r["transmissibility_db"] == pytest.approx(20 * math.log10(expected), abs=1e-6)
    low = [r["transmissibility_db"] for r in res.results if r["frequency_hz"] < 6]
    assert low and max(abs(x) for x in low) < 0.2
    from rig.planning.steps.swept_analysis import sweep_responses

    for r in sweep_responses(res.data):  # along each sweep (the rows are 1/6 octave apart)
        peak = r.frequency_hz[int(np.argmax(np.abs(r.transmissibility)))]
        assert peak == pytest.approx(modes[r.direction]["natural_frequency_hz"], rel=0.01)
    # the base acceleration was held on its target along the whole sweep
    rows = [r for r in res.results if 6 < r["frequency_hz"] < 78]
    assert max(abs(20 * math.log10(r["base_acceleration_g"] / 0.02)) for r in rows) < 0.5
    # the drive is phase-continuous through the sweep's start, its turn and its end
    d = np.diff(rec.drive)
    assert np.max(np.abs(d)) < 2 * np.pi * 80 / rec.sample_rate_hz * np.max(np.abs(rec.drive))


def _logged_response(rec):
    """Relative velocity amplitude along each sweep, from the logged signals."""
    out = []
    for data, _ in step_data(rec):
        for seg in data.segments:
            if seg.sweep is not None:
                r = swept_response(seg.sweep, seg.drive_index, seg.first_index,
                                   seg.acceleration, seg.velocity, seg.displacement, seg.drive,
                                   data.rate, latency=data.latency, bandwidth_hz=2.0,
                                   frame=data.frame, ac_coupling_hz=data.ac_coupling_hz)
                out.append(r)
    return out


@pytest.mark.slow
def test_response_limit_notches_through_a_resonance(tmp_path):
    """Unlimited, the response passes 18.6 mm/s; limited to 9.3 mm/s (6 dB below) it stays
    within 1 dB of the limit while notched, and the run never aborts."""
    sweep = ("- swept_sine: {from: 30 Hz, to: 70 Hz, rate: 1 oct/min, direction: both, "
             "excitation: 0.02 g}\n")
    limit = 9.3e-3
    (tmp_path / "free").mkdir()
    (tmp_path / "held").mkdir()
    free, _, rec_free, _ = run(tmp_path / "free", _sweep_text(sweep))
    assert free.outcome == "completed"
    peak = max(np.abs(r.velocity).max() for r in _logged_response(rec_free))
    assert 20 * math.log10(peak / limit) > 6.0
    result, _, rec, _ = run(tmp_path / "held", _sweep_text(
        sweep, control="response_limit: {velocity: 9.3 mm/s, rate: 20 dB/s}\n"))
    assert result.outcome == "completed", result.reason
    for r in _logged_response(rec):
        v = np.abs(r.velocity)
        db = 20 * np.log10(v / limit)
        assert db.max() < 1.0
        near = (r.frequency_hz > 47.5) & (r.frequency_hz < 49.0)  # the notch is deepest here
        assert np.all(np.abs(db[near]) < 1.0)
    kinds = [e["kind"] for e in rec.events]
    assert "notch_start" in kinds and "notch_end" in kinds
    deepest = max(e["deepest_db"] for e in rec.events if e["kind"] == "notch_end")
    assert deepest > 5.0
    notched = [c for c in rec.control if c["notch_db"] > 0.1]
    assert notched and all(c["status"] == "notched" for c in notched)
    # its figure draws the limit and where the level was lowered, the amplitude on a log axis
    # and the phase unwrapped; the theory over it is said to be the unnotched level's
    from rig.planning.steps import StepRegistry

    [res] = analyze(rec)
    fig = StepRegistry.default().get(res.kind).figure(res, res.data)
    a1, a2 = fig.axes[:2]
    labels = [ln.get_label() for ln in a1.lines]
    assert "response limit (9.3 mm/s)" in labels
    assert any("at the unnotched level" in lab for lab in labels)
    spans = [p for p in a1.patches if str(p.get_label()).startswith("notched")]
    assert spans and a1.get_yscale() == "log"
    f_notched = [c["frequency_hz"] for c in notched]
    lo, hi = spans[0].get_x(), spans[0].get_x() + spans[0].get_width()
    assert lo <= min(f_notched) + 1e-9 or hi >= max(f_notched) - 1e-9
    for ln in a2.lines:
        assert np.max(np.abs(np.diff(ln.get_ydata()))) < 180  # no wrap


def test_response_limit_must_stay_below_the_abort_limit(tmp_path):
    text = _sweep_text("- dwell: {frequency: 48 Hz, excitation: 0.02 g}\n",
                       control="response_limit: {velocity: 1200 mm/s}\n")
    (tmp_path / "p.yaml").write_text(text)
    from rig.files.protocol import load_protocol

    with pytest.raises(FileError) as e:
        load_protocol(tmp_path / "p.yaml")
    assert "control.response_limit.velocity" in str(e.value)
    assert "abort limit" in str(e.value)
    (tmp_path / "q.yaml").write_text(_sweep_text(
        "- dwell: {frequency: 48 Hz, excitation: 0.02 g}\n",
        control="response_limit: {velocity: 10 mm/s, displacement: 0.1 mm}\n"))
    with pytest.raises(FileError, match="exactly one"):
        load_protocol(tmp_path / "q.yaml")


def test_sweep_rate_must_say_its_law(tmp_path):
    (tmp_path / "p.yaml").write_text(_sweep_text(
        "- swept_sine: {from: 5 Hz, to: 80 Hz, rate: 1 dB/s, excitation: 0.02 g}\n"))
    from rig.files.protocol import load_protocol

    with pytest.raises(FileError, match="oct/min"):
        load_protocol(tmp_path / "p.yaml")
