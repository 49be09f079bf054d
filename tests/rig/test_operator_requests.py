"""The operator's hold, resume and level steps (rig.run.operator_requests), asked at chosen
moments of the simulated rig's virtual clock by a subscriber (the engine's own thread), as the
live view's services ask them.

References are independent of the code under test: the base acceleration's amplitude is fitted
to the raw samples by least squares, and the reader's reconstruction of the target (from the
log's hold, resume and level events) is checked against the targets the controller itself
published on /control while it ran."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.recording import read
from rig.offline.analyze import step_data
from rig.run.records import ControlUpdate, InputBlock, SegmentStart
from tests.rig.helpers import make_run, protocol_text

RATE = 4096.0


class AskAt:
    """Asks the engine's requests at times (s) from the start of a segment, by its label:
    ``[(label, t, name), ...]`` (the label's first segment; "" for the run's start)."""

    def __init__(self, plan: list[tuple[str, float, str]]):
        self.plan = list(plan)
        self.engine = None
        self.starts: dict[str, int] = {"": 0}  # input index at each label's first start
        self.answers: list[tuple[str, bool, str]] = []
        self.targets: list[tuple[int, float]] = []  # (input index, target m/s^2)

    def __call__(self, record):
        if isinstance(record, SegmentStart):
            self.starts.setdefault(record.segment.label, record.index)
        if isinstance(record, ControlUpdate):
            self.targets.append((record.index, record.state.target))
        if isinstance(record, InputBlock):
            now = record.block.index + record.block.n
            due = [p for p in self.plan if p[0] in self.starts and
                   now >= self.starts[p[0]] + p[1] * RATE]
            for p in due:
                self.plan.remove(p)
                ok, answer = self.engine.requests.ask(p[2], "test")
                self.answers.append((p[2], ok, answer))


def _run(tmp_path, steps: str, plan):
    asker = AskAt(plan)
    runner, _, log = make_run(tmp_path, protocol_text(steps), subscribers=[asker])
    asker.engine = runner
    result = runner.run()
    return result, read(log), asker, runner


def _amplitude(x: np.ndarray, f: float, t: np.ndarray) -> float:
    """Least-squares amplitude of the component at ``f`` (with a mean)."""
    a = np.column_stack([np.cos(2 * np.pi * f * t), np.sin(2 * np.pi * f * t), np.ones_like(t)])
    c = np.linalg.lstsq(a, x, rcond=None)[0]
    return float(np.hypot(c[0], c[1]))


def test_a_hold_stops_the_ramp_where_it_is_and_the_log_says_how_long(tmp_path):
    # a 20 s triangle 0 -> 4 -> 0 mN at 16 Hz; held from 6 s to 10 s into it
    steps = "- level_sweep: {frequency: 16 Hz, excitation: {from: 0 mN, to: 4 mN}, " \
            "modulation_frequency: 0.05 Hz, cycles: 1}\n"
    result, rec, asker, _ = _run(tmp_path, steps, [("sweep", 6.0, "hold"),
                                                   ("sweep", 10.0, "resume")])
    assert result.outcome == "completed", result.reason
    assert [a[:2] for a in asker.answers] == [("hold", True), ("resume", True)]
    hold = next(e for e in rec.events if e["kind"] == "hold")
    resume = next(e for e in rec.events if e["kind"] == "resume")
    held = resume["held_samples"]
    assert held == resume["drive_index"] - hold["drive_index"]
    assert held == pytest.approx(4.0 * RATE, abs=2 * 256)
    # the controller's own target stood still while held (after its latency) ...
    lat = rec.run.ai_latency_samples
    idx = np.array([i for i, _ in asker.targets])
    tgt = np.array([v for _, v in asker.targets])
    inside = (idx > hold["drive_index"] + lat + 1024) & (idx < resume["drive_index"] - 1024)
    assert inside.sum() > 20
    assert np.ptp(tgt[inside]) < 1e-9 * tgt[inside].max()
    # ... and the segment lasted the plan plus the hold
    seg = next(s for s in rec.segments if s.segment.kind == "control" and s.holds)
    planned = next(e["samples"] for e in rec.events if e["kind"] == "segment" and
                   e["drive_index"] == seg.drive_index)  # as the segment's own event says
    assert seg.samples == planned + held
    # the reader's schedule (the envelope with the hold taken out) is what the controller
    # targeted, sample for sample of its updates
    data, _ = step_data(rec)[0]
    rs = next(s for s in data.segments if s.holds)
    recon = rs.target(data.latency, data.rate)
    cols = np.searchsorted(rs.first_index + np.arange(rs.t.size), idx)
    ok = (idx >= rs.first_index) & (cols < rs.t.size)
    # a ControlUpdate's target is the one for the block its window ends in: compare loosely
    assert np.max(np.abs(recon[cols[ok]] - tgt[ok])) < 0.02 * tgt.max()


def test_level_steps_scale_the_measured_acceleration_and_clear_at_the_steps_end(tmp_path):
    # a dwell at 5 mN recorded 14 s: +1 dB twice at 2 s of the record, -1 dB at 8 s
    steps = ("- dwell: {frequency: 26 Hz, excitation: 5 mN, settle: 2 s, record: 14 s}\n"
             "- dwell: {frequency: 26 Hz, excitation: 5 mN, settle: 1 s, record: 3 s}\n")
    plan = [("record", 2.0, "level_up"), ("record", 2.0, "level_up"),
            ("record", 8.0, "level_down")]
    result, rec, asker, _ = _run(tmp_path, steps, plan)
    assert result.outcome == "completed", result.reason
    assert all(ok for _, ok, _ in asker.answers), asker.answers
    levels = [e for e in rec.events if e["kind"] == "level"]
    assert [e["offset_db"] for e in levels] == [1.0, 2.0, 1.0, 0.0]  # cleared at step end
    acc = rec.channel("base_acceleration")
    t = rec.index / rec.sample_rate_hz
    start = asker.starts["record"] / RATE

    def amp(t0, t1, origin=start):
        m = (t > origin + t0) & (t < origin + t1)
        return _amplitude(acc[m], 26.0, t[m])

    before = amp(0.2, 1.9)
    assert amp(5.0, 7.9) / before == pytest.approx(10 ** (2 / 20), rel=0.01)
    assert amp(11.0, 13.9) / before == pytest.approx(10 ** (1 / 20), rel=0.01)
    # the second dwell runs as planned
    second = [e for e in rec.events if e["kind"] == "step_start"][1]["t"]
    assert amp(t[-1] - second - 4.5, t[-1] - second - 2.5, second) == \
        pytest.approx(before, rel=0.01)
    # the reader's target carries the offset: x10^(1/20) late in the record, x1 early
    data, _ = step_data(rec)[0]
    record = next(s for s in data.segments if s.label == "record")
    recon = record.target(data.latency, data.rate)
    early, late = record.t < start + 1.9, record.t > start + 11
    assert np.ptp(recon[early]) == 0 and np.ptp(recon[late]) < 1e-12 * recon.max()
    assert recon[late][0] / recon[early][0] == pytest.approx(10 ** (1 / 20), rel=1e-9)


def test_requests_that_cannot_apply_are_refused_with_the_reason(tmp_path):
    steps = ("- swept_sine: {from: 20 Hz, to: 24 Hz, rate: 4 oct/min, direction: up, "
             "excitation: 0.02 g}\n"
             "- dwell: {frequency: 26 Hz, excitation: 1 mN, settle: 1 s, record: 3 s}\n")
    plan = [("", 0.5, "resume"), ("", 0.5, "hold"),
            *[("record", 0.5 + 0.2 * k, "level_up") for k in range(8)]]
    result, rec, asker, runner = _run(tmp_path, steps, plan)
    assert result.outcome == "completed", result.reason
    said = dict((name, (ok, text)) for name, ok, text in asker.answers[:2])
    assert said["resume"] == (False, "nothing is held")
    assert said["hold"][0] is False and said["hold"][1].startswith("cannot hold: ")
    ups = [a for a in asker.answers if a[0] == "level_up"]
    assert [ok for _, ok, _ in ups] == [True] * 6 + [False] * 2, ups
    assert "at most +6 dB" in ups[-1][2]
    assert [e["offset_db"] for e in rec.events if e["kind"] == "level"][-1] == 0.0
    assert runner.requests.offset.db == 0.0


@pytest.mark.slow
def test_a_held_sweep_keeps_its_frequency_and_level_and_goes_on_along_its_law(tmp_path):
    from scipy.optimize import minimize_scalar

    steps = "- swept_sine: {from: 20 Hz, to: 30 Hz, rate: 2 oct/min, excitation: 0.05 g}\n"
    result, rec, asker, _ = _run(tmp_path, steps, [("sweep up", 5.0, "hold"),
                                                   ("sweep up", 9.0, "resume")])
    assert result.outcome == "completed", result.reason
    assert [a[:2] for a in asker.answers] == [("hold", True), ("resume", True)]
    hold = next(e for e in rec.events if e["kind"] == "hold")
    resume = next(e for e in rec.events if e["kind"] == "resume")
    # each command logged with the wall-clock time it was asked, in order
    assert hold["client"] == resume["client"] == "test"
    assert hold["wall_utc"].endswith("Z") and hold["wall_utc"] <= resume["wall_utc"]
    seg = next(s for s in rec.segments if s.segment.label == "sweep up")
    from analysis.chirp import SweepLaw

    sw = seg.segment.sweep
    law = SweepLaw(sw.law, sw.f_start, sw.f_end, sw.rate)
    rate = rec.sample_rate_hz
    f_held = float(law.frequency((hold["drive_index"] - seg.drive_index) / rate))
    # the base acceleration over the hold (after the latency and a window), fitted offline
    lat = rec.run.ai_latency_samples
    lo, hi = hold["drive_index"] + lat + 2048, resume["drive_index"] + lat
    cols = (rec.index >= lo) & (rec.index < hi)
    x, t = rec.channel("base_acceleration")[cols], rec.index[cols] / rate
    best = minimize_scalar(lambda f: -_amplitude(x, f, t), bounds=(f_held - 0.1, f_held + 0.1),
                           method="bounded", options={"xatol": 1e-5})
    assert best.x == pytest.approx(f_held, abs=0.01)  # the frequency held
    assert abs(20 * np.log10(_amplitude(x, f_held, t) / (0.05 * 9.80665))) < 0.1  # the level
    # the sweep went on along its law: it lasted the plan plus the hold and ended at 30 Hz
    planned = next(e["samples"] for e in rec.events if e["kind"] == "segment" and
                   e["drive_index"] == seg.drive_index)
    assert seg.samples == planned + resume["held_samples"]
    data, _ = step_data(rec)[0]
    from rig.planning.steps.swept_analysis import sweep_responses

    [r] = sweep_responses(data)
    # the filter's guard (2 s at its 1 Hz bandwidth) is left out at the end, as for any sweep
    assert r.frequency_hz.max() == pytest.approx(float(law.frequency(law.duration_s - 2.0)),
                                                 rel=0.01)
    assert np.all(np.diff(r.frequency_hz) >= -1e-9)  # never backwards: held, then on
    near = np.abs(r.frequency_hz - f_held) < 0.01
    assert near.sum() > 5  # the analysis sees the hold's points at the frequency held
    assert np.all(np.abs(np.abs(r.acceleration[near]) / (0.05 * 9.80665) - 1) < 0.02)
