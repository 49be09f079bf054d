"""Control on several channels (issue 28): the base accelerometer and one on the fixture that
the simulated rig reads at 1.25 times the base acceleration (its ``simulator_gain``); for each
strategy, the signal held on the target is the right one, by an offline least-squares fit of
each channel's fundamental over the recorded dwell (not the controller's own figures)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from analysis.harmonics import fit_harmonics
from analysis.recording import read
from rig.cli import main
from rig.files.protocol import load_protocol
from rig.files.yamlfile import FileError

G = 9.80665
RIGS = Path(__file__).resolve().parents[2] / "protocols" / "rigs"
TARGET_G = 0.05


def _protocol(tmp_path, control: str) -> Path:
    p = tmp_path / "p.yaml"
    p.write_text(f"""spec: 1
name: two-accelerometers
rig: {RIGS / "harne-wang-2015-fixture.yaml"}
specimen: {{spring_stiffness: 2370 kN/m, preload_ratio: 0}}
limits: {{base_acceleration: 1 g, drive: 1 V, response_velocity: 1000 mm/s}}
control: {control}
steps:
  - dwell: {{frequency: 26 Hz, excitation: {TARGET_G} g, settle: 1 s, record: 2 s}}
""")
    return p


def _amplitudes(log: Path):
    """(each control channel's fundamental over the recorded dwell, g; the recording)."""
    rec = read(log)
    seg = next(s for s in rec.segments if s.segment.label == "record")
    first = int(np.searchsorted(rec.index, seg.drive_index + rec.run.ai_latency_samples))
    n = seg.samples
    return {name: abs(fit_harmonics(rec.data[rec.channels.index(name), first:first + n],
                                    rec.sample_rate_hz, 26.0, n_harmonics=1).phasors[0]) / G
            for name in ("acceleration", "fixture")}, rec


@pytest.mark.slow
@pytest.mark.parametrize("strategy, held", [
    ("average", lambda a: (a["acceleration"] + a["fixture"]) / 2),
    ("maximum", lambda a: a["fixture"]),
    ("minimum", lambda a: a["acceleration"]),
])
def test_each_strategy_holds_the_right_signal_on_the_target(tmp_path, strategy, held):
    proto = _protocol(tmp_path, f"{{channels: [acceleration, fixture], strategy: {strategy}}}")
    log = tmp_path / f"{strategy}.mcap"
    assert main(["run", str(proto), "--yes", "--quiet", "--out", str(log)]) == 0
    amps, rec = _amplitudes(log)
    assert amps["fixture"] / amps["acceleration"] == pytest.approx(1.25, rel=0.01)  # the rig
    assert abs(20 * math.log10(held(amps) / TARGET_G)) < 0.25
    # the log keeps each channel's amplitude and which one controlled
    last = [c for c in rec.control if c["segment"] == "record"][-1]
    assert set(last["control_channels"]) == {"acceleration", "fixture"}
    assert last["controlled_by"] == {"average": "average", "maximum": "fixture",
                                     "minimum": "acceleration"}[strategy]


@pytest.mark.parametrize("channels, words", [
    ("[acceleration, nope]", "has no such channel"),
    ("[acceleration, velocity]", "measures acceleration"),
    ("[fixture, fixture]", "named twice"),
])
def test_a_control_channel_that_cannot_be_is_refused_naming_the_key(tmp_path, channels, words):
    with pytest.raises(FileError) as err:
        load_protocol(_protocol(tmp_path, f"{{channels: {channels}}}"))
    assert "control.channels" in str(err.value) and words in str(err.value)
