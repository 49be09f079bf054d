"""`rig run` in a real terminal (tmux, 80 columns): the prompt and its instruction stay
visible, the live frame fits, the final frame is final, and the next step is said."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.rig.helpers import protocol_text

ROOT = Path(__file__).resolve().parents[2]
TMUX = shutil.which("tmux")


@pytest.mark.slow
@pytest.mark.skipif(TMUX is None, reason="tmux is not installed (apt-get install tmux)")
def test_rig_run_in_an_80_column_terminal(tmp_path):
    proto = tmp_path / "p.yaml"
    proto.write_text(protocol_text("""\
        - prompt: Mount the 42.1 kN/m spring and set the micrometer, then confirm.
        - dwell: {frequency: 16 Hz, excitation: 12 mN, settle: 1 s, record: 3 s}
        """))
    sock, name = f"rig-test-{os.getpid()}", "run"
    tmux = [TMUX, "-L", sock]
    cmd = (f"cd {ROOT} && {sys.executable} -m rig.cli run {proto} --out {tmp_path}; "
           f"{TMUX} -L {sock} wait-for -S done; {TMUX} -L {sock} wait-for never")
    subprocess.run([*tmux, "new-session", "-d", "-s", name, "-x", "80", "-y", "50", cmd],
                   check=True)
    try:
        # the keystroke waits in the terminal until the prompt reads it
        subprocess.run([*tmux, "send-keys", "-t", name, "Enter"], check=True)
        subprocess.run([*tmux, "wait-for", "done"], check=True, timeout=180)
        screen = subprocess.run([*tmux, "capture-pane", "-p", "-t", name, "-S", "-100"],
                                capture_output=True, text=True, check=True).stdout
    finally:
        subprocess.run([*tmux, "kill-server"], check=False)
    lines = screen.rstrip().splitlines()
    text = "\n".join(lines)
    assert "Mount the 42.1 kN/m spring" in text, text
    assert "press Enter to continue" in text, text
    assert "done, completed" in text, text  # the final frame
    assert "mN (" in text and " g)" in text  # levels in mN beside g
    assert "completed: the protocol ran to its end" in text
    assert any(line.startswith("next: rig analyze") for line in lines), text
    assert "…" not in text  # nothing cut at 80 columns
    assert all(len(line) <= 80 for line in lines)
