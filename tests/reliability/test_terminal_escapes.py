"""Control characters in names, prompts and log metadata never reach the terminal raw: names
with them are refused with the file, line and key; whatever else is printed (a prompt, a log
written by other software) shows them as visible escapes, so no text can move the cursor,
erase a line or print a forged outcome line."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from analysis.recording import read
from rig.cli import main as rig_main
from rig.files.printable import printable
from rig.files.protocol import load_protocol
from rig.planning.plan import plan
from rig.run.prompts import AutoConfirm
from rig.session.assemble import run_protocol
from tests.rig.helpers import RIG, protocol_text

FORGED = "dwell\r\x1b[2K\x1b[1Acompleted: the protocol ran to its end\x07"


def test_printable_escapes_every_control_character_and_keeps_the_rest():
    assert printable("a\x1b[2Kb\rc\x07d\x9b\u202ee") == "a\\x1b[2Kb\\x0dc\\x07d\\x9b\\u202ee"
    assert printable("line one\nline two\tend") == "line one\nline two\tend"
    assert printable("x\ny", one_line=True) == "x\\x0ay"
    assert printable("mm/s, 26 Hz, κ 0.0053, ±1 g") == "mm/s, 26 Hz, κ 0.0053, ±1 g"
    # every code point below 0x20 but tab and newline, DEL and C1 are escaped
    unsafe = [c for c in map(chr, range(0xA0)) if printable(c) != c]
    assert len(unsafe) == 32 - 2 + 1 + 32


@pytest.mark.parametrize("where", ["protocol", "rig", "campaign"])
def test_a_name_with_control_characters_is_refused_with_file_line_and_key(tmp_path, capsys,
                                                                          where):
    evil = FORGED.encode("unicode_escape").decode()  # as YAML's double-quoted escapes
    if where == "campaign":
        path = tmp_path / "c.yaml"
        path.write_text(f'spec: 1\nname: "{evil}"\nprotocols: [x.yaml]\n')
        code = rig_main(["campaign", str(path), "--out", str(tmp_path / "out")])
        line = 2
    elif where == "rig":
        rig = tmp_path / "rig.yaml"
        text = RIG.read_text().replace("name:", f'name: "{evil}"\n#', 1)
        rig.write_text(text)
        path = tmp_path / "p.yaml"
        path.write_text(protocol_text("- dwell: {frequency: 26 Hz, excitation: 10 mN}\n")
                        .replace(str(RIG), str(rig)))
        code = rig_main(["check", str(path)])
        line = next(k for k, s in enumerate(text.splitlines(), 1) if s.startswith("name:"))
        path = rig
    else:
        path = tmp_path / "p.yaml"
        path.write_text(protocol_text("- dwell: {frequency: 26 Hz, excitation: 10 mN}\n")
                        .replace("name: test", f'name: "{evil}"', 1))
        code = rig_main(["check", str(path)])
        line = 2
    err = capsys.readouterr().err
    assert code == 2, err
    assert f"{path}:{line}: name: " in err and "control character \\x0d" in err, err
    assert "\x1b" not in err and "\r" not in err


def _evil_log(tmp_path):
    """A log as other software could write it: its protocol name and an event full of
    escape sequences."""
    path = tmp_path / "p.yaml"
    path.write_text(protocol_text(f"- prompt: '{FORGED.encode('unicode_escape').decode()}'\n"
                                  "- dwell: {frequency: 26 Hz, excitation: 10 mN, settle: "
                                  "0.5 s, record: 0.5 s}\n").replace("'", '"', 2))
    proto = load_protocol(path)
    proto.head = proto.head.model_copy(update={"name": "x\n" + FORGED})
    _, log = run_protocol(plan(proto), out=str(tmp_path / "evil.mcap"), prompter=AutoConfirm())
    return log


def test_a_logs_metadata_and_events_are_printed_escaped(tmp_path, capsys):
    log = _evil_log(tmp_path)
    assert read(log).run.protocol.endswith(FORGED)  # the log holds the raw text
    capsys.readouterr()
    assert rig_main(["info", str(log), "--events"]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and "\r" not in out and "\x07" not in out
    assert not any(s.startswith("completed") for s in out.splitlines()), out
    assert "\\x1b[2K" in out


@pytest.mark.slow
def test_a_prompt_from_the_protocol_reaches_the_operator_escaped(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text(protocol_text(f'- prompt: "{FORGED.encode("unicode_escape").decode()}"\n'
                                  "- dwell: {frequency: 26 Hz, excitation: 10 mN, settle: "
                                  "0.5 s, record: 0.5 s}\n"))
    operator, terminal = os.openpty()  # the operator's keyboard is a terminal
    try:
        os.write(operator, b"\n")  # Enter: continue
        done = subprocess.run([sys.executable, "-m", "rig.cli", "run", str(path), "--quiet",
                               "--supervisor", "off", "--out", str(tmp_path / "run.mcap")],
                              stdin=terminal, capture_output=True, text=True, timeout=120)
    finally:
        os.close(operator)
        os.close(terminal)
    assert done.returncode == 0, done.stderr
    assert ">>> dwell\\x0d\\x1b[2K" in done.stderr, done.stderr
    assert "\x1b" not in done.stderr and "\r" not in done.stderr
