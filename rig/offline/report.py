"""The test report of one run: a self-contained HTML page (``rig report LOG``, ``rig run
--report``), printable to PDF from the browser.

Sections: the verdict; the protocol (its steps as planned); the specimen; the equipment (the
rig file and its revision, the backend, the rate, each channel with its calibration dates);
the audit trail (operator, sample, host, software, wall-clock start and end, each confirmation
and who gave it); then each step: PASS, FAIL (and why) or NOT RUN, its alarms and aborts, its
results as a table, and its figures (the step's and its control plot), embedded as PNG data.

A step PASSES when it ran to its end and its record is valid (rig.planning.steps.validity);
it FAILS when the run ended in it (an abort, a signal, an error) or its record is not valid.
Alarms are listed but do not fail a step. The run PASSES when it completed and every step
passed.
"""

from __future__ import annotations

import base64
import html
import tempfile
from datetime import UTC, datetime
from pathlib import Path

from analysis.log_meta import utc

STYLE = """body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;
color:#222}h1{font-size:1.45em}h2{font-size:1.2em;margin-top:1.8em;border-bottom:1px solid #ccc}
h3{font-size:1.05em;margin-top:1.4em}table{border-collapse:collapse;font-size:0.85em;
margin:0.6em 0}td,th{border:1px solid #ccc;padding:3px 6px;text-align:left;vertical-align:top}
th{background:#eee}img{max-width:100%;margin:0.4em 0;border:1px solid #ddd}
.pass{color:#1b5e20;font-weight:bold}.fail{color:#b71c1c;font-weight:bold}
.notrun{color:#666;font-weight:bold}.alarm{color:#7a3e00}
@media print{body{max-width:none;margin:0}h2,h3{break-after:avoid}img{break-inside:avoid}
.step{break-inside:avoid-page}}"""
PASS, FAIL, NOT_RUN = "PASS", "FAIL", "NOT RUN"


def verdicts(rec, results) -> list[tuple[str, str]]:
    """(PASS | FAIL | NOT RUN, why) for each step of the plan, in order."""
    ended = {e.get("step") for e in rec.events if e.get("kind") == "step_end"}
    started = {e.get("step") for e in rec.events if e.get("kind") == "step_start"}
    end = rec.end_meta.reason if rec.end_meta is not None else "the log has no end (crashed)"
    out = []
    for r in results:
        validity = r.extra.get("validity")
        if r.index not in started:
            out.append((NOT_RUN, "the run ended before it"))
        elif r.index not in ended:
            out.append((FAIL, f"the run ended in it: {rec.outcome}: {end}"))
        elif validity and not validity["valid"]:
            out.append((FAIL, f"record not valid: {validity['reason']}"))
        else:
            out.append((PASS, "ran to its end, its record valid" if validity else
                        "ran to its end"))
    return out


def report_log(log: str | Path, out: str | Path | None = None) -> Path:
    """Read and analyse the log ``log`` and write its report to ``out`` (default: the log's
    path with ``.html``); returns the page written."""
    from analysis.recording import ON_DEMAND, read
    from rig.offline.analyze import analyze

    rec = read(log, samples=ON_DEMAND)
    return write(rec, analyze(rec), Path(out) if out else Path(log).with_suffix(".html"))


def write(rec, results, path: Path) -> Path:
    """Write the report of ``rec`` (its ``rig analyze`` results) to ``path``."""
    from rig.offline.analyze import plot

    e = html.escape
    steps = verdicts(rec, results)
    ok = rec.outcome == "completed" and all(v == PASS for v, _ in steps if v != NOT_RUN)
    with tempfile.TemporaryDirectory() as tmp:
        figures = {}
        for p in plot(rec, results, tmp):
            figures.setdefault(_step_of(p.name), []).append(
                "data:image/png;base64," + base64.b64encode(p.read_bytes()).decode())
    parts = ["<!DOCTYPE html>", "<html lang='en'><head><meta charset='utf-8'>",
             f"<title>Test report: {e(rec.run.protocol)}</title>",
             f"<style>{STYLE}</style></head><body>",
             f"<h1>Test report: {e(rec.run.protocol)}</h1>",
             f"<p id='verdict' class='{'pass' if ok else 'fail'}'>"
             f"{PASS if ok else FAIL}: {e(rec.outcome)}"
             + (f": {e(rec.end_meta.reason)}" if rec.end_meta else "") + "</p>",
             f"<p>Log {e(str(rec.path))}; report written "
             f"{datetime.now(UTC).strftime('%Y-%m-%d %H:%M UTC')}.</p>"]
    parts += _section("protocol", "Protocol", _plan_rows(rec, steps))
    parts += _section("specimen", "Specimen", _specimen_rows(rec))
    parts += _section("equipment", "Equipment", _equipment_rows(rec))
    parts += _section("audit", "Audit trail", _audit_rows(rec))
    parts.append("<h2 id='steps'>Steps</h2>")
    for r, (verdict, why) in zip(results, steps, strict=True):
        cls = {PASS: "pass", FAIL: "fail", NOT_RUN: "notrun"}[verdict]
        parts.append(f"<div class='step' id='step{r.index + 1}'>")
        parts.append(f"<h3>Step {r.index + 1}: {e(r.kind)}: {e(r.summary)}</h3>")
        parts.append(f"<p class='{cls} verdict'>{verdict}: {e(why)}</p>")
        for t, kind, msg in _events_of(rec, r.index):
            parts.append(f"<p class='alarm'>{e(kind)} at {t:.2f} s: {e(msg)}</p>")
        if r.note:
            parts.append(f"<p>{e(r.note)}</p>")
        parts += _table(r.results or r.windows[:: max(1, len(r.windows) // 20)])
        for src in figures.get(r.index + 1, []):
            parts.append(f"<img src='{src}' alt='step {r.index + 1} figure'>")
        parts.append("</div>")
    parts.append("</body></html>")
    path = Path(path)
    path.write_text("\n".join(parts), encoding="utf-8")
    return path


def _step_of(name: str) -> int:
    import re

    m = re.search(r"step(\d+)-", name)
    return int(m.group(1)) if m else 0


def _section(anchor: str, title: str, rows: list[tuple[str, str]]) -> list[str]:
    e = html.escape
    return [f"<h2 id='{anchor}'>{e(title)}</h2>", "<table>"] + [
        f"<tr><th>{e(k)}</th><td>{e(str(v))}</td></tr>" for k, v in rows] + ["</table>"]


def _table(rows: list[dict]) -> list[str]:
    e = html.escape
    from rig.planning.steps.resolution import shown

    full = rows
    rows = [{k: v for k, v in r.items() if not isinstance(v, dict | list)} for r in rows]
    if not rows:
        return []
    cols = list(dict.fromkeys(k for r in rows for k in r))
    out = ["<table><tr>" + "".join(f"<th>{e(c)}</th>" for c in cols) + "</tr>"]
    for r, item in zip(rows, full, strict=True):  # a value below resolution: "< floor"
        out.append("<tr>" + "".join(
            f"<td>{e('' if r.get(c) is None else shown(c, r[c], item))}</td>" for c in cols)
            + "</tr>")
    return out + ["</table>"]


def _plan_rows(rec, steps) -> list[tuple[str, str]]:
    rows = [("name", rec.run.protocol),
            ("file", next((n for n in rec.attachments if n.startswith("protocol/")), "-"))]
    for s, (verdict, _) in zip(rec.plan.steps if rec.plan else (), steps, strict=False):
        rows.append((f"step {s.index + 1}", f"{s.kind}: {s.summary} ({s.duration_s:.1f} s): "
                                            f"{verdict}"))
    return rows


def _specimen_rows(rec) -> list[tuple[str, str]]:
    sp = rec.specimen
    if sp is None:
        return [("specimen", "not recorded")]
    return [("spring k_d", f"{sp.spring_stiffness_n_per_m / 1e3:.4g} kN/m"),
            ("kappa", f"{sp.kappa:.4g}"), ("preload ratio", f"{sp.preload_ratio:.3g}"),
            ("compression", f"{sp.compression_m * 1e3:.4g} mm")]


def _equipment_rows(rec) -> list[tuple[str, str]]:
    rig = rec.metadata.get("rig", {})
    rows = [("rig", f"{rig.get('name', '?')}, file {rig.get('file', '?')}, revision "
                    f"{rig.get('revision', '?')}"),
            ("backend", rec.run.backend_spec or rec.run.backend),
            ("sample rate", f"{rec.sample_rate_hz:.6g} S/s")]
    for c in rec.rig_config.get("channels", []):
        rows.append((f"channel {c.get('name')}",
                     f"{c.get('role')}, {c.get('model') or c.get('kind', '')}; calibrated "
                     f"{c.get('calibrated') or 'unknown'}, due {c.get('due') or 'unknown'}"))
    return rows


def _audit_rows(rec) -> list[tuple[str, str]]:
    a = rec.metadata.get("audit", {})
    end = rec.end_meta.finished_unix_ns if rec.end_meta is not None else 0
    rows = [("operator", a.get("operator") or "(not given)"),
            ("sample", a.get("sample") or "(not given)"),
            ("host", f"{a.get('host', '?')} (user {a.get('user') or '?'})"),
            ("software", rec.run.software),
            ("started", utc(rec.run.start_unix_ns) or "unknown"),
            ("ended", utc(end) or "unknown")]
    for ev in rec.events:
        if ev.get("kind") == "prompt_confirmed":
            rows.append(("confirmed", f"{ev.get('wall_utc', '?')} by {ev.get('by', '?')}: "
                                      f"{ev.get('message', '')}"))
    return rows


def _events_of(rec, index: int) -> list[tuple[float, str, str]]:
    """The step's alarms, aborts and ramp-downs: the events between its start and the next."""
    out, current = [], None
    for ev in rec.events:
        if ev.get("kind") == "step_start":
            current = ev.get("step")
        elif current == index and ev.get("kind") in ("alarm", "ramp_down", "run_end",
                                                      "notch_start", "samples_lost"):
            out.append((float(ev.get("t", 0.0)), str(ev["kind"]), str(ev.get("message", ""))))
    return out
