"""Channels as a list, roles open: a fourth channel (a force gauge on the armature, computed by
the simulated rig from its model) is logged, limited, plotted and analysed. The reference for
its values is the closed form of the shaker's coil: force constant x amplifier output, the
amplifier a first-order low-pass (the rig file's 50 N/V and 1000 Hz)."""

import math
from pathlib import Path

import numpy as np
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader

from analysis.harmonics import fit_harmonics
from rig.files.config import load_rig
from rig.files.yamlfile import FileError
from rig.offline.analyze import analyze, plot
from tests.rig.helpers import protocol_text, run

ROOT = Path(__file__).resolve().parents[2]
FORCE_RIG = ROOT / "protocols" / "rigs" / "harne-wang-2015-force-gauge.yaml"
PAPER_RIG = ROOT / "protocols" / "rigs" / "harne-wang-2015.yaml"
DWELL = """\
    - dwell: {frequency: 26 Hz, excitation: 20 mN, settle: 1 s, record: 2 s}
    """


def force_protocol(tmp_path, steps=DWELL, rig_text=None):
    rig = FORCE_RIG
    if rig_text is not None:
        rig = tmp_path / "rig.yaml"
        rig.write_text(rig_text)
    return protocol_text(steps).replace(str(PAPER_RIG), str(rig))


@pytest.fixture(scope="module")
def force_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("force")
    return run(tmp, force_protocol(tmp))


def test_the_rig_file_lists_four_channels_with_an_open_role():
    rig, _ = load_rig(FORCE_RIG)
    assert [c.name for c in rig.channels] == ["acceleration", "velocity", "displacement", "force"]
    force = rig.channel("armature_force")
    assert force.unit == "N" and force.sensitivity == pytest.approx(11.24e-3)
    assert force.limit == 150.0


def test_the_fourth_channel_is_logged_with_the_coils_force(force_run):
    result, backend, rec, _ = force_run
    assert result.outcome == "completed", result.reason
    assert rec.channels == ["acceleration", "velocity", "displacement", "force"]
    meta = rec.channel_meta["force"]
    assert meta.role == "armature_force" and meta.unit == "N"
    seg = next(s for s in rec.segments if s.segment.label == "record")
    lo = seg.drive_index + rec.run.ai_latency_samples
    span = rec.span(lo, lo + seg.samples)
    force = rec.data[rec.channels.index("force"), span]
    first = int(rec.index[span.start])
    f = 26.0
    latency = rec.run.ai_latency_samples
    # on the drive's clock: input sample i is what happened at drive sample i - latency
    pf = fit_harmonics(force, rec.sample_rate_hz, f, n_harmonics=1, first_index=first - latency)
    # the drive that produced those samples: the same indices less the latency
    d0 = int(np.searchsorted(rec.drive_index, seg.drive_index))
    drive = rec.drive[d0:d0 + seg.samples]
    pd = fit_harmonics(drive, rec.sample_rate_hz, f, n_harmonics=1, first_index=seg.drive_index)
    # the amplifier: a first-order low-pass (1000 Hz) of the drive held over each sample
    # interval, sampled at the interval's start: H(z) = (1 - a) z^-1 / (1 - a z^-1),
    # a = exp(-2 pi 1000 Hz / rate)
    a = math.exp(-2 * math.pi * 1000.0 / rec.sample_rate_hz)
    z = np.exp(2j * math.pi * f / rec.sample_rate_hz)
    amplifier = (1 - a) / z / (1 - a / z)
    closed_form = 50.0 * pd.phasors[0] * amplifier
    assert abs(pf.phasors[0]) == pytest.approx(abs(closed_form), rel=0.01)
    # its lag (2.8 degrees at 26 Hz) and nothing else: the channel is aligned with the others
    phase = math.degrees(np.angle(pf.phasors[0] / closed_form))
    assert abs(phase) < 0.3


@pytest.mark.slow
def test_the_fourth_channel_is_in_rig_analyze(force_run):
    result, backend, rec, _ = force_run
    [dwell] = analyze(rec)
    [item] = dwell.results
    assert item["force_amplitude_N"] > 1.0
    assert -90 < item["force_phase_deg"] < 90


def test_the_fourth_channel_is_plotted_in_signals(force_run):
    """``/signals`` has a field for it, by the log's own schema, with its values in N."""
    result, backend, rec, _ = force_run
    cls, values = None, []
    with open(rec.path, "rb") as fh:
        for schema, _channel, message in make_reader(fh).iter_messages(topics=["/signals"]):
            if cls is None:
                files = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
                pool = descriptor_pool.DescriptorPool()
                for f in files.file:
                    pool.Add(f)
                cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
            m = cls.FromString(message.data)
            values.append((m.t_s, m.force_N, m.drive_v))
    v = np.array(values)
    steady = (v[:, 0] > 3.0) & (v[:, 0] < 4.5)
    # 26 Hz through the 100 Hz low-pass: the plotted force's rms is the coil's, 50 N/V
    assert np.std(v[steady, 1]) / np.std(v[steady, 2]) == pytest.approx(50.0, rel=0.03)


def test_the_fourth_channel_is_limited(tmp_path):
    text = FORCE_RIG.read_text().replace("limit: 150 N", "limit: 5 N")
    result, backend, rec, _ = run(tmp_path, force_protocol(tmp_path, rig_text=text))
    assert result.outcome == "aborted"
    assert "force" in result.reason and "beyond its limit of 5 N" in result.reason
    assert backend.output_voltage == 0.0 and np.all(rec.drive[-256:] == 0.0)
    assert any(e["kind"] == "ramp_down" for e in rec.events)


@pytest.mark.slow
def test_a_random_step_gives_the_fourth_channels_psd(tmp_path):
    steps = """\
        - random:
            profile:
              - {frequency: 20 Hz, psd: 0.0005 g^2/Hz}
              - {frequency: 100 Hz, psd: 0.0005 g^2/Hz}
            duration: 6 s
            start: {level: -3 dB, step: 3 dB, time: 2 s}
        """
    result, backend, rec, _ = run(tmp_path, force_protocol(tmp_path, steps=steps))
    assert result.outcome == "completed", result.reason
    [r] = [x for x in analyze(rec) if x.kind == "random"]
    assert set(r.extra["psd"]["channels"]) == {"base acceleration", "beam velocity",
                                                "beam displacement", "force"}
    assert r.extra["psd"]["channels"]["force"]["unit"] == "N^2/Hz"
    [png] = plot(rec, analyze(rec), tmp_path / "plots")
    assert png.exists()


# ---- the file's forms and errors -------------------------------------------------------------

LEGACY = """\
channels:
  acceleration:
    physical: cDAQ1Mod1/ai0
    model: PCB 352C33
    sensitivity: 100 mV/g
    excitation_current: 2 mA
    ac_coupling: 0.5 Hz
    noise: 0.00015 g
  velocity:
    physical: cDAQ1Mod1/ai1
  displacement:
    physical: cDAQ1Mod1/ai2
"""


def _legacy_rig(tmp_path, channels=LEGACY):
    text = PAPER_RIG.read_text()
    start = text.index("channels:")
    end = text.index("vibrometer:")
    path = tmp_path / "legacy.yaml"
    path.write_text(text[:start] + channels + "\n" + text[end:])
    return path


def test_a_rig_file_of_the_mapping_form_before_reads_as_the_same_channels(tmp_path):
    new, _ = load_rig(PAPER_RIG)
    old, _ = load_rig(_legacy_rig(tmp_path))
    assert old.channels == new.channels
    motor = new.motor(spring_stiffness=42.1e3, preload_ratio=0.95)
    assert old.backend_request(motor).channels == new.backend_request(motor).channels


def test_an_error_in_the_mapping_form_names_its_key(tmp_path):
    path = _legacy_rig(tmp_path, LEGACY.replace("sensitivity: 100 mV/g", "sensitivity: 1 V"))
    with pytest.raises(FileError) as info:
        load_rig(path)
    [(line, key, message)] = info.value.problems
    assert key == "channels.acceleration.sensitivity"
    assert "sensitivity: 1 V" in path.read_text().splitlines()[line - 1]


def test_the_simulated_rig_refuses_a_role_it_cannot_compute(tmp_path):
    from rig.errors import UsageError
    from rig.files.protocol import load_protocol
    from rig.planning.plan import plan
    from rig.session.assemble import open_backend

    text = FORCE_RIG.read_text().replace("role: armature_force", "role: fixture_strain")
    path = tmp_path / "p.yaml"
    path.write_text(force_protocol(tmp_path, rig_text=text))
    with pytest.raises(UsageError, match="cannot simulate channel 'force' \\(fixture_strain\\)"):
        open_backend("sim", plan(load_protocol(path), predict=False))
