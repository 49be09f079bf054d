"""The smaller defects of the hostile round, each with a clear error or the right exit status:
a stop signal while a run is being put together, a dangling link in an archive, bad
``--scheduler`` addresses, output targets that cannot be written (a file in the way, a
read-only disk) or that exist (a figure is never written over)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from analysis.recording import read
from rig.cli import main as rig_main

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = sorted((ROOT / "tests" / "golden").glob("*.mcap"))[0]
PREDICTIONS = ("spec: 1\nname: lin\nkind: predictions\ngrid: {springs: [2370 kN/m], preloads: "
               "[0], frequencies: [30 Hz], levels: [1 mN]}\n")


def test_a_stop_signal_just_as_the_log_file_is_created_leaves_no_file(tmp_path, monkeypatch):
    """The narrowest window of the test below, made certain: SIGTERM delivered the moment the
    log's file has been created, before its creator has returned. The set-up ends as
    interrupted and the empty file goes (it was left behind when the signal came there)."""
    from rig.files.protocol import load_protocol
    from rig.planning.plan import plan
    from rig.run.prompts import AutoConfirm
    from rig.session import assemble

    real = assemble.create_log

    def created_then_signalled(out, name):
        got = real(out, name)
        signal.raise_signal(signal.SIGTERM)  # its Python handler runs here, file created
        return got

    monkeypatch.setattr(assemble, "create_log", created_then_signalled)
    log = tmp_path / "run.mcap"
    with pytest.raises(assemble.SetUpInterrupted, match="SIGTERM"):
        assemble.run_protocol(plan(load_protocol(), predict=False), out=str(log),
                              prompter=AutoConfirm())
    assert not log.exists()


@pytest.mark.slow
@pytest.mark.parametrize("attempt", range(3))
def test_a_stop_signal_while_the_run_is_put_together_leaves_no_empty_log(tmp_path, attempt):
    """SIGTERM the moment the log file exists (before its first byte): the command ends as
    interrupted (130), and the log is either gone (nothing was driven) or a readable log of
    an interrupted run, never an empty file."""
    log = tmp_path / "run.mcap"
    proc = subprocess.Popen([sys.executable, "-m", "rig.cli", "run", "--yes", "--quiet",
                             "--supervisor", "off", "--out", str(log)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while not log.exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.001)  # wall-clock polling: the moment is the subprocess's own
        assert log.exists(), "the run never created its log"
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    if log.exists():
        assert log.stat().st_size > 0
        assert read(log).outcome == "interrupted"
    else:
        assert "nothing was driven" in err or "interrupted" in err, err


@pytest.mark.slow
def test_a_dangling_link_in_an_archive_is_a_row_not_a_stop(tmp_path, capsys):
    archive = tmp_path / "archive"
    archive.mkdir()
    (archive / "good.mcap").write_bytes(GOLDEN.read_bytes())
    (archive / "gone.mcap").symlink_to(tmp_path / "nowhere.mcap")
    code = rig_main(["reanalyze", str(archive), "--out", str(tmp_path / "out"), "--workers",
                     "1", "--quiet"])
    err = capsys.readouterr().err
    assert code == 4, err  # one log could not be read: the campaign says so
    assert "Traceback" not in err
    import pyarrow.parquet as pq

    rows = {r["label"]: r for r in pq.read_table(tmp_path / "out" /
                                                  "results.parquet").to_pylist()}
    assert rows["gone.mcap"]["outcome"] == "damaged"
    assert "No such file" in rows["gone.mcap"]["error"]
    assert rows["good.mcap"]["outcome"] == "completed"


@pytest.mark.slow
@pytest.mark.parametrize("address", ["nonsense", "inproc://x", "http://127.0.0.1:8787",
                                     "tcp://127.0.0.1:99999"])
def test_a_bad_scheduler_address_is_a_clean_error(tmp_path, capsys, address):
    path = tmp_path / "c.yaml"
    path.write_text(PREDICTIONS)
    code = rig_main(["campaign", str(path), "--out", str(tmp_path / "out"), "--scheduler",
                     address])
    err = capsys.readouterr().err
    assert code == 2, err
    assert f"--scheduler {address}: cannot reach a Dask scheduler" in err
    assert "Traceback" not in err and "nothing was run" in err


def _in_the_way(tmp_path) -> Path:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    return blocker / "sub"


def test_outputs_that_cannot_be_written_are_clean_errors(tmp_path, capsys):
    blocked = _in_the_way(tmp_path)
    cases = [
        (["run", "--yes", "--quiet", "--supervisor", "off", "--out", str(blocked)], "--out"),
        (["run", "--yes", "--quiet", "--supervisor", "off", "--out",
          str(blocked / "x.mcap")], "--out"),
        (["reproduce", "--quick", "--out", str(blocked)], "--out"),
        (["analyze", str(GOLDEN), "--plot", str(blocked)], "--plot"),
        (["predict", "--frequency", "16Hz", "--spring", "42.1kN/m", "--preload-ratio", "0.95",
          "--excitation", "10mN", "--plot", str(blocked / "x.png")], "--plot"),
    ]
    for argv, flag in cases:
        assert rig_main(argv) == 2, argv
        err = capsys.readouterr().err
        assert f"{flag} {blocked}" in err and "cannot" in err, (argv, err)
        assert "Traceback" not in err


def test_an_existing_figure_is_never_written_over(tmp_path, capsys):
    figure = tmp_path / "mine.png"
    figure.write_bytes(b"someone's figure")
    for argv in (["predict", "--frequency", "16Hz", "--spring", "42.1kN/m", "--preload-ratio",
                  "0.95", "--excitation", "10mN"], ["aero"]):
        assert rig_main([*argv, "--plot", str(figure)]) == 2
        err = capsys.readouterr().err
        assert "exists" in err and "never written over" in err, err
    assert figure.read_bytes() == b"someone's figure"


def test_a_read_only_disk_for_the_log_is_a_clean_error(tmp_path, capsys):
    disk = tmp_path / "ro"
    disk.mkdir()
    try:
        subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=1m", "tmpfs", str(disk)],
                       check=True, capture_output=True, timeout=10)
    except (subprocess.CalledProcessError, FileNotFoundError) as exc:
        pytest.skip(f"a read-only file system needs mount (root): {exc}")
    try:
        assert os.statvfs(disk).f_flag & os.ST_RDONLY
        for argv in (["run", "--yes", "--quiet", "--supervisor", "off", "--out", str(disk)],
                     ["analyze", str(GOLDEN), "--plot", str(disk)],
                     ["reproduce", "--quick", "--out", str(disk / "report")]):
            assert rig_main(argv) == 2, argv
            err = capsys.readouterr().err
            assert "Read-only file system" in err and "Traceback" not in err, (argv, err)
    finally:
        subprocess.run(["umount", "-l", str(disk)], capture_output=True, timeout=10)
