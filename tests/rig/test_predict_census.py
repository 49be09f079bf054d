"""``rig predict --census``: the brute-force scan beside the continuation, both ways: what the
continuation has is said to be had, and an orbit it does not have is a miss with exit status 1.

References: Fig 6's two coexisting stable orbits (29.0 and 109.0 mm/s at 5.82 mN, 16 Hz,
42.1 kN/m, preload 0.95: the paper's figure and an independent long integration with Newton
shooting), and the scan run in this process against the same scan on Dask.
"""

from __future__ import annotations

import json

import pytest

from analysis.exact import ExactDiagram
from rig.cli import main

FIG6 = ["predict", "--frequency", "16Hz", "--spring", "42.1 kN/m", "--preload", "0.95"]


def census_lines(out: str) -> list[str]:
    start = out.index("# census (brute force")
    return out[start:].splitlines()


@pytest.mark.slow
def test_fig6_both_stable_orbits_are_reached_and_the_continuation_has_them(capsys):
    code = main([*FIG6, "--excitation", "5.82mN", "--census"])
    out = capsys.readouterr().out
    assert code == 0
    lines = census_lines(out)
    had = [line for line in lines if "continuation has it" in line and line[0] != "#"]
    assert len(had) == 2
    assert any("the 109.0 mm/s symmetric orbit" in line for line in had)
    assert any("the 29.0 mm/s symmetric orbit" in line for line in had)
    assert "146 starts" in lines[0]
    assert lines[-1].endswith("0 MISSED")


@pytest.mark.slow
def test_an_orbit_the_continuation_lacks_is_a_miss_and_exit_status_1(capsys, monkeypatch):
    # the continuation made blind to the large response (as it was before it was checked):
    # the scan still reaches it, and says so
    real = ExactDiagram.orbits_at
    monkeypatch.setattr(ExactDiagram, "orbits_at", lambda self, value: [
        o for o in real(self, value) if o.velocity_amplitude < 0.08])
    code = main([*FIG6, "--excitation", "5.82mN", "--census"])
    out = capsys.readouterr().out
    assert code == 1
    missed = [line for line in census_lines(out) if "MISSED by continuation" in line]
    assert len(missed) == 1 and "period 1, on no branch" in missed[0]
    assert "peak velocity 102.1 mm/s" in missed[0]  # the 109.0 mm/s orbit's peak
    assert census_lines(out)[-1].endswith("1 MISSED")


@pytest.mark.slow
def test_the_scan_on_dask_is_the_scan_in_process(capsys):
    args = [*FIG6, "--excitation", "5.82mN:6.5mN:2", "--census", "--json"]
    assert main(args) == 0
    here = json.loads(capsys.readouterr().out)["census"]
    assert main([*args, "--workers", "1"]) == 0
    captured = capsys.readouterr()
    assert "census on dask: 1 workers, 2 values" in captured.err
    assert json.loads(captured.out)["census"] == here
    assert [len(c["reached"]) for c in here] == [2, 2]  # both orbits coexist from 5.71 mN
    assert not any(r["missed"] for c in here for r in c["reached"])


@pytest.mark.slow
def test_a_frequency_response_is_scanned_at_its_count_of_frequencies(capsys):
    # 16.1 Hz is 3e-5 Hz below the high branch's fold: the stable orbit there lies between
    # the fold and the continuation's last point before it (the scan found it missing once)
    code = main([*FIG6, "--excitation", "5.82mN", "--frequency", "15.9Hz:16.1Hz:3",
                 "--census"])
    out = capsys.readouterr().out
    assert code == 0, out
    rows = [line for line in census_lines(out)[2:-1] if line.strip()]
    assert {line.split()[0] for line in rows} == {"15.900", "16.000", "16.100"}
    assert census_lines(out)[-1].startswith("# census: ") and "at 3 values" in out


@pytest.mark.parametrize("extra", [["--one-term-only"], ["--workers", "0"]])
def test_census_refuses_what_it_cannot_check(capsys, extra):
    assert main([*FIG6, "--excitation", "5.82mN", "--census", *extra]) == 2
    assert capsys.readouterr().err.strip()
