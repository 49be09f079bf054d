"""The engine and its stream: subscribers and step types plugged in from outside, failing
subscribers isolated, channels by role, and the package boundaries the redesign promised."""

import ast
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from drivers.base import BackendInfo, Block, ChannelInfo, Role
from rig.files.schema import Frequency, Level, Model, Q
from rig.offline.analyze import analyze
from rig.planning.plan import Segment
from rig.planning.steps import StepRegistry, StepType
from rig.planning.steps.base import StepResult
from rig.run.programs import Envelope, SineControl
from rig.run.records import (
    ControlUpdate,
    DriveBlock,
    Event,
    InputBlock,
    ResponseWindow,
    RunEnd,
    RunStart,
    SegmentEnd,
    SegmentStart,
)
from tests.rig.helpers import WrappedBackend, protocol_text, run
from tests.rig.test_runner import assert_ramped_to_zero

ROOT = Path(__file__).resolve().parents[2]
DWELL = """\
    - dwell: {frequency: 16 Hz, excitation: 10 mN, settle: 1 s, record: 2 s}
    """


class Counter:
    """A throw-away subscriber: counts the records and checks the stream's order."""

    name = "counter"
    essential = False

    def __init__(self):
        self.kinds = []
        self.inputs = []
        self.drives = []

    def __call__(self, record):
        self.kinds.append(type(record).__name__)
        if isinstance(record, InputBlock):
            self.inputs.append((record.block.index, record.block.n))
        elif isinstance(record, DriveBlock):
            self.drives.append((record.index, record.samples.size))


# ---- a throw-away step type, defined here and registered from the test ----------------------


class TwoLevelStep(Model):
    frequency: Frequency
    low: Level
    high: Level
    hold: Q("time", unit="s", gt=0, le=60) = "2 s"


class TwoLevel(StepType):
    """Hold a low then a high level at one frequency; report the excitation of each."""

    name = "two_level"
    model = TwoLevelStep

    def segments(self, step, ctx):
        f = step.frequency
        lo, hi = ctx.acceleration(step.low), ctx.acceleration(step.high)
        return [ctx.check(f, min(ctx.check_level, lo), ctx.check_time),
                ctx.ramp("ramp up", f, min(ctx.check_level, lo), lo),
                Segment(SineControl(f, Envelope("hold", lo)), "low", step.hold),
                ctx.ramp("step up", f, lo, hi),
                Segment(SineControl(f, Envelope("hold", hi)), "high", step.hold),
                ctx.ramp("ramp down", f, hi, 0.0)]

    def levels(self, step, ctx):
        m = ctx.motor
        return (m.modal_force(ctx.acceleration(step.low)),
                m.modal_force(ctx.acceleration(step.high)))

    def analyze(self, data):
        from analysis.steady import base_acceleration_amplitude

        res = StepResult(data.index, data.kind, data.summary, data.frequency_hz)
        for seg in data.segments:
            a1 = base_acceleration_amplitude(seg.acceleration, data.rate, seg.frequency_hz,
                                             first_index=seg.first_index,
                                             ac_coupling_hz=data.ac_coupling_hz)
            res.results.append({"label": seg.label,
                                "excitation_mN": data.participation * a1 * 1e3})
        return res


def test_a_throwaway_subscriber_and_step_type_run_on_the_simulated_rig(tmp_path):
    steps = StepRegistry.default()
    steps.register(TwoLevel())
    counter = Counter()
    text = protocol_text("""\
        - two_level: {frequency: 20 Hz, low: 5 mN, high: 15 mN, hold: 3 s}
        """, spring="337 kN/m", preload="0.75")
    result, backend, rec, engine = run(tmp_path, text, subscribers=[counter], steps=steps)
    assert result.outcome == "completed", result.reason
    # the stream: one start first, one end last, inputs and drives contiguous
    assert counter.kinds[0] == "RunStart" and counter.kinds[-1] == "RunEnd"
    assert counter.kinds.count("RunStart") == 1 and counter.kinds.count("RunEnd") == 1
    for kind in ("DriveBlock", "InputBlock", "ControlUpdate", "SegmentStart", "SegmentEnd",
                 "Event", "ResponseWindow"):
        assert kind in counter.kinds, kind
    for seq in (counter.inputs, counter.drives):
        starts = np.array([i for i, _ in seq])
        ns = np.array([n for _, n in seq])
        assert starts[0] == 0 and np.array_equal(starts[1:], np.cumsum(ns)[:-1])
    # the drive runs queue_blocks ahead of the inputs
    assert len(counter.drives) - len(counter.inputs) == engine.queue_blocks
    # the new step's own analysis, through rig analyze's loop
    (res,) = [r for r in analyze(rec, steps) if r.kind == "two_level"]
    got = {r["label"]: r["excitation_mN"] for r in res.results}
    assert got["low"] == pytest.approx(5.0, rel=0.02)
    assert got["high"] == pytest.approx(15.0, rel=0.02)
    # the default registry does not know it: analyze says so instead of failing
    (other,) = [r for r in analyze(rec) if r.kind == "two_level"]
    assert "not installed" in other.note
    assert_ramped_to_zero(rec, backend)


# ---- failing subscribers ------------------------------------------------------------------


class Raises:
    def __init__(self, essential, after_s=None):
        self.essential = essential
        self.name = f"raiser-{'essential' if essential else 'view'}"
        self.after_s = after_s

    def __call__(self, record):
        if self.after_s is None or (isinstance(record, InputBlock)
                                    and record.block.index > self.after_s * 4266):
            raise OSError(28, "No space left on device")


def test_a_view_that_raises_on_every_record_is_detached_and_the_run_completes(tmp_path):
    result, backend, rec, _ = run(tmp_path, protocol_text(DWELL),
                                  subscribers=[Raises(essential=False)])
    assert result.outcome == "completed", result.reason
    assert rec.complete and rec.outcome == "completed"
    assert any("raiser-view" in f for f in rec.end_meta.failures)
    failed = [e for e in rec.events if e["kind"] == "subscriber_failed"]
    assert len(failed) == 1 and failed[0]["subscriber"] == "raiser-view"
    assert "No space left" in failed[0]["message"]
    assert_ramped_to_zero(rec, backend)


def test_an_essential_subscriber_that_raises_on_every_record_stops_before_any_drive(tmp_path):
    result, backend, rec, _ = run(tmp_path, protocol_text(DWELL),
                                  subscribers=[Raises(essential=True)])
    assert result.outcome == "error" and "raiser-essential" in result.reason
    assert rec.complete and rec.outcome == "error" and "raiser-essential" in rec.end["reason"]
    assert rec.drive.size == 0  # nothing was driven
    assert backend.output_voltage == 0.0


def test_an_essential_subscriber_failing_mid_run_ramps_down(tmp_path):
    result, backend, rec, _ = run(tmp_path, protocol_text(DWELL),
                                  subscribers=[Raises(essential=True, after_s=3.0)])
    assert result.outcome == "error" and "No space left" in result.reason
    assert rec.complete and rec.outcome == "error"
    assert np.max(np.abs(rec.drive)) > 0.05  # it was driving when it failed
    assert any(e["kind"] == "ramp_down" for e in rec.events)
    assert_ramped_to_zero(rec, backend)


# ---- channels by role ---------------------------------------------------------------------


class ExtraChannel(WrappedBackend):
    """The simulated rig behind another channel order and a fourth channel (a microphone)."""

    def __init__(self, inner):
        super().__init__(inner)
        self.order = (2, 0, 1)  # displacement, acceleration, velocity
        mic = ChannelInfo("microphone", "Pa", 20.0, 0.0, Role.OTHER)
        chans = (*(inner.info.channels[i] for i in self.order), mic)
        self.info = replace(inner.info, channels=chans)

    def read(self, n, timeout=10.0):
        blk = self._b.read(n, timeout)
        hum = 0.01 * np.sin(np.arange(blk.index, blk.index + n) * 0.3)
        data = np.vstack([blk.data[list(self.order)], hum])
        return Block(blk.index, data, np.append(blk.flags[list(self.order)], 0))


@pytest.mark.slow
def test_a_backend_with_a_fourth_channel_in_another_order_needs_no_engine_edits(tmp_path):
    text = protocol_text(DWELL, spring="337 kN/m", preload="0.75")
    (tmp_path / "ref").mkdir()
    (tmp_path / "other").mkdir()
    _, _, ref, _ = run(tmp_path / "ref", text)
    result, backend, rec, _ = run(tmp_path / "other", text, wrap=ExtraChannel)
    assert result.outcome == "completed", result.reason
    assert rec.channels == ["displacement", "acceleration", "velocity", "microphone"]
    assert rec.channel_meta["microphone"].role == "other"
    np.testing.assert_allclose(rec.channel(Role.OTHER)[:5],
                               0.01 * np.sin(np.arange(5) * 0.3), atol=1e-12)
    # the controller, the live response and rig analyze see the same physics as with the
    # simulator's own order: the same drive, the same results
    np.testing.assert_array_equal(rec.drive, ref.drive)
    got = next(r for r in analyze(rec) if r.kind == "dwell").results[0]
    want = next(r for r in analyze(ref) if r.kind == "dwell").results[0]
    assert got["excitation_mN"] == pytest.approx(want["excitation_mN"], rel=1e-12)
    assert got["velocity_amplitude_mm_s"] == pytest.approx(want["velocity_amplitude_mm_s"],
                                                           rel=1e-12)
    assert rec.response == ref.response
    assert_ramped_to_zero(rec, backend)


# ---- the boundaries of the redesign -------------------------------------------------------


def _imports(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
    return out


def test_the_engine_imports_no_subscriber():
    imported = _imports(ROOT / "rig" / "run" / "engine.py")
    for sub in ("rig.subscribers.recorder", "rig.subscribers.console",
                "rig.subscribers.live_response", "analysis.recording"):
        assert sub not in imported, sub


def test_no_string_key_lookups_into_backend_settings_in_rig():
    for f in (ROOT / "rig").rglob("*.py"):
        text = f.read_text()
        assert ".settings[" not in text and ".settings.get(" not in text, f


def test_no_module_is_over_400_lines():
    big = [f"{f.relative_to(ROOT)}: {n}" for pkg in ("rig", "drivers", "sim", "analysis")
           for f in (ROOT / pkg).rglob("*.py")
           if (n := len(f.read_text().splitlines())) > 400]
    assert not big, big


def test_records_are_all_known_to_the_recorder():
    from rig.subscribers.recorder import Recorder

    handled = set(Recorder("unused.mcap")._handlers)
    assert handled == {RunStart, DriveBlock, InputBlock, ControlUpdate, ResponseWindow, Event,
                       SegmentStart, SegmentEnd, RunEnd}


def test_info_fields_are_typed():
    fields = BackendInfo.__dataclass_fields__
    for name in ("simulated", "virtual_clock", "vibrometer_frame", "rest_displacement_m"):
        assert name in fields


def test_the_live_responses_window_is_the_latest_samples_whatever_the_blocks():
    """rig.subscribers.live_response.Latest against the concatenation it replaces, with blocks of
    every
    size (one longer than the window) and a reset."""
    from rig.subscribers.live_response import Latest

    rng = np.random.default_rng(5)
    for size in (7, 100):
        latest, ref = Latest(3, size), np.zeros((3, 0))
        for n in [*rng.integers(1, 40, 60), 3 * size, 1, 2 * size, *rng.integers(1, 9, 30)]:
            block = rng.normal(size=(3, int(n)))
            latest.append(block)
            ref = np.concatenate([ref, block], axis=1)[:, -size:]
            assert latest.full == (ref.shape[1] == size)
            assert np.array_equal(latest.view(), ref)


@pytest.mark.parametrize("env", [Envelope("hold", 3.0), Envelope("ramp", 1.0, 5.0, 12.5),
                                 Envelope("ramp", 2.0, 0.0, 0.0),
                                 Envelope("triangle", 0.5, 4.0, 333.3, 0.003)])
def test_an_envelope_at_one_time_is_its_array_form_to_the_bit(env):
    t = np.concatenate([np.random.default_rng(3).uniform(-50, 700, 2000), [0.0, 12.5, 1e-12]])
    want = env(t)
    assert [env.at(float(x)) for x in t] == want.tolist()
    if env.shape == "triangle":  # a -> b over half a period, back to a
        f = env.frequency_hz
        assert [env.at(x / f) for x in (0.0, 0.25, 0.5, 1.0)] == pytest.approx(
            [0.5, 2.25, 4.0, 0.5], rel=1e-12)
