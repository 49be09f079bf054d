"""A fresh log read by Foxglove's own MCAP libraries under Node, not by the Python library the
recorder writes with: ``@mcap/core`` (indexed and stream readers), ``@mcap/support``'s zstd,
``protobufjs`` from the schemas' descriptors and ``ajv`` for the JSON schemas
(``tests/node/read_log.mjs``). The Node packages are installed by the test's set-up from npm
into ``tests/node/node_modules`` (pinned in ``tests/node/package-lock.json``)."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from analysis.recording import read
from tests.rig.helpers import make_run, protocol_text

NODE_DIR = Path(__file__).resolve().parents[1] / "node"
TOPICS = {"/raw", "/drive", "/signals", "/control", "/response", "/events", "/log"}

SWEEP = """\
    - level_sweep: {frequency: 16 Hz, excitation: {from: 0 mN, to: 12 mN},
                    modulation_frequency: 0.05 Hz, cycles: 1}
    """


@pytest.fixture(scope="module")
def node_reader():
    if shutil.which("node") is None or shutil.which("npm") is None:
        pytest.skip("Node.js and npm are needed to read the log with @mcap/core")
    if not (NODE_DIR / "node_modules" / "@mcap" / "core").exists():
        done = subprocess.run(["npm", "ci", "--no-audit", "--no-fund"], cwd=NODE_DIR,
                              capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, done.stderr[-2000:]
    return NODE_DIR / "read_log.mjs"


@pytest.fixture(scope="module")
def fresh_log(tmp_path_factory):
    runner, _, log = make_run(tmp_path_factory.mktemp("fox"), protocol_text(SWEEP))
    runner.run()
    return log


def test_every_topic_decodes_against_its_schema_in_foxglove_libraries(node_reader, fresh_log):
    out = subprocess.run(["node", str(node_reader), str(fresh_log)], capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    summary = json.loads(out.stdout)
    assert summary["errors"] == []  # decoded, schema-conformant, log times monotonic
    topics = summary["topics"]
    assert set(topics) == TOPICS
    # the same messages the Python reader sees
    counts: dict[str, int] = {}
    with open(fresh_log, "rb") as fh:
        for _, channel, _ in make_reader(fh).iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    assert {t: v["count"] for t, v in topics.items()} == counts
    assert summary["fileOrderMessages"] == sum(counts.values())
    assert topics["/raw"]["schema"] == "rig.RawBlock"
    assert topics["/log"]["schema"] == "foxglove.Log"
    # the raw block decoded in JavaScript is the data, to the last bit
    rec = read(fresh_log)
    first = topics["/raw"]["first"]
    n = first["samples"]
    for row, ch in enumerate(first["channels"]):
        js = (np.array(ch["codes"], float) * ch["resolution"] if ch["codes"]
              else np.array(ch["values"]))
        np.testing.assert_array_equal(js, rec.data[row, :n])
    # the plot topic: the four signals in people's units, one message per 16th sample
    sig = topics["/signals"]
    assert set(sig["first"]) == {"t_s", "base_acceleration_g", "beam_velocity_mm_s",
                                 "beam_displacement_mm", "drive_v"}
    assert sig["count"] == pytest.approx(rec.index.size / 16, abs=2)


def test_the_plot_stream_follows_the_signals(fresh_log):
    """/signals is the 100 Hz low-passed data in people's units at every 16th sample: its
    base acceleration amplitude equals the raw channel's, in g (the low-pass passes 16 Hz)."""
    from analysis.log_messages import LogMessages

    proto = LogMessages()
    rec = read(fresh_log)
    t, acc, drive = [], [], []
    with open(fresh_log, "rb") as fh:
        for _, _, msg in make_reader(fh).iter_messages(topics=["/signals"]):
            m = proto.signals.FromString(msg.data)
            t.append(m.t_s)
            acc.append(m.base_acceleration_g)
            drive.append(m.drive_v)
    t, acc = np.array(t), np.array(acc)
    assert np.all(np.diff(t) > 0)
    late = t > t[-1] - 2.0
    raw = rec.channel("base_acceleration")[rec.index / rec.sample_rate_hz > t[-1] - 2.0]
    assert np.max(np.abs(acc[late])) == pytest.approx(np.max(np.abs(raw)) / 9.80665, rel=0.05)
    assert np.max(np.abs(drive)) > 0


def test_the_shipped_layout_is_the_sdk_built_one_and_plots_topics_that_exist(fresh_log):
    from analysis.log_messages import MESSAGES
    from analysis.logformat import JSON_SCHEMAS
    from rig.subscribers.foxglove_layout import layout_json

    shipped = Path(__file__).resolve().parents[2] / "rig" / "defaults" / "foxglove-layout.json"
    assert json.loads(shipped.read_text()) == json.loads(layout_json())
    fields = {"/signals": {f for f, _, _ in MESSAGES["Signals"]}}
    fields.update({topic: set(schema["properties"]) for topic, _, schema in JSON_SCHEMAS})
    paths = []

    def walk(node):
        if isinstance(node, dict):
            for k, v in node.items():
                if k == "value" and isinstance(v, str) and v.startswith("/"):
                    paths.append(v)
                walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)

    walk(json.loads(layout_json()))
    assert len(paths) >= 7
    for p in paths:
        topic, field = p.split(".", 1)
        assert field in fields[topic], p


def test_the_layouts_operator_column_calls_the_live_views_services_and_shows_its_topics():
    from rig.subscribers.foxglove_layout import layout_json
    from rig.subscribers.live_view import LATCHED, SERVICES

    panels = []

    def walk(node):
        if isinstance(node, dict):
            if node.get("type") == "panel":
                panels.append(node)
            for v in node.values():
                walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)

    walk(json.loads(layout_json()))
    called = {p["config"]["serviceName"] for p in panels if p["panelType"] == "ServiceCall"}
    assert called == set(SERVICES)  # every service has its button, and no button is dead
    abort = next(p for p in panels if p["panelType"] == "ServiceCall" and
                 p["config"]["serviceName"] == "abort")
    assert abort["config"]["buttonText"] == "ABORT" and abort["config"]["buttonColor"]
    shown = {p["config"]["topicPath"] for p in panels if p["panelType"] == "RawMessages"}
    assert shown == {"/status", "/prompt"} and shown <= set(LATCHED)
