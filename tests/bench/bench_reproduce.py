"""Benchmark (issue 14): ``rig reproduce`` end to end on this machine (the paper's campaign on a
local Dask cluster sized to the machine, its analysis and the report), as a person runs it.
Target: at most 3 minutes. Run: ``python tests/bench/bench_reproduce.py``. Not a timed test.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGET_S = 180.0


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "report"
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "rig.cli", "reproduce", "--out", str(out),
                        "--quiet"], check=True)
        wall = time.perf_counter() - t0
        figures = sorted(p.name for p in out.iterdir() if p.suffix in (".png", ".svg"))
        print(f"rig reproduce: {wall:.0f} s ({wall / 60:.1f} min) for a report of "
              f"{len(figures)} figures (target <= {TARGET_S / 60:.0f} min: "
              f"{wall / TARGET_S:.2f} of it)")


if __name__ == "__main__":
    main()
