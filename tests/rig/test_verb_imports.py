"""Every verb loads only what it uses: each runs in a fresh interpreter, and the libraries it
must not load are looked for in ``sys.modules`` afterwards (a library loaded is start-up time a
person waits for: scipy.signal 1.3 s, numba 0.3 s and more, matplotlib 0.5 s, pint 0.17 s)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = ROOT / "tests" / "golden" / "rig-log-3-dwell.mcap"
HEAVY = ("numpy", "scipy", "scipy.signal", "scipy.optimize", "numba", "matplotlib", "dask",
         "distributed", "pyarrow", "foxglove", "pydantic", "pint")
SCRIPT = f"""
import contextlib, io, json, sys
HEAVY = {HEAVY!r}
from rig.cli import main
with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
    try:
        code = main(sys.argv[1:])
    except SystemExit as exc:
        code = exc.code
print(json.dumps({{"code": code, "loaded": [m for m in HEAVY if m in sys.modules]}}))
"""


def _loaded(*argv: str, cwd: Path) -> tuple[int, set[str]]:
    out = subprocess.run([sys.executable, "-c", SCRIPT, *argv], cwd=cwd, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout.strip().splitlines()[-1])
    return got["code"], set(got["loaded"])


@pytest.mark.parametrize(("argv", "forbidden"), [
    (("--help",), {"numpy", "scipy", "numba", "matplotlib", "pydantic", "pint"}),
    (("check", "protocols/sweep-16hz-k42.1kN-p0.95.yaml"),
     {"numba", "scipy.signal", "matplotlib", "dask", "foxglove", "pint"}),
    (("info", str(GOLDEN)), {"numba", "scipy", "matplotlib", "dask", "pint"}),
    (("predict", "--frequency", "16Hz", "--spring", "42.1kN/m", "--preload-ratio", "0.95",
      "--excitation", "5mN"), {"matplotlib", "dask", "scipy.signal", "pint"}),
    (("run", "protocols/dwell-fig3-26hz-k42.1kN-p0.95.yaml", "--yes", "--quiet"),
     {"scipy.signal", "matplotlib", "dask", "pint"}),
], ids=["help", "check", "info", "predict", "run"])
def test_a_verb_loads_only_what_it_uses(argv, forbidden, tmp_path):
    args = [a if not a.startswith("protocols/") else str(ROOT / a) for a in argv]
    if argv[0] == "run":
        args += ["--out", str(tmp_path / "run.mcap")]
    code, loaded = _loaded(*args, cwd=tmp_path)
    assert code in (0, None), (argv, code)
    assert not loaded & forbidden, f"rig {argv[0]} loaded {sorted(loaded & forbidden)}"
