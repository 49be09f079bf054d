"""A campaign's tasks: pure functions of their inputs, each giving rows of the result table.

A :class:`Task` holds everything it needs as plain data (a run's protocol and rig file as
text, a prediction's specimen and levels, a log's path), so it runs the same on any worker of
any cluster, and its **key** is the hash of that content (and the software's version): a
campaign started again skips every task whose key has a result. :func:`execute` never raises:
a task that fails is a row with its outcome and error, never a lost campaign.

Every row has the columns of :data:`COLUMNS` (``None`` where a column does not apply), so the
table is one schema whatever the tasks were; what else a result says is in ``details`` (JSON).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import io
import json
import math
import secrets
import tempfile
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rig.run.metadata import software_version

#: Rig time between the chunk closes of a run task's log, s. A task killed halfway runs again
#: from the start (into a new log: its partial one is kept, as a crashed log), so the short
#: chunks of ``rig run`` (0.25 s: what a crash can lose) buy a campaign nothing; chunks of 1 s
#: make a level sweep's run about 10% faster and its log 8% smaller.
TASK_CHUNK_SECONDS = 1.0

#: The result table's columns and their types (the names of pyarrow's type functions).
COLUMNS: dict[str, str] = {
    "task": "string", "task_kind": "string", "campaign": "string", "label": "string",
    "outcome": "string", "error": "string", "log": "string",
    "spring_kN_m": "float64", "preload_ratio": "float64", "frequency_hz": "float64",
    "step": "int64", "step_kind": "string", "window": "int64", "direction": "string",
    "valid": "bool_", "invalid": "string", "below_resolution": "string",
    "excitation_mN": "float64", "velocity_mm_s": "float64", "offset_mm": "float64",
    "periodic": "bool_", "stable": "bool_", "period": "int64", "symmetric": "bool_",
    "x0_mm": "float64", "v0_mm_s": "float64", "attractor": "string", "details": "string",
}


@dataclass(frozen=True)
class Task:
    kind: str  # run | predict | basin | reanalyze
    label: str
    inputs: dict = field(default_factory=dict)

    @functools.cached_property  # a task's every row carries it: 1333 for a level sweep
    def key(self) -> str:
        text = json.dumps({"kind": self.kind, "inputs": self.inputs,
                           "software": software_version()}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:20]


def row(task: Task, campaign: str, **values) -> dict:
    out = dict.fromkeys(COLUMNS)
    out.update(task=task.key, task_kind=task.kind, campaign=campaign, label=task.label)
    for k, v in values.items():
        if k not in COLUMNS:
            raise KeyError(f"no column {k!r}")
        if isinstance(v, float) and not math.isfinite(v):
            v = None
        out[k] = v
    return out


def execute(task: Task, campaign: str, folder: str) -> list[dict]:
    """The rows of one task; a failure is a row. ``folder``: where logs go (``logs/``)."""
    try:
        run = {"run": _run, "predict": _predict, "basin": _basin,
               "reanalyze": _reanalyze}[task.kind]
        rows = run(task, campaign, Path(folder))
        return rows or [row(task, campaign, outcome="completed")]
    except Exception as exc:  # noqa: BLE001 - a task that fails is a row, never a lost campaign
        return [row(task, campaign, outcome="failed", error=f"{type(exc).__name__}: {exc}",
                    details=json.dumps({"traceback": traceback.format_exc()[-2000:]}))]


# ---- protocol runs ---------------------------------------------------------------------------

def _run(task: Task, campaign: str, folder: Path) -> list[dict]:
    from rig.files.protocol import load_protocol
    from rig.planning.plan import plan
    from rig.run.prompts import AutoConfirm
    from rig.session.assemble import run_protocol

    i = task.inputs
    # each attempt's own log, created exclusively: a task never touches a file it did not
    # create (an attempt killed halfway leaves its crashed log; the next writes another)
    log = folder / "logs" / f"{task.key}-{secrets.token_hex(4)}.mcap"
    log.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        rig = Path(tmp) / "rig.yaml"
        rig.write_text(i["rig_text"])
        proto = load_protocol(Path(i["protocol_name"]), text=i["protocol_text"], rig_path=rig)
        pl = plan(proto)
        if not pl.ok:
            raise ValueError("the protocol would exceed its limits or cannot run on this rig: "
                             + "; ".join(v for s in pl.steps for v in s.violations))
        with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
            res, path = run_protocol(pl, backend_spec=i["backend"], out=str(log),
                                     prompter=AutoConfirm(),  # its lines are the run's: quiet
                                     chunk_seconds=TASK_CHUNK_SECONDS,
                                     summary_log=i.get("log") == "summary")
    motor = proto.motor()
    if i.get("rows") == "outcome":  # its log is analysed later, once (rig reproduce)
        rows = [row(task, campaign, log=str(path.relative_to(folder)), outcome="completed")]
    else:
        rows = log_rows(task, campaign, path, relative_to=folder)
    for r in rows:
        r.update(spring_kN_m=motor.spring_stiffness / 1e3, preload_ratio=motor.preload_ratio)
        if r["outcome"] == "completed" and res.outcome != "completed":
            r["outcome"], r["error"] = res.outcome, res.reason
    return rows


def log_rows(task: Task, campaign: str, path: Path, *, relative_to: Path | None = None
             ) -> list[dict]:
    """The rows of ``rig analyze`` on one log: a row per window of a level sweep, per result
    of the other steps."""
    return analysed_rows(task, campaign, path, relative_to=relative_to)[1]


def analysed_rows(task: Task, campaign: str, path: Path, *, relative_to: Path | None = None
                  ) -> tuple[list, list[dict]]:
    """The analysis of one log (its step results, without the step data they were made
    from: what a worker hands back) and its rows (:func:`log_rows`). ``rig reproduce`` runs
    its protocols with ``rows: outcome`` and calls this on the cluster once per log: its
    figures need the results, its store the rows, and the analysis is made once for both."""
    from analysis.recording import ON_DEMAND, read
    from rig.offline.analyze import analyze

    rec = read(path, samples=ON_DEMAND)
    shown = str(Path(path).relative_to(relative_to)) if relative_to else str(path)
    base = {"log": shown, "outcome": rec.outcome,
            "error": "; ".join(rec.problems) or None}
    if rec.specimen is not None:  # the specimen the log holds
        base.update(spring_kN_m=rec.specimen.spring_stiffness_n_per_m / 1e3,
                    preload_ratio=rec.specimen.preload_ratio)
    if rec.summary:  # no samples: the live response windows are the rows
        return [], _summary_rows(task, campaign, rec, base) or [row(task, campaign, **base)]
    results = analyze(rec)
    for r in results:
        r.data = None
    return results, _result_rows(task, campaign, base, results)


def _result_rows(task: Task, campaign: str, base: dict, results: list) -> list[dict]:
    rows = []
    for r in results:
        # steps count from 1, as in rig analyze's text and JSON
        step = {"step": r.index + 1, "step_kind": r.kind,
                "frequency_hz": r.frequency_hz or None}
        for k, w in enumerate(r.windows):
            rows.append(row(task, campaign, **base, **step, window=k,
                            direction=w["direction"], excitation_mN=w["excitation_mN"],
                            velocity_mm_s=w["velocity_amplitude_mm_s"],
                            offset_mm=w["offset_mm"], periodic=w["periodic"],
                            symmetric=w["symmetric"], valid=w.get("valid"),
                            invalid=w.get("invalid"), below_resolution=_below(w)))
        for k, item in enumerate(r.results):
            rows.append(row(task, campaign, **base, **{**step, "frequency_hz": item.get(
                "frequency_hz", r.frequency_hz)}, window=k, direction=item.get("direction"),
                excitation_mN=item.get("excitation_mN"),
                velocity_mm_s=item.get("velocity_amplitude_mm_s"),
                offset_mm=item.get("offset_mm"), periodic=item.get("periodic"),
                symmetric=item.get("symmetric"), valid=item.get("valid"),
                invalid=item.get("invalid"), below_resolution=_below(item),
                details=json.dumps(item, default=str)))
    return rows or [row(task, campaign, **base)]


def _summary_rows(task: Task, campaign: str, rec, base: dict) -> list[dict]:
    """A summary log's rows: one per live response window (the run's own analysis of each
    window as it went; ``rig.subscribers.live_response``), steps counted from 1."""
    kinds = {s.index: s.kind for s in rec.plan.steps} if rec.plan is not None else {}
    out = []
    windows: dict[int, int] = {}
    for w in rec.response:
        step = int(w.get("step", -1))
        k = windows[step] = windows.get(step, -1) + 1
        out.append(row(task, campaign, **base, step=step + 1, step_kind=kinds.get(step),
                       frequency_hz=w.get("frequency_hz"), window=k,
                       direction=w.get("direction"), excitation_mN=w.get("excitation_mN"),
                       velocity_mm_s=w.get("velocity_amplitude_mm_s"),
                       offset_mm=w.get("offset_mm"), details="live response window"))
    return out


def _below(item: dict) -> str | None:
    """The keys of a result below the instruments' resolution (rig.planning.steps.resolution),
    as one text column."""
    return ", ".join(sorted(item.get("below_resolution", {}))) or None


def _reanalyze(task: Task, campaign: str, folder: Path) -> list[dict]:
    path = Path(task.inputs["log"])
    try:
        return log_rows(task, campaign, path)
    except Exception as exc:  # noqa: BLE001 - a damaged log is a row with its error
        return [row(task, campaign, log=str(path), outcome="damaged",
                    error=f"{type(exc).__name__}: {exc}")]


# ---- theory ----------------------------------------------------------------------------------

def _motor(inputs: dict):
    from rig.files.config import RigConfig
    from rig.files.schema import validate
    from rig.files.yamlfile import load

    rig = validate(RigConfig, load("campaign-rig.yaml", inputs["rig_text"]))
    return rig.motor(spring_stiffness=inputs["spring"], preload_ratio=inputs["preload"])


def _predict(task: Task, campaign: str, folder: Path) -> list[dict]:
    from analysis.exact import excitation_diagram

    i = task.inputs
    motor = _motor(i)
    forces = [motor.modal_force(a) if kind == "acceleration" else a for a, kind in i["levels"]]
    d = excitation_diagram(motor, i["frequency"], max(forces) * 1.05)
    rows = []
    for k, force in enumerate(forces):
        for orbit in d.orbits_at(force):
            rows.append(row(task, campaign, outcome="completed", spring_kN_m=i["spring"] / 1e3,
                            preload_ratio=i["preload"], frequency_hz=i["frequency"],
                            window=k, excitation_mN=force * 1e3,
                            velocity_mm_s=orbit.velocity_amplitude * 1e3,
                            offset_mm=orbit.offset * 1e3, periodic=True,
                            stable=bool(orbit.stable), period=int(orbit.period),
                            symmetric=bool(orbit.symmetric)))
    return rows


def _basin(task: Task, campaign: str, folder: Path) -> list[dict]:
    from analysis.basins import classify_states

    i = task.inputs
    motor = _motor(i)
    out = classify_states(motor, i["frequency"], i["force"], i["states"], i["periods"])
    return [row(task, campaign, outcome="completed", spring_kN_m=i["spring"] / 1e3,
                preload_ratio=i["preload"], frequency_hz=i["frequency"],
                excitation_mN=i["force"] * 1e3, x0_mm=x0 * 1e3, v0_mm_s=v0 * 1e3,
                attractor=a.label, periodic=a.periodic, period=a.period,
                velocity_mm_s=a.velocity_mm_s, offset_mm=a.offset_mm, window=k)
            for k, ((x0, v0), a) in enumerate(zip(i["states"], out, strict=True))]


def as_json(value: Any) -> Any:
    """Task inputs as plain JSON (tuples to lists), so keys hash the same everywhere."""
    return json.loads(json.dumps(value))
