"""Malformed protocol and rig files: every error names the file, the line and the key."""

import re
import textwrap
from pathlib import Path

import pytest

from rig.files.config import load_rig
from rig.files.protocol import load_protocol
from rig.files.yamlfile import FileError

RIG = Path(__file__).resolve().parents[2] / "protocols" / "rigs" / "harne-wang-2015.yaml"

GOOD = """\
spec: 1
name: t
rig: {rig}
specimen:
  spring_stiffness: 42.1 kN/m
  preload_ratio: 0.95
limits:
  base_acceleration: 2 g
  drive: 2 V
  response_velocity: 1500 mm/s
steps:
  - dwell: {{frequency: 26 Hz, excitation: 10 mN, settle: 1 s, record: 1 s}}
"""


GOOD = GOOD.format(rig=RIG)


def write(tmp_path, text, name="p.yaml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def test_the_good_file_loads(tmp_path):
    assert load_protocol(write(tmp_path, GOOD)).name == "t"


# (what is changed, expected line, expected key, expected words in the message)
BAD_PROTOCOLS = [
    (("spec: 1\n", ""), 1, "spec", "missing"),
    (("spec: 1", "spec: 2"), 1, "spec", "not supported"),
    (("name: t", "name: t\ncolour: red"), 3, "colour", "unknown key; allowed keys here"),
    (("frequency: 26 Hz", "frequency: 26"), 12, "steps[0].dwell.frequency", "no unit"),
    (("frequency: 26 Hz", "frequency: 26 mN"), 12, "steps[0].dwell.frequency",
     "is a force; expected frequency"),
    (("frequency: 26 Hz", "frequency: 500 Hz"), 12, "steps[0].dwell.frequency",
     "out of range"),
    (("- dwell:", "- soak:"), 12, "steps[0].soak", "unknown step; steps are"),
    (("  - dwell: {frequency: 26 Hz, excitation: 10 mN, settle: 1 s, record: 1 s}",
      "  - dwell: {frequency: 26 Hz, excitation: 10 mN}\n    ring_down: {frequency: 1 Hz}"),
     12, "steps[0]", "each step is one key"),
    (("settle: 1 s", "settle: 1 s, hold: 2 s"), 12, "steps[0].dwell.hold",
     "unknown key; allowed keys here: excitation, frequency, record, settle"),
    (("frequency: 26 Hz, ", ""), 12, "steps[0].dwell.frequency", "missing"),
    (("preload_ratio: 0.95", "preload_ratio: 0.95\n  compression: 0.2 mm"), 4, "specimen",
     "exactly one"),
    (("drive: 2 V", "drive: 20 V"), 9, "limits.drive", "out of range"),
    (("drive: 2 V", "drive: 3 V"), 9, "limits.drive", "beyond the rig's hard limit"),
    (("excitation: 10 mN", "excitation: -10 mN"), 12, "steps[0].dwell.excitation",
     "at least 0"),
    (("name: t", "name: [t"), 3, "", "not valid YAML"),  # found where the list fails
    (("name: t", "name: t\nname: u"), 3, "name", "given twice"),
    (("  - dwell: {frequency: 26 Hz, excitation: 10 mN, settle: 1 s, record: 1 s}",
      "  - prompt: [1, 2]"), 12, "steps[0].prompt", "line of text"),
    ((f"rig: {RIG}", "rig: nowhere.yaml"), 3, "rig", "no rig file"),
    (("base_acceleration: 2 g", "base_acceleration: 2 kg"), 8,
     "limits.base_acceleration", "expected acceleration"),
    (("steps:\n", "steps: 3\nx:\n"), 11, "steps", "expected a list"),
    (("record: 1 s", "record: 0 s"), 12, "steps[0].dwell.record", "out of range"),
]


@pytest.mark.parametrize(("change", "line", "key", "words"), BAD_PROTOCOLS,
                         ids=[b[3].split(";")[0] + f"@{b[2]}" for b in BAD_PROTOCOLS])
def test_bad_protocols(tmp_path, change, line, key, words):
    assert change[0] in GOOD
    path = write(tmp_path, GOOD.replace(*change))
    with pytest.raises(FileError) as err:
        load_protocol(path)
    msg = str(err.value)
    assert msg.startswith(str(path)), msg
    assert f":{line}:" in msg, msg
    if key:
        assert re.search(rf":{line}: {re.escape(key)}: ", msg), msg
    assert words in msg, msg
    assert "Traceback" not in msg


def test_at_least_fifteen_bad_inputs():
    assert len(BAD_PROTOCOLS) + len(BAD_RIGS) >= 15


BAD_RIGS = [
    (("spec: 1", "spec: 7"), "spec", "not supported"),
    (("velocity_range: 1000 mm/s/V", "velocity_range: 200 mm/s/V"), "vibrometer",
     "not a range of the OVD-01"),
    (("  block_size: 256", "  block_size: 256\n  blok: 1"), "daq.blok", "unknown key"),
    (("sensitivity: 100 mV/g", "sensitivity: 100 mV"), "channels[0].sensitivity",
     "expected sensitivity_accel"),
    (("role: beam_velocity", "role: beam_velocity\n    unit: m"), "channels[1].unit",
     "values are in m/s"),
    (("role: beam_displacement", "role: fixture_strain"), "channels[2].unit",
     "names its unit"),
    (("  - name: displacement ", "  - name: velocity "), "channels",
     "given twice"),
    (("role: base_acceleration", "role: Base Acceleration"), "channels[0].role",
     "lower-case letters"),
    (("module: ni9234", "module: ni9999"), "daq.module", "'ni9234' or 'x_series'"),
    (("length: 147 mm", "length: -147 mm"), "beam.length", "out of range"),
]


@pytest.mark.parametrize(("change", "key", "words"), BAD_RIGS, ids=[b[1] for b in BAD_RIGS])
def test_bad_rig_files(tmp_path, change, key, words):
    text = RIG.read_text()
    assert change[0] in text
    path = tmp_path / "rig.yaml"
    path.write_text(text.replace(change[0], change[1], 1))
    with pytest.raises(FileError) as err:
        load_rig(path)
    msg = str(err.value)
    assert msg.startswith(f"{path}:"), msg
    assert key in msg and words in msg, msg
    assert re.search(r":\d+: ", msg), msg


@pytest.mark.slow
def test_every_shipped_protocol_is_valid_and_within_its_limits():
    from rig.planning.plan import plan

    folder = Path(__file__).resolve().parents[2] / "protocols"
    files = sorted(folder.glob("*.yaml"))
    assert len(files) >= 30
    for f in files:
        pl = plan(load_protocol(f), predict=False)
        assert pl.ok, f


@pytest.mark.parametrize("text, words", [
    ("    - prompt: No\n", "put the text in quotes"),
    ("    - prompt: yes\n", "put the text in quotes"),
])
def test_yaml_booleans_where_text_is_expected_get_a_hint(tmp_path, text, words):
    from tests.rig.helpers import protocol_text

    path = tmp_path / "p.yaml"
    path.write_text(protocol_text(text))
    with pytest.raises(FileError, match=words) as err:
        load_protocol(path)
    assert f"{path}:" in str(err.value) and "steps[0]" in str(err.value)


def test_a_yaml_boolean_as_the_name_gets_a_hint(tmp_path):
    from tests.rig.helpers import protocol_text

    path = tmp_path / "p.yaml"
    path.write_text(protocol_text("    - dwell: {frequency: 16 Hz, excitation: 5 mN}\n")
                    .replace("name: test", "name: on"))
    with pytest.raises(FileError, match="put the text in quotes") as err:
        load_protocol(path)
    assert ":2: name:" in str(err.value)


@pytest.mark.slow
def test_a_protocol_without_prompts_runs_without_a_terminal(tmp_path, capsys):
    import subprocess
    import sys

    from tests.rig.helpers import protocol_text

    path = tmp_path / "p.yaml"
    path.write_text(protocol_text("    - dwell: {frequency: 16 Hz, excitation: 5 mN, "
                                  "settle: 0.5 s, record: 0.5 s}\n"))
    res = subprocess.run([sys.executable, "-m", "rig.cli", "run", str(path), "--quiet",
                          "--out", str(tmp_path)], stdin=subprocess.DEVNULL,
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    with_prompt = tmp_path / "q.yaml"
    with_prompt.write_text(protocol_text("    - prompt: mount the spring\n"))
    res = subprocess.run([sys.executable, "-m", "rig.cli", "run", str(with_prompt), "--quiet",
                          "--out", str(tmp_path)], stdin=subprocess.DEVNULL,
                         capture_output=True, text=True)
    assert res.returncode == 2 and "1 prompt(s)" in res.stderr
