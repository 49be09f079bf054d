"""Benchmark (issue 27): periods per backbone point, from the level step to the recorded point
(target at most 50; Hippold et al. report about 100), the phase error rms while locked, and the
time per point of a phase sweep. Runs the shipped backbone of the uncompressed motor (on the
paper's rig file, then on the one with the short loop), and the shipped phase sweep at 5 mN
through its fold (51.09-52.24 Hz by the exact continuation; the short loop) on the simulated
rig, each as ``rig run`` then ``rig analyze --json`` in this process, and prints each point and
min / median / max. Run: ``python tests/bench/bench_phase_lock.py``. Not a timed test.
"""

from __future__ import annotations

import contextlib
import io
import json
import tempfile
from pathlib import Path

import numpy as np

from rig.cli import main

ROOT = Path(__file__).resolve().parents[2]
BACKBONE = ROOT / "protocols" / "backbone-k2370kN-p0.yaml"
SWEEP = ROOT / "protocols" / "phase-sweep-k2370kN-p0.yaml"
FAST_RIG = ROOT / "protocols" / "rigs" / "harne-wang-2015-fast-loop.yaml"


def _points(protocol: Path, tmp: Path) -> tuple[str, list[dict]]:
    log = tmp / f"{protocol.stem}.mcap"
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        main(["run", str(protocol), "--yes", "--quiet", "--out", str(log)])
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        main(["analyze", str(log), "--json"])
    doc = json.loads(out.getvalue())
    rows = [r for s in doc["steps"] for r in s.get("results", []) if "settle_periods" in r]
    return doc["outcome"], rows


def _spread(name: str, values) -> str:
    v = np.asarray(values, dtype=float)
    return f"{name}: {v.min():.4g} / {np.median(v):.4g} / {v.max():.4g} (min / median / max)"


def main_() -> None:
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        fast = tmp / "backbone-fast-loop.yaml"
        fast.write_text(BACKBONE.read_text().replace("rigs/harne-wang-2015.yaml", str(FAST_RIG)))
        for title, protocol in (("backbone", BACKBONE), ("backbone, short loop", fast),
                                ("phase sweep", SWEEP)):
            outcome, rows = _points(protocol, tmp)
            print(f"\n{title} ({protocol.name}): {outcome}, {len(rows)} points recorded")
            for r in rows:
                print(f"  {r['point']:>9}  {r['phase_target_deg']:7.1f} deg  "
                      f"{r['frequency_hz']:8.3f} Hz  settle {r['settle_s']:6.2f} s = "
                      f"{r['settle_periods']:6.0f} periods  error rms "
                      f"{r['phase_error_rms_deg']:.3f} deg")
            rows = [r for r in rows if np.isfinite(r["phase_error_rms_deg"])]  # a cut point: out
            if rows:
                print("  " + _spread("periods per point", [r["settle_periods"] for r in rows])
                      + "; target at most 50")
                print("  " + _spread("phase error rms, deg", [r["phase_error_rms_deg"]
                                                              for r in rows]))
                print("  " + _spread("time per point, s (settle + 1 s record)",
                                     [r["settle_s"] + 1.0 for r in rows]))


if __name__ == "__main__":
    main_()
