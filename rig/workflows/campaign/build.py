"""A campaign file's tasks (:mod:`rig.workflows.campaign.tasks`), each validated before anything
runs:
a protocol of the list or of the grid that does not load stops the campaign with its
``file:line: key`` error, before any task is submitted."""

from __future__ import annotations

import glob
import itertools
from pathlib import Path

import numpy as np
import yaml

from rig.files.yamlfile import Document, FileError
from rig.workflows.campaign.spec import CampaignFile
from rig.workflows.campaign.tasks import Task, as_json


def _level_text(level: tuple[float, str]) -> str:
    value, kind = level
    return f"{value * 1e3:.6g} mN" if kind == "force" else f"{value:.6g} m/s^2"


def run_task(path: Path, text: str, backend: str, label: str, log: str = "full",
             rows: str = "analysed") -> Task:
    """The task that runs one protocol (``text``, read as from ``path``), validated first;
    ``log``: ``full`` or ``summary`` (no samples); ``rows``: ``analysed`` (the rows of its
    log's analysis) or ``outcome`` (one row: the log and how the run ended, for a caller that
    analyses the log itself, :func:`rig.workflows.campaign.tasks.analysed_rows`)."""
    from rig.files.protocol import load_protocol
    from rig.files.yamlfile import read_text_file

    proto = load_protocol(path, text=text)  # its errors name the file, line and key
    rig = Path(proto.rig_doc.path)
    inputs = {"protocol_text": text, "protocol_name": path.name,
              "rig_text": read_text_file(rig), "backend": backend}
    if log != "full":  # (a full log's task keeps the key it always had)
        inputs["log"] = log
    if rows != "analysed":
        inputs["rows"] = rows
    return Task("run", label, as_json(inputs))


def _grid_protocols(c: CampaignFile, here: Path) -> list[tuple[Path, str, str]]:
    from rig.files.yamlfile import load

    g = c.grid
    template = (here / g.template).resolve()
    base = load(template).data
    out = []
    for spring, preload, freq, level in itertools.product(
            g.springs or [None], g.preloads or [None], g.frequencies or [None],
            g.levels or [None]):
        data = yaml.safe_load(yaml.safe_dump(base))  # a deep copy of plain data
        spec = data.setdefault("specimen", {})
        if spring is not None:
            spec.pop("kappa", None)
            spec["spring_stiffness"] = f"{spring / 1e3:.6g} kN/m"
        if preload is not None:
            spec.pop("compression", None)
            spec["preload_ratio"] = preload
        for step in data.get("steps", []):
            body = next(iter(step.values())) if isinstance(step, dict) and step else None
            if not isinstance(body, dict):
                continue
            if freq is not None and "frequency" in body:
                body["frequency"] = f"{freq:g} Hz"
            if level is not None and isinstance(body.get("excitation"), str):
                body["excitation"] = _level_text(level)
        parts = [f"k={spring / 1e3:g}kN/m" if spring else "", f"p={preload:g}"
                 if preload is not None else "", f"{freq:g}Hz" if freq else "",
                 _level_text(level).replace(" ", "") if level else ""]
        data["name"] = f"{data.get('name', 'run')}-{'-'.join(p for p in parts if p)}"[:120]
        # the rig file stays the template's, found from the template's folder
        rig = data.get("rig")
        if isinstance(rig, str) and not Path(rig).is_absolute():
            data["rig"] = str((template.parent / rig).resolve())
        out.append((template, yaml.safe_dump(data, sort_keys=False), " ".join(p for p in parts
                                                                              if p)))
    return out


def _range(doc: Document, key: str, text: str, dim: str) -> np.ndarray:
    from rig.files.units import QuantityError, parse_range
    from rig.workflows.campaign.spec import MAX_BASIN_STATES

    try:
        a, b, n = parse_range(text.replace(" ", ""), dim, max_count=MAX_BASIN_STATES)
    except QuantityError as exc:
        raise FileError(doc.path, [(doc.line_of(("basins", key)), f"basins.{key}",
                                    str(exc))]) from None
    return np.linspace(a.value, b.value, n)


def tasks_of(c: CampaignFile, doc: Document) -> list[Task]:
    from rig.files.config import builtin_rig_path
    from rig.files.yamlfile import read_text_file
    from rig.workflows.campaign.spec import MAX_BASIN_STATES, MAX_PROTOCOL_FILES, MAX_TASKS

    here = Path(doc.path).parent
    if c.kind == "runs":
        if c.protocols:
            paths = []
            for k, pattern in enumerate(c.protocols):
                where = (doc.line_of(("protocols", k)), f"protocols[{k}]")
                found = sorted(itertools.islice(glob.iglob(str(here / pattern)),
                                                MAX_PROTOCOL_FILES + 1 - len(paths)))
                if not found:
                    raise FileError(doc.path, [(*where, f"{pattern!r} matches no file")])
                paths += [Path(p) for p in found]
                if len(paths) > MAX_PROTOCOL_FILES:
                    raise FileError(doc.path, [(*where, f"more than {MAX_PROTOCOL_FILES} "
                                                "protocol files: refused")])
            # each read as every file is (a regular file, at most 1 MiB): a FIFO or a device
            # that a glob matches is refused, not read
            return [run_task(p, read_text_file(p), c.backend, p.stem, c.log) for p in paths]
        return [run_task(path, text, c.backend, f"{path.stem} {label}", c.log)
                for path, text, label in _grid_protocols(c, here)]
    rig_path = (here / c.rig) if c.rig else builtin_rig_path()
    rig_text = read_text_file(rig_path)
    if c.kind == "predictions":
        g = c.grid
        return [Task("predict", f"k={k / 1e3:g}kN/m p={p:g} {f:g}Hz", as_json(
            {"rig_text": rig_text, "spring": k, "preload": p, "frequency": f,
             "levels": [list(x) for x in g.levels]}))
            for k, p, f in itertools.product(g.springs, g.preloads, g.frequencies)]
    b = c.basins
    xs = _range(doc, "displacement", b.displacement, "length")
    vs = _range(doc, "velocity", b.velocity, "velocity")
    if xs.size * vs.size > MAX_BASIN_STATES:
        raise FileError(doc.path, [(doc.line_of(("basins",)), "basins", f"{xs.size} x "
                                    f"{vs.size} states is more than {MAX_BASIN_STATES}: "
                                    "refused")])
    if -(-xs.size * vs.size // b.rows_per_task) > MAX_TASKS:
        raise FileError(doc.path, [(doc.line_of(("basins", "rows_per_task")),
                                    "basins.rows_per_task", f"{xs.size * vs.size} states "
                                    f"{b.rows_per_task} a task is more than {MAX_TASKS} "
                                    "tasks: refused")])
    value, kind = b.excitation
    if kind != "force":
        from rig.files.config import RigConfig
        from rig.files.schema import validate
        from rig.files.yamlfile import load

        rig = validate(RigConfig, load(rig_path))
        value = rig.motor(spring_stiffness=b.spring, preload_ratio=b.preload).modal_force(value)
    states = [(float(x), float(v)) for x in xs for v in vs]
    n = b.rows_per_task
    return [Task("basin", f"basin states {i}-{min(i + n, len(states)) - 1}", as_json(
        {"rig_text": rig_text, "spring": b.spring, "preload": b.preload,
         "frequency": b.frequency, "force": value, "states": states[i:i + n],
         "periods": b.periods})) for i in range(0, len(states), n)]
