"""Valid data only, flagged (issue 25, item 2): a saturated drive or a distorted control signal
ends the run naming it, and what was recorded meanwhile is marked not valid by
``rig analyze``; the same dwell without the fault stays valid."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from analysis.recording import read
from rig.cli import main
from rig.control.distortion import distortion

DWELL = str(Path(__file__).resolve().parents[2] / "protocols" /
            "dwell-fig3-26hz-k42.1kN-p0.95.yaml")


def _run(tmp_path: Path, name: str, backend: str) -> tuple[int, Path]:
    log = tmp_path / f"{name}.mcap"
    code = main(["run", DWELL, "--yes", "--quiet", "--backend", backend, "--out", str(log)])
    return code, log


def _analyzed(log: Path, capsys) -> dict:
    capsys.readouterr()
    assert main(["analyze", str(log), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.fixture(scope="module")
def clipped_and_clean(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("validity")
    # the amplifier clips at 0.2 V from 12 s, two seconds into the dwell's 10 s record
    return _run(tmp, "clipped", "sim:faults=amplifier_clip@12s"), _run(tmp, "clean", "sim")


def test_the_clipping_rehearsal_ends_naming_the_drive_limit(clipped_and_clean):
    (code, log), _ = clipped_and_clean
    rec = read(log)
    assert code == 4 and rec.outcome == "aborted"
    reason = rec.end["reason"]
    assert reason.startswith("drive limit reached") or reason.startswith("distortion: ")
    # the log says so block by block: the control signal's distortion beyond the limit
    assert max(c.get("distortion") or 0.0 for c in rec.control) > 0.2
    assert any(e["kind"] == "alarm" and "distorted" in e["message"] for e in rec.events)


@pytest.mark.slow
def test_analyze_marks_the_clipped_record_not_valid_and_the_clean_one_valid(clipped_and_clean,
                                                                            capsys):
    (_, clipped), (code, clean) = clipped_and_clean
    assert code == 0
    bad = _analyzed(clipped, capsys)["steps"][-1]
    good = _analyzed(clean, capsys)["steps"][-1]
    assert bad["kind"] == good["kind"] == "dwell"
    v = bad["validity"]
    assert v["valid"] is False and v["distorted_s"] + v["drive_at_limit_s"] > 0.3
    assert 0.5 < v["recorded_s"] < 10.0  # the record was cut by the abort
    assert all(r["valid"] is False for r in bad["results"])
    assert good["validity"] == {**good["validity"], "valid": True, "drive_at_limit_s": 0.0,
                                "out_of_tolerance_s": 0.0, "distorted_s": 0.0}
    assert all(r["valid"] for r in good["results"])
    # and the text says it first
    capsys.readouterr()
    main(["analyze", str(clipped)])
    lines = capsys.readouterr().out.splitlines()
    step = next(i for i, line in enumerate(lines) if line.startswith("step 3"))
    assert lines[step + 1].strip().startswith("RECORD NOT VALID: ")


def test_the_distortion_of_a_known_signal():
    """THD+N of a sine with a 10% third harmonic and of a clipped sine (a square wave's is
    sqrt(pi^2/8 - 1) = 48.3%), over a block that is no whole number of cycles, the level
    ramping along it."""
    rate, f = 4266.67, 26.0
    t = np.arange(256) / rate
    level = np.linspace(1.0, 1.3, t.size)
    pure = level * np.sin(2 * np.pi * f * t)
    third = pure + 0.1 * level * np.sin(2 * np.pi * 3 * f * t)
    assert distortion(pure, rate, f, 0) < 1e-3
    assert abs(distortion(third, rate, f, 0) - 0.1) < 0.01
    square = np.sign(np.sin(2 * np.pi * f * np.arange(4096) / rate))
    assert abs(distortion(square, rate, f, 0) - np.sqrt(np.pi**2 / 8 - 1)) < 0.01


@pytest.mark.slow
def test_the_figure_says_so_and_is_named_after_its_log(clipped_and_clean, tmp_path):
    from rig.offline.analyze import analyze, plot

    (_, clipped), (_, clean) = clipped_and_clean
    titles = {}
    for log in (clipped, clean):
        rec = read(log)
        results = analyze(rec)
        [png] = [p for p in plot(rec, results, tmp_path) if p.name.endswith("dwell.png")]
        assert png.name.startswith(log.stem + "-step")
        from rig.planning.steps import StepRegistry
        from rig.planning.steps.base import stamp

        dwell = next(r for r in results if r.kind == "dwell")
        fig = StepRegistry.default().get("dwell").figure(dwell, dwell.data)
        stamp(fig, dwell.data)  # as plot() does: the log and the run's date under the title
        titles[log.stem] = fig._suptitle.get_text() if fig._suptitle else \
            fig.axes[0].get_title()
        from datetime import UTC, datetime

        day = datetime.fromtimestamp(rec.run.start_unix_ns / 1e9, UTC).strftime("%Y-%m-%d")
        assert f"{log.stem}.mcap, {day} " in titles[log.stem]
    assert "RECORD NOT VALID" in titles["clipped"]
    assert "RECORD NOT VALID" not in titles["clean"]


@pytest.mark.slow
def test_the_test_report_gives_each_steps_verdict_and_opens_whole_in_a_browser(
        clipped_and_clean, tmp_path):
    import re

    from rig.offline.report import FAIL, PASS
    from tests.browser import chromium, inspect_page

    (_, clipped), (_, clean) = clipped_and_clean
    pages = {}
    for log in (clipped, clean):
        code = main(["report", str(log), "--out", str(tmp_path / f"{log.stem}.html")])
        assert code == 0
        pages[log.stem] = (tmp_path / f"{log.stem}.html").read_text()
    for stem, text in pages.items():
        rec = read(clipped if stem == "clipped" else clean)
        want = PASS if rec.outcome == "completed" else FAIL  # the log's own outcome
        verdict = re.search(r"<p id='verdict' class='\w+'>(\w+): (\w+)", text)
        assert verdict.groups() == (want, rec.outcome)
        for section in ("protocol", "specimen", "equipment", "audit", "steps", "step3"):
            assert f"id='{section}'" in text
        assert "<script" not in text and "src='data:image/png;base64," in text
    step3 = pages["clipped"].split("id='step3'")[1]
    assert re.search(r"class='fail verdict'>FAIL: the run ended in it: aborted", step3)
    assert "alarm at " in step3
    assert "class='pass verdict'>PASS" in pages["clean"].split("id='step3'")[1]
    if chromium() is None:
        pytest.skip("no chromium: install Debian's chromium package to check the page")
    seen = inspect_page((tmp_path / "clipped.html").resolve().as_uri(), tmp_path / "page.png")
    assert seen["broken_images"] == [] and seen["console_errors"] == []
    assert seen["failed_requests"] == []
    assert seen["images"] == pages["clipped"].count("<img ") and seen["tables"] >= 5
