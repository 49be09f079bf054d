"""Property-based fuzzing of the protocol loader, the rig-file loader and the log reader:
whatever the input, only the project's own errors come out (FileError with file and line
where they apply, LogError), never a library's traceback.

The number of examples is RIG_FUZZ_EXAMPLES (small by default, for CI); run by hand with
``RIG_FUZZ_EXAMPLES=10000 pytest tests/reliability/test_fuzz.py``.
"""

import os
import random
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from analysis.recording import LogError, read
from rig.files.config import load_rig
from rig.files.protocol import load_protocol
from rig.files.yamlfile import FileError
from tests.rig.helpers import make_run, protocol_text

EXAMPLES = int(os.environ.get("RIG_FUZZ_EXAMPLES", "60"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=EXAMPLES <= 100,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])
ROOT = Path(__file__).resolve().parents[2]
PROTOCOL = (ROOT / "protocols" / "sweep-16hz-k42.1kN-p0.95.yaml").read_text().replace(
    "rig: rigs/", f"rig: {ROOT}/protocols/rigs/")
RIG = (ROOT / "protocols" / "rigs" / "harne-wang-2015.yaml").read_text()

# values people might type, and some they should not
VALUES = st.one_of(
    st.sampled_from(["16 Hz", "16", "-3 mN", "0.5 g", "1e308 Hz", "nan Hz", "inf mN", "",
                     "{a: 1}", "[1, 2]", "!!python/object:os.system", "*anchor", "~", "yes",
                     "2001-01-01", "0x10", "3 kg/m", "1 dB", "12 dB/s", "100 mV/g"]),
    st.text(max_size=12), st.integers(), st.floats(allow_nan=True), st.booleans(),
)


def mutate(text: str, rnd: random.Random, n: int) -> str:
    lines = text.splitlines()
    for _ in range(n):
        op = rnd.randrange(6)
        i = rnd.randrange(len(lines)) if lines else 0
        if op == 0 and lines:
            del lines[i]
        elif op == 1 and lines:
            lines.insert(i, lines[rnd.randrange(len(lines))])
        elif op == 2 and lines and ":" in lines[i]:
            key, _, _ = lines[i].partition(":")
            lines[i] = f"{key}: {rnd.choice(['16', '1 s', 'x', '[', '{', '-1 mN', '0', ''])}"
        elif op == 3 and lines:
            s = lines[i]
            j = rnd.randrange(len(s) + 1)
            lines[i] = s[:j] + rnd.choice(["\t", " ", "'", '"', "&a", "*a", "%", "@", "\\x00",
                                           "ü", "{", "}", ":", "- "]) + s[j:]
        elif op == 4 and lines:
            lines[i] = "  " * rnd.randrange(4) + lines[i].lstrip()
        else:
            lines.append(f"{rnd.choice(['extra', 'steps', 'spec', 'limits'])}: "
                         f"{rnd.choice(['1', 'null', '[]', '{}', 'x'])}")
    return "\n".join(lines) + "\n"


@FUZZ
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 6))
def test_protocol_loader_mutations(tmp_path, seed, n):
    path = tmp_path / "p.yaml"
    path.write_text(mutate(PROTOCOL, random.Random(seed), n), encoding="utf-8")
    try:
        load_protocol(path)
    except FileError as exc:
        assert str(path) in str(exc)


@FUZZ
@given(tree=st.recursive(VALUES, lambda c: st.one_of(
    st.lists(c, max_size=4), st.dictionaries(st.sampled_from(
        ["spec", "name", "rig", "specimen", "limits", "steps", "control", "dwell",
         "frequency", "excitation", "from", "to", "kappa", "preload_ratio", "x"]), c,
        max_size=5)), max_leaves=20))
def test_protocol_loader_random_trees(tmp_path, tree):
    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump(tree, allow_unicode=True), encoding="utf-8")
    try:
        load_protocol(path)
    except FileError as exc:
        assert str(path) in str(exc)


@FUZZ
@given(data=st.binary(max_size=400))
def test_protocol_loader_random_bytes(tmp_path, data):
    path = tmp_path / "p.yaml"
    path.write_bytes(data)
    with pytest.raises(FileError, match=str(path)):
        load_protocol(path)


@FUZZ
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 6))
def test_rig_loader_mutations(tmp_path, seed, n):
    path = tmp_path / "rig.yaml"
    path.write_text(mutate(RIG, random.Random(seed), n), encoding="utf-8")
    try:
        load_rig(path)
    except FileError as exc:
        assert str(path) in str(exc)


@pytest.fixture(scope="module")
def good_log(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("log")
    runner, _, log = make_run(tmp, protocol_text(
        "    - dwell: {frequency: 26 Hz, excitation: 10 mN, settle: 0.5 s, record: 1.5 s}\n"))
    runner.run()
    return log.read_bytes()


@FUZZ
@given(cut=st.floats(0, 1), flips=st.lists(st.tuples(st.floats(0, 1), st.integers(0, 255)),
                                            max_size=6))
def test_log_reader_truncated_and_corrupted(tmp_path, good_log, cut, flips):
    data = bytearray(good_log[: max(0, int(len(good_log) * cut))])
    for where, value in flips:
        if data:
            data[min(len(data) - 1, int(where * len(data)))] = value
    path = tmp_path / "x.mcap"
    path.write_bytes(bytes(data))
    try:
        rec = read(path)
    except LogError as exc:
        assert str(path) in str(exc)
        return
    # whatever came back is consistent; an incomplete log says why (a log cut while it was
    # being finished keeps its end record's outcome but is not complete without its index)
    assert rec.data.shape[1] == rec.index.size
    if not rec.complete:
        assert rec.problems
    if rec.end_meta is None:
        assert rec.outcome == "crashed"


@FUZZ
@given(data=st.binary(max_size=2000))
def test_log_reader_random_bytes(tmp_path, data):
    path = tmp_path / "x.mcap"
    path.write_bytes(b"\x89MCAP0\r\n" + data if data[:1] == b"\x00" else data)
    with pytest.raises(LogError, match=str(path)):
        read(path)


# structure-aware: valid protocols with anchors, aliases, merge keys and unit expressions drawn
# from a grammar that includes what a hostile user writes
NUMBERS = st.one_of(st.sampled_from(["0", "1", "16", "0.003", "1e-300", "1e400", "10**400",
                                     "9**9**9", "-2", ".5", "5" * 60, "nan", "inf"]),
                    st.floats(allow_nan=False, allow_infinity=False, width=32).map(repr))
UNITS = st.sampled_from(["Hz", "mN", "g", "G", "mg", "m/s^2", "m/s**2", "m/s**999", "kN/m",
                         "s", "ms", "mm", "V", "dB", "dB/s", "", "**9", "kg", "Hz**-1",
                         "(m/s)", "m/(s*s)", "1/s", "µm"])
QUANTITY = st.builds(lambda n, u: f"{n} {u}".strip(), NUMBERS, UNITS)


@st.composite
def aliased_protocols(draw):
    q = lambda: draw(QUANTITY)  # noqa: E731
    anchor = f"&base {{frequency: {q()}, excitation: {q()}}}"
    steps = []
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["dwell", "level_sweep", "ring_down", "stepped_sine",
                                     "alias", "merge", "prompt"]))
        if kind == "alias":
            steps.append("- dwell: *base")
        elif kind == "merge":
            steps.append("- dwell: {<<: *base, record: " + q() + "}")
        elif kind == "prompt":
            steps.append(f"- prompt: {draw(st.sampled_from(['go', 'No', '*base', '[]']))}")
        elif kind == "level_sweep":
            steps.append(f"- level_sweep: {{frequency: {q()}, excitation: {{from: {q()}, to: "
                         f"{q()}}}, modulation_frequency: {q()}, cycles: "
                         f"{draw(st.sampled_from(['1', '2', 'true', '1.0', '-1', '9' * 5000]))}}}")
        elif kind == "stepped_sine":
            steps.append(f"- stepped_sine: {{frequencies: [{q()}, {q()}], excitation: {q()}}}")
        else:
            steps.append(f"- {kind}: {{frequency: {q()}, excitation: {q()}, settle: {q()}}}")
    control = draw(st.sampled_from(["", "control: {min_target: " + q() + "}",
                                    "control: {hold: " + q() + ", abort_band: " + q() + "}"]))
    return (f"spec: 1\nname: fuzz\nrig: {ROOT}/protocols/rigs/harne-wang-2015.yaml\n"
            f"base: {anchor}\nspecimen: {{spring_stiffness: 42.1 kN/m, preload_ratio: 0.95}}\n"
            "limits: {base_acceleration: 2 g, drive: 2 V, response_velocity: 2500 mm/s}\n"
            f"{control}\nsteps:\n" + "\n".join("  " + s for s in steps) + "\n")


@FUZZ
@given(text=aliased_protocols())
def test_protocol_loader_aliases_merges_and_units(tmp_path, text):
    from rig.planning.plan import plan

    path = tmp_path / "p.yaml"
    path.write_text(text, encoding="utf-8")
    try:
        proto = load_protocol(path)
    except FileError as exc:
        assert str(path) in str(exc)
        return
    pl = plan(proto, predict=False)
    assert all(s.duration_s < 31 * 86400 for s in pl.steps)
