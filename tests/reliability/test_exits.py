"""No run lies about how it ended, no log is overwritten, and no closed pipe, dropped terminal
or full disk cancels the ramp-down (issue: reliability II)."""

import errno
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from analysis.recording import read
from rig.cli import main as rig_main
from rig.files.protocol import load_protocol
from rig.planning.plan import plan
from rig.run.records import Event
from tests.rig.helpers import WrappedBackend, make_run, protocol_text, run

ROOT = Path(__file__).parents[2]
DWELL = """\
    - dwell: {frequency: 16 Hz, excitation: 20 mN, settle: 2 s, record: 6 s}
    """


def outcome_line(screen: str) -> str:
    """The screen's line with the outcome (the last but the "next:" hints)."""
    return [line for line in screen.splitlines() if not line.startswith("next:")][-1]


def write_protocol(folder, steps=DWELL) -> Path:
    path = folder / "p.yaml"
    path.write_text(protocol_text(steps))
    return path


def assert_drive_ramped(drive, rate, f=16.0):
    """Written drive ends at 0 V with no step beyond the sine's own slope at its peak."""
    assert np.all(drive[-256:] == 0.0)
    peak = np.max(np.abs(drive))
    assert np.max(np.abs(np.diff(drive))) <= 2 * np.pi * f / rate * peak * 1.05 + 1e-9


class Capture(WrappedBackend):
    """The simulated backend, keeping every drive sample written (independent of the log)."""

    def __init__(self, inner):
        super().__init__(inner)
        self.written = []

    def start(self, first):
        self.written.append(np.array(first))
        self._b.start(first)

    def write(self, drive):
        self.written.append(np.array(drive))
        self._b.write(drive)

    @property
    def drive(self):
        return np.concatenate(self.written)


# ---- the exit status tells the truth ----------------------------------------------------------


def test_a_device_error_during_the_final_ramp_is_an_error_everywhere(tmp_path, capsys):
    path = write_protocol(tmp_path)
    end = plan(load_protocol(path), predict=False).duration_s
    code = rig_main(["run", str(path), "--yes", "--quiet", "--out", str(tmp_path),
                     "--backend", f"sim:faults=device_error@{end + 0.05:.3f}s=-200361"])
    screen = capsys.readouterr().err
    (log,) = tmp_path.glob("*.mcap")
    rec = read(log)
    assert code == 3
    assert rec.outcome == "error" and "-200361" in rec.end["reason"]
    assert outcome_line(screen).startswith("error: ") and "-200361" in screen
    assert "completed" not in outcome_line(screen)
    assert screen.splitlines()[-1].startswith("next: rig info")


@pytest.mark.parametrize("spec, outcome, code", [
    ("sim", "completed", 0),
    ("sim:faults=accel_open@4s", "aborted", 4),
    ("sim:faults=drive_underflow@4s", "error", 3),
])
def test_exit_status_log_and_screen_agree(tmp_path, capsys, spec, outcome, code):
    path = write_protocol(tmp_path)
    got = rig_main(["run", str(path), "--yes", "--quiet", "--out", str(tmp_path),
                    "--backend", spec])
    (log,) = tmp_path.glob("*.mcap")
    assert got == code
    assert read(log).outcome == outcome
    screen = capsys.readouterr().err
    assert outcome_line(screen).startswith(f"{outcome}: ")
    assert screen.splitlines()[-1].startswith("next: rig " + ("analyze" if code == 0 else "info"))


# ---- every signal that can end the process ramps first ----------------------------------------


def _number(sig: str) -> int:
    if sig.startswith("SIGRTMIN+"):
        return signal.SIGRTMIN + int(sig.removeprefix("SIGRTMIN+"))
    return getattr(signal, sig)


# the first five were caught before; SIGXCPU, SIGALRM, SIGPWR, SIGVTALRM and the real-time
# signals ended the run with no ramp until the set came from the platform
@pytest.mark.slow
@pytest.mark.parametrize("sig", ["SIGHUP", "SIGQUIT", "SIGUSR1", "SIGUSR2", "SIGTERM", "SIGXCPU",
                                 "SIGALRM", "SIGPWR", "SIGVTALRM", "SIGRTMIN", "SIGRTMIN+5",
                                 "SIGRTMAX"])
def test_each_catchable_signal_ramps_down_and_marks_the_log_interrupted(tmp_path, sig):
    def progress(p):
        if p.elapsed_s > 5 and not fired:
            fired.append(True)
            os.kill(os.getpid(), _number(sig))

    fired = []
    result, backend, rec, _ = run(tmp_path, protocol_text(DWELL), progress=progress,
                                  handle_signals=True)
    assert fired
    assert result.outcome == "interrupted" and sig in result.reason
    assert rec.complete and rec.outcome == "interrupted"
    assert any(e["kind"] == "ramp_down" for e in rec.events)
    assert backend.output_voltage == 0.0
    assert_drive_ramped(rec.drive, rec.sample_rate_hz)


# ---- logs are never overwritten ---------------------------------------------------------------


@pytest.mark.slow
def test_eight_runs_started_together_into_one_folder_keep_eight_logs(tmp_path):
    path = write_protocol(tmp_path, "    - dwell: {frequency: 16 Hz, excitation: 5 mN, "
                                    "settle: 0.5 s, record: 1 s}\n")
    out = tmp_path / "runs"
    procs = [subprocess.Popen([sys.executable, "-m", "rig.cli", "run", str(path), "--yes",
                               "--quiet", "--out", str(out)], cwd=ROOT,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(8)]
    results = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0] * 8, [r[1] for r in results]
    logs = sorted(out.glob("*.mcap"))
    assert len(logs) == 8
    reported = sorted(Path(r[0].split("log: ")[1].strip()).name for r in results)
    assert reported == [p.name for p in logs]
    for log in logs:
        rec = read(log)
        assert rec.complete and rec.outcome == "completed"


def test_an_explicit_log_path_that_exists_is_refused_and_kept(tmp_path, capsys):
    path = write_protocol(tmp_path)
    target = tmp_path / "mine.mcap"
    target.write_bytes(b"precious")
    assert rig_main(["run", str(path), "--yes", "--quiet", "--out", str(target)]) == 2
    assert "never overwritten" in capsys.readouterr().err
    assert target.read_bytes() == b"precious"


def test_recover_never_overwrites(tmp_path):
    path = write_protocol(tmp_path)
    assert rig_main(["run", str(path), "--yes", "--quiet", "--out", str(tmp_path / "a.mcap")]) \
        == 0
    other = tmp_path / "b.mcap"
    other.write_bytes(b"keep")
    assert rig_main(["recover", str(tmp_path / "a.mcap"), "--out", str(other)]) == 2
    assert other.read_bytes() == b"keep"


# ---- no output failure cancels the ramp -------------------------------------------------------


class DiskFull:
    """A log file that fills the disk: writes fail with ENOSPC once ``full`` says so."""

    def __init__(self, path, full):
        self._f = open(path, "xb")  # noqa: SIM115
        self.full = full

    def write(self, data):
        if self.full():
            raise OSError(errno.ENOSPC, "No space left on device")
        return self._f.write(data)

    def __getattr__(self, name):
        return getattr(self._f, name)


def _disk_full_run(tmp_path, spec, full_when):
    from rig.subscribers.recorder import Recorder

    state = {"ramping": False, "index": 0}

    def watch(record):
        state["index"] = getattr(record, "index", state["index"])
        if isinstance(record, Event) and record.kind == "ramp_down":
            state["ramping"] = True

    watch.essential = False
    log = tmp_path / "full.mcap"
    runner, backend, _ = make_run(tmp_path, protocol_text(DWELL), spec=spec, wrap=Capture,
                                  subscribers=[watch])
    recorder = next(s for s in runner.stream.subscribers if isinstance(s, Recorder))
    recorder._opened = DiskFull(log, lambda: full_when(state))
    recorder.path = log
    result = runner.run()
    return result, backend, log


def test_disk_full_during_the_run_ramps_down_and_ends_as_error(tmp_path):
    result, backend, log = _disk_full_run(tmp_path, "sim", lambda s: s["index"] > 5 * 4266)
    assert result.outcome == "error" and "No space left" in result.reason
    assert "recorder" in result.reason
    assert backend.output_voltage == 0.0
    assert_drive_ramped(backend.drive, backend.info.sample_rate_hz)
    rec = read(log)  # what reached the disk is readable, as a crashed log
    assert not rec.complete and rec.duration_s > 4.0


def test_disk_full_during_the_ramp_does_not_cut_it_short(tmp_path):
    result, backend, log = _disk_full_run(tmp_path, "sim:faults=accel_open@5s",
                                          lambda s: s["ramping"])
    assert result.outcome == "aborted" and "sensor fault" in result.reason
    assert "No space left" in result.reason  # the log's failure is said too
    assert backend.output_voltage == 0.0
    assert_drive_ramped(backend.drive, backend.info.sample_rate_hz)


@pytest.mark.slow
def test_a_closed_progress_pipe_does_not_end_the_run(tmp_path):
    """``rig run --yes 2>&1 | head -1``: the pipe closes after the first line."""
    path = write_protocol(tmp_path, "    - dwell: {frequency: 16 Hz, excitation: 5 mN, "
                                    "settle: 1 s, record: 40 s}\n")
    p = subprocess.Popen([sys.executable, "-m", "rig.cli", "run", str(path), "--yes",
                          "--out", str(tmp_path)], cwd=ROOT, stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT)
    first = p.stdout.readline()
    p.stdout.close()
    assert p.wait(timeout=300) == 0
    assert first.startswith(b"rig file ")  # the first line it says: the rig file's revision
    (log,) = tmp_path.glob("*.mcap")
    rec = read(log)
    assert rec.complete and rec.outcome == "completed" and rec.duration_s > 40


class NaNAt:
    """The simulated rig, with one NaN in the beam velocity from ``at_s`` on (a broken
    driver or cable would deliver that; every peak comparison passes a NaN)."""

    def __init__(self, at_s):
        self.at_s = at_s

    def __call__(self, inner):
        cap = Capture(inner)
        read = cap.read
        at = self.at_s

        def nan_read(n, timeout=10.0):
            blk = read(n, timeout)
            if blk.index > at * cap.info.sample_rate_hz:
                blk.data[1, n // 2] = np.nan
            return blk

        cap.read = nan_read
        return cap


def test_a_nan_sample_is_a_sensor_fault(tmp_path):
    result, backend, rec, _ = run(tmp_path, protocol_text(DWELL), wrap=NaNAt(4.0))
    assert result.outcome == "aborted" and "non-finite" in result.reason
    assert "vibrometer velocity" in result.reason
    assert rec.complete and rec.outcome == "aborted"
    assert_drive_ramped(backend.drive, backend.info.sample_rate_hz)


def test_the_stop_set_is_every_terminating_catchable_signal_of_the_platform():
    """An independent reading of signal(7): on Linux the signals whose default action is to
    end the process (Term or Core) less the uncatchable and the faults of the process itself."""
    from rig.run.signals import stop_signals

    if not sys.platform.startswith("linux"):
        pytest.skip("the reference table is Linux's")
    term = {"SIGHUP", "SIGINT", "SIGQUIT", "SIGUSR1", "SIGUSR2", "SIGALRM", "SIGTERM",
            "SIGSTKFLT", "SIGXCPU", "SIGVTALRM", "SIGPROF", "SIGIO", "SIGPWR", "SIGSYS"}
    want = {getattr(signal, n) for n in term} | set(range(signal.SIGRTMIN, signal.SIGRTMAX + 1))
    assert {int(s) for s in stop_signals()} == want
