"""Hostile protocol and rig files through `rig check` as a person runs it (a new process
each): the worst wall time and the worst peak memory, against 1 s and 200 MB.

    python tests/bench/bench_hostile.py
"""

import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from tests.reliability.hostile_inputs import CASES, write_case  # noqa: E402


def main():
    worst_t, worst_name, worst_kb = 0.0, "", 0
    for name in CASES:
        folder = Path(tempfile.mkdtemp())
        path = write_case(folder, name)
        # GNU time reports the child's own peak (RUSAGE_CHILDREN would keep the largest ever)
        timer = ["/usr/bin/time", "-f", "%M"] if Path("/usr/bin/time").exists() else []
        t0 = time.perf_counter()
        res = subprocess.run([*timer, sys.executable, "-m", "rig.cli", "check", path],
                             capture_output=True, text=True)
        dt = time.perf_counter() - t0
        if timer:
            kb = int(res.stderr.strip().splitlines()[-1])
            res.stderr = "\n".join(res.stderr.strip().splitlines()[:-1])
        else:
            kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        worst_kb = max(worst_kb, kb)
        if dt > worst_t:
            worst_t, worst_name = dt, name
        status = "exit 2" if res.returncode == 2 else f"EXIT {res.returncode}"
        print(f"{name:<36} {dt:5.2f} s  {status}  {res.stderr.strip().splitlines()[0][:90]}")
    print(f"worst: {worst_t:.2f} s ({worst_name}; target 1 s), peak RSS of any run "
          f"{worst_kb / 1024:.0f} MB (target 200 MB), {len(CASES)} files")


if __name__ == "__main__":
    main()
