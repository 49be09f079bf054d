"""Security: YAML is only ever loaded safely; paths from protocol files cannot escape the
output folder; nothing listens on the network."""

import re
from pathlib import Path

import psutil
import pytest

from rig.files.protocol import load_protocol
from rig.files.yamlfile import FileError
from rig.session.assemble import safe_name
from tests.rig.helpers import protocol_text, run

ROOT = Path(__file__).resolve().parents[2]


def test_yaml_is_loaded_safely_everywhere():
    unsafe = re.compile(r"yaml\.(load|load_all|unsafe_load|full_load)\s*\(|Loader=yaml\.(Loader|"
                        r"FullLoader|UnsafeLoader)|yaml\.(Loader|FullLoader|UnsafeLoader)\(")
    # ruamel.yaml (the rig file's revisions) only with its round-trip or safe loader
    ruamel = re.compile(r"YAML\((?!typ=\"(rt|safe)\"\))")
    offenders = []
    for pkg in ("rig", "analysis", "drivers", "sim"):
        for f in (ROOT / pkg).rglob("*.py"):
            for n, line in enumerate(f.read_text().splitlines(), 1):
                if unsafe.search(line) or ruamel.search(line):
                    offenders.append(f"{f}:{n}: {line.strip()}")
    assert not offenders, offenders


def test_the_round_trip_loader_constructs_no_python_object():
    from ruamel.yaml import YAML

    data = YAML(typ="rt").load("a: !!python/object/apply:os.system ['touch /tmp/pwned-rt']\n")
    assert not Path("/tmp/pwned-rt").exists()
    assert list(data["a"]) == ["touch /tmp/pwned-rt"]  # a tagged list, nothing run


def test_yaml_tags_that_would_run_code_are_refused(tmp_path):
    p = tmp_path / "p.yaml"
    p.write_text(protocol_text("    - prompt: hi\n").replace(
        "name: test", "name: !!python/object/apply:os.system ['touch /tmp/pwned']"))
    with pytest.raises(FileError, match="not valid YAML"):
        load_protocol(p)
    assert not Path("/tmp/pwned").exists()


@pytest.mark.parametrize("name", ["../../etc/passwd", "/abs/path", "a/b\\c", "..", "   ",
                                  "x" * 500, "na\x00me", "Fig 5: 16 Hz!"])
def test_log_names_from_protocol_names_stay_in_the_output_folder(name):
    safe = safe_name(name)
    assert safe and "/" not in safe and "\\" not in safe and ".." not in safe
    assert not safe.startswith(".") and len(safe) <= 80
    assert re.fullmatch(r"[A-Za-z0-9._-]+", safe)


def test_nothing_listens_on_the_network(tmp_path):
    proc = psutil.Process()
    result, *_ = run(tmp_path, protocol_text(
        "    - dwell: {frequency: 26 Hz, excitation: 5 mN, settle: 0.5 s, record: 0.5 s}\n"))
    assert result.outcome == "completed"
    listening = [c for c in proc.net_connections(kind="inet") if c.status == psutil.CONN_LISTEN]
    assert listening == []
