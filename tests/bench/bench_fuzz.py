"""Fuzzing at scale: the hypothesis properties of the readers run with RIG_FUZZ_EXAMPLES
examples each (default 10,000), as a benchmark (the test suite runs a few dozen). Prints the
examples run, the wall time, the time per example and the peak memory of the run; any
traceback fails the property and is printed by pytest.

    python tests/bench/bench_fuzz.py [EXAMPLES]
"""

import os
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PROPERTIES = [
    "tests/reliability/test_fuzz_logs.py::test_bit_flips_and_truncation_never_crash_a_reader",
    "tests/reliability/test_fuzz.py::test_log_reader_truncated_and_corrupted",
    "tests/reliability/test_fuzz.py::test_log_reader_random_bytes",
    "tests/reliability/test_fuzz.py::test_protocol_loader_mutations",
    "tests/reliability/test_fuzz.py::test_protocol_loader_random_trees",
    "tests/reliability/test_fuzz.py::test_protocol_loader_random_bytes",
    "tests/reliability/test_fuzz.py::test_protocol_loader_aliases_merges_and_units",
    "tests/reliability/test_fuzz.py::test_rig_loader_mutations",
]


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 10_000
    env = {**os.environ, "RIG_FUZZ_EXAMPLES": str(n)}
    for prop in PROPERTIES:
        t0 = time.perf_counter()
        res = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                              prop], cwd=ROOT, env=env, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
        verdict = "passed" if res.returncode == 0 else "FAILED"
        print(f"{prop.split('::')[1]:<52} {n} examples {verdict} in {wall:.0f} s "
              f"({1e3 * wall / n:.1f} ms each); peak RSS of the runs so far {peak:.0f} MB")
        if res.returncode:
            print(res.stdout[-4000:])


if __name__ == "__main__":
    main()
