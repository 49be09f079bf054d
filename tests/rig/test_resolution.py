"""Numbers below an instrument's resolution are shown as such (rig.planning.steps.resolution).

The floor is checked against noise itself: pure noise of the stated rms, fitted as the
analysis fits a response (analysis.harmonics), exceeds the amplitude floor about as often as
the Rayleigh distribution says (exp(-4.5) = 1.1%), and a response ten times the floor is
resolved; end to end, a stepped sine's offsets of a few nanometres print as "< floor"."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from analysis.harmonics import fit_harmonics
from drivers.base import Role
from rig.planning.steps.resolution import KEY, SIGMAS, floors, shown

RATE, F, N = 4096.0, 26.0, 8192
SIGMA = 2e-4  # m/s rms, the shipped vibrometer's velocity noise
NOISE = {Role.BEAM_VELOCITY: (SIGMA, 1e-9), Role.BEAM_DISPLACEMENT: (1e-9, 3e-9)}


def test_the_amplitude_floor_is_what_noise_alone_reaches_1_percent_of_the_time():
    floor = floors({"velocity_amplitude_mm_s": 0.0}, NOISE, N)["velocity_amplitude_mm_s"]
    assert floor == pytest.approx(SIGMAS * SIGMA * math.sqrt(2 / N) * 1e3, rel=1e-12)
    rng = np.random.default_rng(7)
    t = np.arange(N)
    above = 0
    trials = 400
    for _ in range(trials):
        p = fit_harmonics(rng.normal(0, SIGMA, N), RATE, F, n_harmonics=1, first_index=0)
        above += abs(p.phasors[0]) * 1e3 > floor
    assert above / trials < 0.035  # 1.1% expected: 4.4 of 400 (Poisson, 99.9%: at most 13)
    # a response ten times the floor is resolved, and its phase is bounded by it
    v = 10 * floor * 1e-3 * np.sin(2 * np.pi * F * t / RATE) + rng.normal(0, SIGMA, N)
    amp = abs(fit_harmonics(v, RATE, F, n_harmonics=1, first_index=0).phasors[0]) * 1e3
    item = {"velocity_amplitude_mm_s": amp, "phase_deg": 1e-14}
    below = floors(item, NOISE, N)
    assert "velocity_amplitude_mm_s" not in below
    assert below["phase_deg"] == pytest.approx(math.degrees(floor / amp), rel=1e-12)
    assert shown("phase_deg", 1e-14, {KEY: below}) == f"0 +- {below['phase_deg']:.2g}"
    # the phase of an amplitude not resolved is not shown at all
    weak = floors({"velocity_amplitude_mm_s": floor / 2, "phase_deg": 12.0}, NOISE, N)
    assert weak["phase_deg"] is None and shown("phase_deg", 12.0, {KEY: weak}) == "not resolved"


def test_a_mean_below_half_the_least_step_is_not_resolved_however_long_the_record():
    # a noise-free channel: averaging cannot beat its least step
    quiet = {Role.BEAM_DISPLACEMENT: (3e-9 / math.sqrt(12), 3e-9)}
    below = floors({"offset_mm": 1e-6}, quiet, 1e9)
    assert below["offset_mm"] == pytest.approx(0.5 * 3e-9 * 1e3)
    assert floors({"offset_mm": 1e-5}, quiet, 1e9) == {}


@pytest.mark.slow
def test_a_stepped_sines_nanometre_offsets_print_as_below_resolution(tmp_path):
    from tests.rig.helpers import cli, protocol_text, run

    _, _, rec, _ = run(tmp_path, protocol_text(
        "- stepped_sine: {frequencies: [20 Hz, 24 Hz], excitation: 10 mN, settle: 2 s, "
        "record: 4 s}\n"))
    # the floors use the noise the rig file states (0.15 mg, 0.2 mm/s), read from the log
    from rig.planning.steps.resolution import noise_by_role

    noise = noise_by_role(rec)
    assert noise[Role.BEAM_VELOCITY][0] == pytest.approx(0.2e-3)
    assert noise[Role.BASE_ACCELERATION][0] == pytest.approx(0.15e-3 * 9.80665)
    code, out = cli("analyze", str(rec.path), "--json")
    assert code == 0
    items = [i for s in json.loads(out)["steps"] for i in s.get("results", ())]
    assert items
    lsb = rec.channel_meta["displacement"].resolution * 1e3
    for item in items:
        below = item.get(KEY, {})
        # the offset of a symmetric orbit: nanometres, at most a few of the channel's steps
        if abs(item["offset_mm"]) < 0.5 * lsb:
            assert below.get("offset_mm") == pytest.approx(0.5 * lsb)
        else:
            assert "offset_mm" not in below
        assert "velocity_amplitude_mm_s" not in below  # tens of mm/s: resolved
    assert any("offset_mm" in i.get(KEY, {}) for i in items)
    code, text = cli("analyze", str(rec.path))
    assert f"offset_mm < {0.5 * lsb:.2g}" in text
