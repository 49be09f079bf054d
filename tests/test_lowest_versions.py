"""The declared dependency floors are true: a fresh environment with the lowest versions that
pyproject.toml admits (uv's ``--resolution lowest-direct``) runs the main job and the tests of the
parts that lean most on those libraries (the log's MCAP and protobuf, the compiled kernels, the
validated files, the units, the Foxglove server). Downloads are cached by uv between runs."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SUBSET = ["tests/rig/test_log.py", "tests/rig/test_foxglove_reader.py",
          "tests/rig/test_live_view.py::test_run_live_serves_every_topic_and_its_abort_ramps_down",
          "tests/analysis/test_continuation.py::test_ten_hertz_example_asymmetric_pair_stable_"
          "symmetric_unstable"]


def _uv() -> str:
    found = shutil.which("uv") or str(Path(sys.executable).with_name("uv"))
    if not Path(found).exists():
        pytest.skip("uv is not installed (it is in the test extra: pip install -e '.[test]')")
    return found


@pytest.mark.slow
def test_the_lowest_declared_versions_run_the_product(tmp_path):
    uv = _uv()
    env_dir = tmp_path / "lowest"
    run = dict(capture_output=True, text=True, timeout=900)
    done = subprocess.run([uv, "venv", "-q", "-p", sys.executable, str(env_dir)], **run)
    assert done.returncode == 0, done.stderr
    py = env_dir / "bin" / "python"
    done = subprocess.run([uv, "pip", "install", "-q", "--python", str(py),
                           "--resolution", "lowest-direct", "-e", f"{ROOT}[test]"], **run)
    assert done.returncode == 0, done.stderr[-3000:]
    versions = subprocess.run([uv, "pip", "list", "--python", str(py)], **run).stdout
    print(versions)
    installed = dict(line.split()[:2] for line in versions.splitlines()[2:] if line.strip())
    assert installed["numpy"] == "1.26.0" and installed["mcap"] == "1.5.0"  # the floors
    main_job = subprocess.run([str(py), "-m", "rig.cli", "run", "--yes", "--quiet", "--out",
                               str(tmp_path / "main.mcap")], cwd=tmp_path, **run)
    assert main_job.returncode == 0, main_job.stderr[-3000:]
    tests = subprocess.run([str(py), "-m", "pytest", "-q", "-p", "no:cacheprovider", *SUBSET],
                           cwd=ROOT, **run)
    assert tests.returncode == 0, tests.stdout[-5000:]
