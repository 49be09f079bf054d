"""Safety invariants, property-tested over random protocols and injected faults: the drive
never exceeds the limit, never steps by more than the ramp allows, and ends at 0 V."""

import os

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.rig.helpers import protocol_text, run

EXAMPLES = int(os.environ.get("RIG_SAFETY_EXAMPLES", "12"))

FAULTS = st.one_of(
    st.just(""),
    st.builds(lambda k, t: f"{k}@{t:.2f}s", st.sampled_from(
        ["accel_open", "vibrometer_loss", "drive_underflow"]), st.floats(0.2, 6)),
    st.builds(lambda t, v: f"amplifier_clip@{t:.2f}s={v:.3f}", st.floats(0, 6),
              st.floats(0.001, 0.5)),  # a clip of 0 V is refused by the fault's validation
    st.builds(lambda t, v: f"lost_samples@{t:.2f}s={v}", st.floats(0, 6), st.integers(1, 2000)),
    st.builds(lambda t, c: f"device_error@{t:.2f}s={c}", st.floats(0, 6),
              st.sampled_from([-200279, -200284, -200324, -200022])),
)


@st.composite
def protocols(draw):
    steps = []
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["dwell", "level_sweep", "ring_down", "stepped_sine"]))
        f = draw(st.sampled_from([16, 20, 26, 35]))
        level = draw(st.floats(0.5, 45))
        if kind == "dwell":
            steps.append(f"- dwell: {{frequency: {f} Hz, excitation: {level:.2f} mN, "
                         f"settle: {draw(st.floats(0, 1.5)):.2f} s, record: "
                         f"{draw(st.floats(0.2, 2)):.2f} s}}")
        elif kind == "level_sweep":
            steps.append(f"- level_sweep: {{frequency: {f} Hz, excitation: {{from: 0 mN, "
                         f"to: {level:.2f} mN}}, modulation_frequency: "
                         f"{draw(st.floats(0.2, 1)):.2f} Hz, cycles: 1}}")
        elif kind == "ring_down":
            steps.append(f"- ring_down: {{frequency: {f} Hz, excitation: {level:.2f} mN, "
                         "settle: 0.5 s, record: 0.5 s}")
        else:
            steps.append(f"- stepped_sine: {{frequencies: [{f} Hz, {f + 4} Hz], excitation: "
                         f"{level:.2f} mN, settle: 0.3 s, record: 0.3 s}}")
    drive = round(draw(st.floats(0.05, 2.0)), 3)  # the limit exactly as the protocol says it
    spring = draw(st.sampled_from(["42.1 kN/m", "337 kN/m", "2370 kN/m"]))
    preload = draw(st.sampled_from(["0", "0.75", "0.95", "1.10"]))
    text = protocol_text("\n".join("    " + s for s in steps) + "\n", spring=spring,
                         preload=preload, limits={"base_acceleration": "2 g",
                                                  "drive": f"{drive:.3f} V",
                                                  "response_velocity": "2500 mm/s"})
    return text, drive


@settings(max_examples=EXAMPLES, deadline=None, derandomize=EXAMPLES <= 50,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(case=protocols(), faults=st.lists(FAULTS, max_size=2))
def test_drive_invariants(tmp_path_factory, case, faults):
    text, drive_limit = case
    spec = "sim"
    faults = [f for f in faults if f]
    if faults:
        spec = "sim:faults=" + ";".join(faults)
    tmp = tmp_path_factory.mktemp("inv")
    result, backend, rec, runner = run(tmp, text, spec=spec)
    d = rec.drive
    assert rec.complete and rec.outcome == result.outcome
    # never beyond the limit (float32 in the log)
    assert np.max(np.abs(d)) <= drive_limit * (1 + 1e-6)
    # never a step: a sample-to-sample change is bounded by the sine's slope at the limit
    # plus the largest amplitude change the rate limit allows within one block
    f_max = 39.0
    slope = 2 * np.pi * f_max / rec.sample_rate_hz * drive_limit
    assert np.max(np.abs(np.diff(d)), initial=0.0) <= slope * 1.05 + 1e-9
    # ends at 0 V: the last samples written are 0, or the device stopped its output itself
    assert backend.output_voltage == 0.0
    stopped = [e for e in rec.events if e["kind"] == "output_stopped"]
    if stopped:  # only an error that stopped the output itself
        assert result.outcome == "error"
    else:  # every other path, an input error's included: the drive ramped to 0 V
        assert np.all(d[-256:] == 0.0)
