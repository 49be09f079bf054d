"""The random step: a drive that is not a sine, under the same engine, ramp and safety.

References are independent of the code under test: the profile's rms by numerical quadrature
of the breakpoints as written, the Welch estimate's degrees of freedom by the scatter of
estimates of white noise of known variance, the controlled PSD against the protocol's own
breakpoints."""

import math
import os
import signal

import numpy as np
import pytest
from scipy.integrate import quad

from analysis.psd import Profile, welch, welch_dof
from rig.control.random import RandomController, RandomSettings
from rig.files.protocol import load_protocol
from rig.offline.analyze import analyze
from rig.planning.plan import plan
from rig.run.records import InputBlock
from tests.rig.helpers import run

G = 9.80665
RANDOM = """\
    - random:
        profile:
          - {frequency: 10 Hz, psd: 0.00025 g^2/Hz}
          - {frequency: 20 Hz, psd: 0.001 g^2/Hz}
          - {frequency: 100 Hz, psd: 0.001 g^2/Hz}
          - {frequency: 150 Hz, slope: -12 dB/oct}
        duration: DURATION
        start: {level: -6 dB, step: 3 dB, time: 3 s}
    """
#: The test segment starts after the 2 start-up levels of 3 s each.
TEST_STARTS_S = 6.0


def random_text(duration="8 s", preload="1.10"):
    from tests.rig.helpers import protocol_text

    return protocol_text(RANDOM.replace("DURATION", duration), preload=preload)


# ---- the profile and the estimate --------------------------------------------------------------


def test_profile_rms_is_the_integral_of_the_breakpoints_as_written():
    prof = Profile.from_breakpoints([(10, 0.00025 * G**2, None), (20, 0.001 * G**2, None),
                                     (100, 0.001 * G**2, None), (150, None, -12.0)])
    # the slope breakpoint: -12 dB over log2(1.5) octaves, from the level before
    assert prof.levels[-1] == pytest.approx(0.001 * G**2 * 10 ** (-12 * math.log2(1.5) / 10))

    def level(f):  # straight lines on log-log axes between the breakpoints, by hand
        fs, ps = prof.frequencies_hz, prof.levels
        i = max(k for k in range(len(fs) - 1) if fs[k] <= f)
        x = math.log(f / fs[i]) / math.log(fs[i + 1] / fs[i])
        return math.exp(math.log(ps[i]) + x * math.log(ps[i + 1] / ps[i]))

    area = sum(quad(level, a, b)[0] for a, b in zip(prof.frequencies_hz,
                                                    prof.frequencies_hz[1:], strict=False))
    assert prof.rms() == pytest.approx(math.sqrt(area), rel=1e-9)
    assert prof(np.array([5.0, 200.0])).tolist() == [0.0, 0.0]


def test_welch_degrees_of_freedom_match_the_scatter_of_white_noise_estimates():
    rate, nfft, sigma = 4096.0, 512, 0.7
    x = np.random.default_rng(3).normal(0.0, sigma, 60 * nfft)
    est = welch(x, rate, nfft)
    lines = est.psd[0][5:-5]
    true = 2 * sigma**2 / rate  # one-sided white PSD
    assert np.mean(lines) == pytest.approx(true, rel=0.02)
    # a chi-square estimate with nu degrees of freedom: variance 2 / nu of the mean squared
    nu = 2 * np.mean(lines) ** 2 / np.var(lines)
    assert nu == pytest.approx(est.dof, rel=0.15)
    assert est.dof == pytest.approx(welch_dof(est.segments))


def test_the_synthesised_drive_has_the_commanded_psd_and_is_clipped_at_three_sigma():
    rate = 4266.67
    prof = Profile((20.0, 100.0), (1e-3, 1e-3))
    ctl = RandomController(rate, RandomSettings(prof, nfft=1024, drive_limit_v=10.0,
                                                clip_sigma=3.0, seed=1), 0, lambda f: 1.0)
    x = ctl.next(400 * 1024)
    est = welch(x, rate, 1024)
    band = (est.frequencies_hz > 25) & (est.frequencies_hz < 95)
    dev = 10 * np.log10(est.psd[0][band] / 1e-3)
    assert np.max(np.abs(dev)) < 1.0
    sigma = math.sqrt(1e-3 * 80)  # the profile's rms at a gain of 1 V per m/s^2
    assert np.std(x) == pytest.approx(sigma, rel=0.03)
    assert np.max(np.abs(x)) <= 3.0 * ctl.drive_rms + 1e-12
    assert np.max(np.abs(x)) > 2.9 * ctl.drive_rms  # it was clipped, not merely small


# ---- on the simulated rig ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def random_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("random")
    return run(tmp, random_text("40 s"))


def test_random_holds_the_reference_within_3_db_and_the_rms_within_1_db(random_run):
    result, backend, rec, _ = random_run
    assert result.outcome == "completed", result.reason
    [r] = [x for x in analyze(rec) if x.kind == "random"]
    dev = np.asarray(r.extra["psd"]["deviation_db"])
    f = np.asarray(r.extra["psd"]["frequency_hz"])
    assert f[0] < 12 and f[-1] > 145 and dev.size > 60  # the whole band, line by line
    assert np.max(np.abs(dev)) < 3.0
    control = r.results[0]
    # the reference rms in closed form from the breakpoints as written: 0.3306 g
    flat = 0.001 * 80
    rise = 0.00025 * 10 / 3 * (2**3 - 1)  # +6.02 dB/oct is a power law f^2
    m = -12 / (10 * math.log10(2))
    fall = 0.001 * 100 / (m + 1) * (1.5 ** (m + 1) - 1)
    assert control["profile_rms_g"] == pytest.approx(math.sqrt(flat + rise + fall), rel=1e-6)
    assert abs(20 * math.log10(control["measured_rms_g"] / control["profile_rms_g"])) < 1.0
    est = r.extra["estimate"]
    assert est["resolution_hz"] == pytest.approx(rec.sample_rate_hz / 2048)
    assert est["dof"] > 200 and "degrees of freedom" in r.note


def test_random_logs_its_program_and_the_plot_draws(random_run, tmp_path):
    from rig.offline.analyze import plot

    result, backend, rec, _ = random_run
    seg = next(s.segment for s in rec.segments if s.segment.label == "test")
    assert seg.program.kind == "random" and seg.program.fields["level_db"] == 0.0
    assert len(seg.program.fields["frequencies"]) == 4
    results = analyze(rec)
    [png] = plot(rec, results, tmp_path)
    assert png.stat().st_size > 20_000


def test_random_step_is_checked_against_its_peaks():
    from tests.rig.helpers import protocol_text

    text = protocol_text(RANDOM.replace("DURATION", "10 s"),
                         limits={"base_acceleration": "0.5 g", "drive": "2 V",
                                 "response_velocity": "2500 mm/s"})
    path = _write(text)
    p = plan(load_protocol(path), predict=False)
    [step] = p.steps
    # 3 sigma of the profile's 0.331 g rms
    assert step.peak_acceleration / G == pytest.approx(3 * 0.3306, rel=0.01)
    assert any("peak base acceleration" in v for v in step.violations)


def _write(text):
    import tempfile

    d = tempfile.mkdtemp()
    path = os.path.join(d, "p.yaml")
    with open(path, "w") as fh:
        fh.write(text)
    return path


# ---- every exit path fades the random drive ---------------------------------------------------


def assert_faded(rec, backend, program="random"):
    """The ramp-down was recorded for the random drive, and the drive written after it is the
    random drive going on, scaled by a linear fade to 0 V: each quarter of the fade has the rms
    of the drive before times the fade's rms over that quarter (no step down, no cut), and the
    drive ends at 0 V."""
    [ramp] = [e for e in rec.events if e["kind"] == "ramp_down"]
    assert ramp["program"] == program
    d, idx = rec.drive, rec.drive_index
    start = int(np.searchsorted(idx, ramp["ramp_from"]))
    n = int(math.ceil(1.0 * rec.sample_rate_hz / 256)) * 256  # the rig file's 1 s ramp-down
    fade = d[start:start + n]
    before = np.std(d[start - 4096:start])
    assert before > 0.02  # it was driving
    ramp_shape = 1 - np.arange(1, n + 1) / n
    for q, w in zip(np.array_split(fade, 4), np.array_split(ramp_shape, 4), strict=True):
        expected = before * math.sqrt(np.mean(w ** 2))
        assert np.std(q) == pytest.approx(expected, rel=0.35)
    assert np.all(d[start + n:] == 0.0) and np.all(d[-256:] == 0.0)
    assert backend.output_voltage == 0.0


class StopAt:
    """A subscriber that does something once the inputs pass a time."""

    essential = False
    name = "stop-at"

    def __init__(self, at_s, action):
        self.at_s, self.action, self.done = at_s, action, False

    def __call__(self, record):
        if not self.done and isinstance(record, InputBlock) and \
                record.block.index > self.at_s * 4266.67:
            self.done = True
            self.action()


def test_an_abort_during_the_random_drive_fades_it(tmp_path):
    result, backend, rec, _ = run(tmp_path, random_text(),
                                  spec=f"sim:faults=accel_open@{TEST_STARTS_S + 2}s")
    assert result.outcome == "aborted" and "sensor fault" in result.reason
    assert_faded(rec, backend)


def test_a_signal_during_the_random_drive_fades_it(tmp_path):
    stop = StopAt(TEST_STARTS_S + 2, lambda: os.kill(os.getpid(), signal.SIGTERM))
    result, backend, rec, _ = run(tmp_path, random_text(), subscribers=[stop],
                                  handle_signals=True)
    assert stop.done and result.outcome == "interrupted" and "SIGTERM" in result.reason
    assert_faded(rec, backend)


def test_a_device_error_during_the_random_drive_fades_it(tmp_path):
    # an input error (-200279, the input buffer overwritten) stops the inputs only: the output
    # plays on, and the engine fades the random drive through it, unread
    result, backend, rec, _ = run(tmp_path, random_text(),
                                  spec=f"sim:faults=device_error@{TEST_STARTS_S + 2}s")
    assert result.outcome == "error" and "-200279" in result.reason
    assert_faded(rec, backend)
    assert backend.samples_read == rec.drive.size  # all of it, the fade included, was output
    assert not any(e["kind"] == "output_stopped" for e in rec.events)


def test_a_device_that_fails_whole_stops_the_output_and_says_what_was_not_output(tmp_path):
    # a device gone (-200324) cannot be written: its own stop puts the output at 0 V (as for
    # sine drives); the log says which drive was never output
    result, backend, rec, _ = run(tmp_path, random_text(),
                                  spec=f"sim:faults=device_error@{TEST_STARTS_S + 2}s=-200324")
    assert result.outcome == "error" and "-200324" in result.reason
    assert backend.output_voltage == 0.0
    assert any(e["kind"] == "output_stopped" for e in rec.events)
    assert not any(e["kind"] == "ramp_down" for e in rec.events)


def test_an_input_error_during_the_fade_lets_the_fade_go_on_and_says_so(tmp_path):
    # an abort, then an input error half-way through the 1 s fade: the rest of the fade is
    # output unread, and the reason names both
    result, backend, rec, _ = run(
        tmp_path, random_text(),
        spec=f"sim:faults=accel_open@{TEST_STARTS_S + 2}s;"
             f"device_error@{TEST_STARTS_S + 2.5}s")
    assert result.outcome == "aborted" and "sensor fault" in result.reason
    assert "during the ramp-down" in result.reason and "-200279" in result.reason
    assert_faded(rec, backend)
    assert backend.samples_read == rec.drive.size


def test_an_output_error_during_the_fade_cuts_it(tmp_path):
    result, backend, rec, _ = run(
        tmp_path, random_text(),
        spec=f"sim:faults=accel_open@{TEST_STARTS_S + 2}s;"
             f"device_error@{TEST_STARTS_S + 2.5}s=-200324")
    assert result.outcome == "aborted" and "during the ramp-down" in result.reason
    assert backend.output_voltage == 0.0


def test_a_subscriber_failure_during_the_random_drive_fades_it(tmp_path):
    class Fails:
        essential = True
        name = "failing-log"

        def __call__(self, record):
            if isinstance(record, InputBlock) and record.block.index > (TEST_STARTS_S + 2) * 4266:
                raise OSError(28, "No space left on device")

    result, backend, rec, _ = run(tmp_path, random_text(), subscribers=[Fails()])
    assert result.outcome == "error" and "No space left" in result.reason
    assert_faded(rec, backend)
