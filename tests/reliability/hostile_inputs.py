"""Protocol and rig files a hostile user writes, each with what its error must name.

Shared by the test (tests/reliability/test_hostile_inputs.py) and the benchmark that measures
time and memory per input (tests/bench/bench_hostile.py).
"""

from __future__ import annotations

import yaml

from tests.rig.helpers import RIG, protocol_text

_LAUGHS = "".join(
    f"{chr(98 + i)}: &{chr(98 + i)} [" + ", ".join([f"*{chr(97 + i)}"] * 9) + "]\n"
    for i in range(9))


def _proto(extra_head: str = "", steps: str = "- dwell: {frequency: 16 Hz, excitation: 5 mN}\n",
           control: str = "") -> str:
    return protocol_text("    " + steps.replace("\n", "\n    ").rstrip() + "\n",
                         control=control) + extra_head


#: name -> (protocol text or None, rig text or None, words the error names)
CASES = {
    "billion laughs": ("spec: 1\na: &a [x, x, x, x, x, x, x, x, x]\n" + _LAUGHS, None,
                       "more than 100000 values"),
    "alias that contains itself": ("spec: 1\na: &a [1, *a]\n", None, "contains it"),
    "merge key": ("spec: 1\nname: x\nb: &b {x: 1}\nc:\n  <<: *b\n", None, "merge keys"),
    "deep nesting": ("spec: 1\nd: " + "[" * 200 + "]" * 200 + "\n", None, "levels deep"),
    "5000-digit count": (_proto(steps="- level_sweep: {frequency: 16 Hz, excitation: {from: 0 "
                                "mN, to: 5 mN}, cycles: " + "5" * 5000 + "}\n"), None,
                         "too many digits"),
    "power tower": (_proto(steps="- dwell: {frequency: 16 Hz, excitation: 9**9**9 mN}\n"), None,
                    "not a unit"),
    "10**400": (_proto(steps="- dwell: {frequency: 16 Hz, excitation: 10**400 mN}\n"), None,
                "not a unit"),
    "1e400": (_proto(steps="- dwell: {frequency: 16 Hz, excitation: 1e400 mN}\n"), None,
              "not a finite number"),
    "tiny frequency": (_proto(steps="- dwell: {frequency: 1e-300 Hz, excitation: 5 mN}\n"), None,
                       "out of range"),
    "tiny modulation": (_proto(steps="- level_sweep: {frequency: 16 Hz, excitation: {from: 0 "
                               "mN, to: 5 mN}, modulation_frequency: 1e-320 Hz}\n"), None,
                        "out of range"),
    "week-long sweep": (_proto(steps="- level_sweep: {frequency: 16 Hz, excitation: {from: 0 "
                               "mN, to: 5 mN}, modulation_frequency: 0.0001 Hz, cycles: 1000}\n"),
                        None, "longer than 7 days"),
    "37,000 steps in 1 MiB": (_proto(steps="- prompt: x\n" * 37_000), None,
                              "more than 20000 values"),
    "spec true": ("spec: true\nname: x\n", None, "not supported"),
    "spec 1.0": ("spec: 1.0\nname: x\n", None, "not supported"),
    "cycles true": (_proto(steps="- level_sweep: {frequency: 16 Hz, excitation: {from: 0 mN, "
                           "to: 5 mN}, cycles: true}\n"), None, "valid integer"),
    "cycles 2.0": (_proto(steps="- level_sweep: {frequency: 16 Hz, excitation: {from: 0 mN, "
                          "to: 5 mN}, cycles: 2.0}\n"), None, "valid integer"),
    "bands switched off by min_target": (_proto(control="min_target: 100 g\n"), None,
                                         "min_target is out of range"),
    "loud loop check": (_proto(control="check_level: 1 g\n"), None,
                        "check_level is out of range"),
    "abort band 40 dB": (_proto(control="abort_band: 40 dB\n"), None, "out of range"),
    "hold 60 s": (_proto(control="hold: 60 s\n"), None, "out of range"),
    "rig is /dev/zero": (_proto().replace(f"rig: {RIG}", "rig: /dev/zero"), None,
                         "not a regular file"),
    "rig is a folder": (_proto().replace(f"rig: {RIG}", "rig: /tmp"), None, "a folder"),
    "rig: queue_blocks true": (None, ("daq", "queue_blocks", "true"), "valid integer"),
    "rig: abort latency 8 s": (None, ("daq", "block_size", "8192"), "at most 0.5 s"),
    "rig: seed 1.0e400": (None, ("simulator", "seed", "1.0e+400"), "valid integer"),
    "rig: pace inf": (None, ("simulator", "pace", ".inf"), "less than or equal to 100"),
    "rig: ramp_down 1e-300 s": (None, ("limits", "ramp_down", "1e-300 s"), "out of range"),
}


def write_case(folder, name: str) -> str:
    """Write the case's files into ``folder``; returns the protocol's path."""
    proto, rig, _ = CASES[name]
    path = folder / "protocol.yaml"
    if rig is not None:  # the shipped rig file with one value replaced by the raw text
        section, key, raw = rig
        data = yaml.safe_load(RIG.read_text())
        data.setdefault(section, {})[key] = "__VALUE__"
        rig_path = folder / "rig.yaml"
        rig_path.write_text(yaml.safe_dump(data).replace("__VALUE__", raw))
        proto = _proto().replace(f"rig: {RIG}", f"rig: {rig_path}")
    path.write_text(proto)
    return str(path)


def expected_words(name: str) -> str:
    return CASES[name][2]
