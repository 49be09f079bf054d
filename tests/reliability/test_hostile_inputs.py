"""Input that cannot hurt: every hostile protocol or rig file gets one clear
``file:line: key: message`` and exit status 2, with bounded memory (the benchmark
tests/bench/bench_hostile.py prints the time and memory of each)."""

import json
import re
import subprocess
import sys
import tracemalloc
from pathlib import Path

import pytest

from rig.cli import main as rig_main
from rig.files.protocol import load_protocol
from rig.files.yamlfile import FileError
from tests.reliability.hostile_inputs import CASES, expected_words, write_case

#: The memory one bad input may take while it is read (tracemalloc peak).
MAX_BYTES = 200 * 2**20


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CASES))
def test_a_hostile_file_is_refused_clearly(tmp_path, name, capsys):
    path = write_case(tmp_path, name)
    tracemalloc.start()
    try:
        with pytest.raises(FileError) as err:
            load_protocol(path)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < MAX_BYTES
    assert expected_words(name) in str(err.value), str(err.value)
    assert rig_main(["check", path]) == 2
    out = capsys.readouterr().err
    assert "Traceback" not in out
    # file:line: key: message (the key may be empty for a whole-file problem)
    first = out.splitlines()[0]
    assert re.match(r"rig check: error: [^:]+\.yaml(:\d+)?: ", first), first


ROOT = Path(__file__).resolve().parents[2]
SHIPPED = "dwell-fig3-26hz-k2370kN-p0.95.yaml"
#: What `rig check` must not import, to refuse a bad file or to check a protocol: each takes
#: from a tenth of a second to a second to import here (scipy.signal alone 0.96 s, through the
#: sweep law of rig.planning.plan; dask 0.09 s, through pint), and the answers are due in under 1 s
#: and
#: 0.5 s (bench_hostile.py prints the first).
HEAVY = ("scipy.signal", "scipy.integrate", "scipy.optimize", "numba", "sim.backend",
         "foxglove", "mcap", "dask", "distributed", "pyarrow", "matplotlib", "pandas")


@pytest.mark.parametrize("bad", [True, False], ids=["bad file", "shipped protocol"])
def test_checking_a_file_loads_no_heavy_library(tmp_path, bad):
    path = write_case(tmp_path, "spec 1.0") if bad else ROOT / "protocols" / SHIPPED
    script = (f"import json, sys\nfrom rig.cli import main\ncode = main(['check', {str(path)!r}])\n"
              f"print(json.dumps([code, [m for m in {HEAVY!r} if m in sys.modules]]))")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=60, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == [2 if bad else 0, []], out.stdout


@pytest.mark.parametrize("spec, words", [
    ("sim:faults=amplifier_clip@1s=1e400", "amplifier's output limit"),
    ("sim:faults=amplifier_clip@1s=-0.2", "amplifier's output limit"),
    ("sim:faults=lost_samples@1s=2.5", "whole number"),
    ("sim:faults=device_error@1s=5", "error code"),
    ("sim:faults=accel_open@1e400s", "time must be"),
    ("sim:faults=accel_open@1s=3", "takes no value"),
    ("sim:pace=1e400", "pace"),
    ("sim:latency=-3", "latency"),
    ("sim:seed=x", "seed"),
    ("sim:module=quantum", "module"),
])
def test_fault_and_option_values_are_validated(tmp_path, spec, words, capsys):
    from tests.rig.helpers import protocol_text

    path = tmp_path / "p.yaml"
    path.write_text(protocol_text("    - dwell: {frequency: 16 Hz, excitation: 5 mN}\n"))
    assert rig_main(["run", str(path), "--yes", "--quiet", "--backend", spec,
                     "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err
    assert not list(tmp_path.glob("*.mcap"))  # nothing was run, no log was made
