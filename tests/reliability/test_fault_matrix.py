"""The fault matrix: every fault the simulated backend can inject ends the run in a defined
state: an abort with a ramp and a reason, or, where continuing is safe, a continued run with
the event logged. The drive ends at 0 V and the log is complete in every case. (README table.)
"""

from dataclasses import replace

import numpy as np
import pytest

from tests.rig.helpers import protocol_text, run

DWELL = """\
    - dwell: {frequency: 16 Hz, excitation: 20 mN, settle: 2 s, record: 8 s}
    """


def small_velocity_range(cfg):
    # 5 mm/s/V: the response overranges the vibrometer as the drive comes up
    return replace(cfg, vibrometer=replace(cfg.vibrometer, velocity_scale=0.005))


# fault, backend spec, sim change, expected outcome, words of the reason, event kind expected
MATRIX = [
    ("accelerometer cable open", "sim:faults=accel_open@5s", None, "aborted",
     "sensor fault: accelerometer", None),
    ("vibrometer signal loss", "sim:faults=vibrometer_loss@5s+1s", None, "aborted",
     "sensor fault: vibrometer velocity", None),
    ("vibrometer overrange", "sim", small_velocity_range, "aborted",
     "sensor overrange: vibrometer velocity", None),
    ("amplifier clipping", "sim:faults=amplifier_clip@5s=0.1", None, "aborted",
     "distortion: the base acceleration's harmonics", None),
    ("drive underflow (slow consumer)", "sim:faults=drive_underflow@5s", None, "error",
     "-200290", None),
    ("lost samples", "sim:faults=lost_samples@5s=300", None, "completed",
     "ran to its end", "samples_lost"),
    ("input error mid-run", "sim:faults=device_error@5s=-200279", None, "error",
     "-200279", "ramp_down"),
    ("device gone mid-run", "sim:faults=device_error@5s=-200324", None, "error",
     "-200324", "output_stopped"),
]


@pytest.mark.parametrize(("fault", "spec", "change", "outcome", "words", "event"), MATRIX,
                         ids=[m[0] for m in MATRIX])
def test_fault_matrix(tmp_path, fault, spec, change, outcome, words, event, capsys):
    result, backend, rec, _ = run(tmp_path, protocol_text(DWELL), spec=spec, sim=change)
    with capsys.disabled():
        print(f"\n  {fault:<34} -> {result.outcome}: {result.reason}")
    assert result.outcome == outcome
    assert words in result.reason
    assert rec.complete and rec.outcome == outcome and words in rec.end["reason"]
    assert backend.output_voltage == 0.0
    if outcome == "error" and event != "ramp_down":
        # the device stopped its output itself: the log says so, and which samples never left
        stop = next(e for e in rec.events if e["kind"] == "output_stopped")
        assert stop["not_output_to"] == rec.drive_index[-1] + 1
    else:
        assert np.all(rec.drive[-256:] == 0.0)
        assert not any(e["kind"] == "output_stopped" for e in rec.events)
    if outcome == "aborted" or event == "ramp_down":  # an input error: the output ramps on
        ramp = next(e for e in rec.events if e["kind"] == "ramp_down")
        latency = (ramp["ramp_from"] - ramp["decided_at"]) / rec.sample_rate_hz
        with capsys.disabled():
            print(f"  {'':<34}    abort decided at {ramp['decided_at'] / rec.sample_rate_hz:.2f}"
                  f" s; the ramp reached the output {latency:.3f} s later (bound 0.5 s)")
        assert latency <= 0.5
        # ramped, not stepped: the last nonzero drive samples decay smoothly
        d = rec.drive
        peak = np.max(np.abs(d))
        assert np.max(np.abs(np.diff(d))) < 2 * np.pi * 16 / rec.sample_rate_hz * peak * 1.05
    if event:
        assert any(e["kind"] == event for e in rec.events)
