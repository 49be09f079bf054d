"""``rig reproduce --quick``: the report's page in a real headless Chromium: every figure
loads, every table is there, no script error, nothing fails to load. The screenshot is kept in
``tests/artefacts/`` (a test artefact, not in the repository)."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import pytest

from tests.browser import chromium, inspect_page

ARTEFACTS = Path(__file__).resolve().parents[1] / "artefacts"


@pytest.mark.slow
def test_the_report_opens_whole_in_a_browser(tmp_path, monkeypatch):
    from rig.commands.reproduce import main
    from rig.workflows.reproduce import orbits

    made = []

    class Seen(orbits.ExactOrbits):
        def __init__(self):
            super().__init__()
            made.append(self)

    monkeypatch.setattr(orbits, "ExactOrbits", Seen)
    out = tmp_path / "report"
    args = argparse.Namespace(out=str(out), quick=True, scheduler=None, workers=2, quiet=True)
    assert main(args) == 0
    page = out / "index.html"
    text = page.read_text()
    for fig in ("3", "4", "5", "6", "7", "8"):
        assert f"id='fig{fig}'" in text
    images = re.findall(r"<img src='([^']+)'", text)
    assert len(images) >= 7 and all((out / i).stat().st_size > 10_000 for i in images)
    assert "<script" not in text
    assert "QUICK" in text  # a shortened reproduction says so
    # every exact orbit the sections drew was made on the cluster ahead of them
    [theory] = made
    assert theory.computed_here == 0 and len(theory._known) >= 8 + 3
    # a dwell's orbits, read off its analysis's diagram, are those made for the drive alone
    from rig.workflows.reproduce.sections import AMPLIFICATION_FORCE, exact_orbits

    dwells = [k for k in theory._known if k[1] == 26.0 and k[2] != AMPLIFICATION_FORCE]
    assert len(dwells) == 8
    for key in dwells[:2]:  # the stiffest spring's, of Fig. 3 and of Fig. 4
        alone = exact_orbits(*key)
        assert len(alone) == len(theory._known[key]) >= 1, key
        for a, b in zip(alone, theory._known[key], strict=True):
            assert a.family == b.family
            assert a.velocity_amplitude == pytest.approx(b.velocity_amplitude, rel=1e-9)
    # the runs wrote one row each; the store holds each log's analysis rows, made once
    from rig.workflows.campaign.store import ResultStore

    rows = ResultStore(out / "campaign").rows()
    sweeps = [r for r in rows if r["step_kind"] == "level_sweep"]
    assert {r["outcome"] for r in rows} == {"completed"}
    assert len({r["task"] for r in sweeps}) == 24
    assert all(r["excitation_mN"] is not None for r in sweeps)
    assert {r["direction"] for r in sweeps} >= {"up", "down"}
    if chromium() is None:
        pytest.skip("no chromium: install Debian's chromium package (apt-get install chromium)"
                    " to check the page in a browser")
    ARTEFACTS.mkdir(exist_ok=True)
    seen = inspect_page(page.resolve().as_uri(), ARTEFACTS / "reproduce-report.png")
    assert seen["broken_images"] == [], seen["broken_images"]
    assert seen["console_errors"] == [], seen["console_errors"]
    assert seen["failed_requests"] == [], seen["failed_requests"]
    assert seen["images"] == len(images) and seen["tables"] >= 6
    assert (ARTEFACTS / "reproduce-report.png").stat().st_size > 50_000
