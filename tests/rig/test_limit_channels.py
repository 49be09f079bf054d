"""Limit channels (issue 28): the beam's velocity and a fixture accelerometer, each with its
own limit (the fixture's a profile in frequency), on a sweep of the simulated rig. The notch
follows whichever limits and the log says which; the fixture's amplitude where it limits is
fitted offline from its samples against its profile by hand."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from analysis.harmonics import fit_harmonics
from analysis.recording import read
from rig.cli import main
from rig.control.limiting import ResponseLimitSettings
from rig.files.protocol import load_protocol
from rig.files.yamlfile import FileError

G = 9.80665
RIG = Path(__file__).resolve().parents[2] / "protocols" / "rigs" / "harne-wang-2015-fixture.yaml"
FIXTURE_LIMIT = [(20.0, 0.058 * G), (40.0, 0.058 * G), (44.0, 1.0 * G)]


def _protocol(tmp_path, limits: str) -> Path:
    p = tmp_path / "p.yaml"
    p.write_text(f"""spec: 1
name: two-limits
rig: {RIG}
specimen: {{spring_stiffness: 2370 kN/m, preload_ratio: 0}}
limits: {{base_acceleration: 1 g, drive: 1 V, response_velocity: 1000 mm/s}}
control:
  response_limit: {{velocity: 30 mm/s}}
  limit_channels:
{limits}
steps:
  - swept_sine: {{from: 20 Hz, to: 80 Hz, rate: 2 oct/min, excitation: 0.05 g}}
""")
    return p


FIXTURE = ("    - channel: fixture\n      profile: [{frequency: 20 Hz, limit: 0.058 g}, "
           "{frequency: 40 Hz, limit: 0.058 g}, {frequency: 44 Hz, limit: 1 g}]")


def test_a_limit_profile_is_log_log_between_its_points_and_flat_beyond():
    s = ResponseLimitSettings("channel", 1.0, profile=((10.0, 1.0), (100.0, 100.0)))
    assert s.limit_at(31.6227766) == pytest.approx(10.0, rel=1e-6)  # by hand: sqrt(10)^2
    assert s.limit_at(5.0) == pytest.approx(1.0) and s.limit_at(500.0) == pytest.approx(100.0)


@pytest.mark.slow
def test_the_notch_follows_whichever_limits_and_the_log_says_which(tmp_path):
    log = tmp_path / "limits.mcap"
    assert main(["run", str(_protocol(tmp_path, FIXTURE)), "--yes", "--quiet",
                 "--out", str(log)]) == 0
    rec = read(log)
    sweep = [c for c in rec.control if c["segment"].startswith("sweep")]
    by = {}
    for c in sweep:
        by.setdefault(c.get("limiting"), []).append(c)
    assert {"fixture", "beam velocity", ""} <= set(by)
    assert all(c["frequency_hz"] < 42 for c in by["fixture"])
    assert all(44 < c["frequency_hz"] < 56 for c in by["beam velocity"])
    starts = {e.get("channel") for e in rec.events if e["kind"] == "notch_start"}
    assert starts == {"fixture", "beam velocity"}
    # where the fixture limits, its amplitude (fitted offline over 0.25 s) is its limit
    rate = rec.sample_rate_hz
    row = rec.channels.index("fixture")
    checked = 0
    for c in by["fixture"][40::60]:  # past the notch's first approach
        f, end = c["frequency_hz"], int(round(c["t"] * rate))
        n = int(0.25 * rate)
        first = int(np.searchsorted(rec.index, end - n))
        x = rec.data[row, first:first + n]
        amp = abs(fit_harmonics(x, rate, f, n_harmonics=1, first_index=first).phasors[0])
        limit = float(np.exp(np.interp(math.log(f), np.log([p for p, _ in FIXTURE_LIMIT]),
                                       np.log([v for _, v in FIXTURE_LIMIT]))))
        assert abs(20 * math.log10(amp / limit)) < 0.5, (f, amp / G)
        checked += 1
    assert checked >= 3


@pytest.mark.parametrize("limits, words", [
    ("    - {channel: nope, limit: 1 g}", "has no such channel"),
    ("    - {channel: fixture, limit: 30 mm/s}", "acceleration"),
    ("    - {channel: fixture}", "exactly one"),
])
def test_a_limit_channel_that_cannot_be_is_refused_naming_the_key(tmp_path, limits, words):
    with pytest.raises(FileError) as err:
        load_protocol(_protocol(tmp_path, limits))
    assert "limit_channels" in str(err.value) and words in str(err.value)
