"""Whether what a sine step recorded is valid data: taken with the drive below its limit, the
measured level within the alarm band of its target, and the control signal undistorted.

The controller's records (``/control``, one per block) say, for each block, the drive, the
error against the target, whether the drive sat at its limit and (from rig-log-4's second
revision on) the base acceleration's distortion. A block is **not valid** when

- the drive was at its limit (the loop could not reach the target: the record is of a lower
  level, often distorted, than the step asked);
- the measured level was beyond the alarm band around its target (out of tolerance);
- the control signal's harmonics and noise were beyond the rig file's distortion limit.

The bounds are the run's own, logged with it (the ``safety`` metadata record; for older logs
the protocol's bands and the rig file's drive limit). Every window and every result of a step
whose time overlaps a block that is not valid is marked ``valid: false`` with the reason, and
the step carries a ``validity`` summary: how long each cause lasted over what it recorded.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

DRIVE, TOLERANCE, DISTORTION = "drive at its limit", "out of tolerance", "distorted"
CAUSES = (DRIVE, TOLERANCE, DISTORTION)


@dataclass(frozen=True)
class Bounds:
    drive_v: float
    alarm_band_db: float
    distortion: float  # rms ratio; inf where the log does not say
    min_target_g: float
    abort_band_db: float = 3.0


def bounds_of(rec) -> Bounds | None:
    """The run's bounds, from its log; None when the log has neither record."""
    m = rec.metadata.get("safety")
    if m:
        return Bounds(float(m["drive_v"]), float(m["alarm_band_db"]), float(m["distortion"]),
                      float(m["min_target_g"]), float(m.get("abort_band_db", 3.0)))
    head, rig = rec.metadata.get("protocol", {}).get("head"), rec.rig_config
    if not head or not rig:
        return None
    head = head if isinstance(head, dict) else json.loads(head)
    ctl, lim = head.get("control", {}), head.get("limits") or rig.get("limits", {})
    return Bounds(float(lim["drive"]), float(ctl.get("alarm_band", 1.0)), math.inf, 0.0,
                  float(ctl.get("abort_band", 3.0)))


def causes(record: dict, b: Bounds) -> tuple[str, ...]:
    """Why one control record's block is not valid (empty: it is). A record whose level window
    is still filling (``ready: false``, after a sweep starts) is not judged out of tolerance:
    it has measured no whole window yet; nor is an open-loop block (the loop check, judged by
    its gain instead)."""
    out = []
    drive = record.get("drive_v", 0.0) or 0.0
    if record.get("saturated", drive >= b.drive_v * (1 - 1e-6)):
        out.append(DRIVE)
    target = record.get("target_g", 0.0) or 0.0
    err = record.get("error_db")
    # a window still filling measures nothing yet; an open-loop block is not controlled
    whole = record.get("ready", True) and not record.get("open_loop", False)
    band = record.get("alarm_band_db", b.alarm_band_db)  # a profile's piece may set its own
    if target >= b.min_target_g and target > 0 and err is not None and whole and \
            abs(err) > band:
        out.append(TOLERANCE)
    dist = record.get("distortion")
    if dist is not None and target >= b.min_target_g and dist > b.distortion:
        out.append(DISTORTION)
    return tuple(out)


def flagged(rec, b: Bounds, index: int, spans) -> tuple[dict[str, float], list] | None:
    """For step ``index`` of ``rec`` over its recorded ``spans`` (s from the run's start):
    (seconds of each cause within the spans, the blocks not valid as (t0, t1, causes)); None
    for a step without sine control records."""
    block_s = rec.run.block_size / rec.sample_rate_hz
    bad, sine = [], False  # one pass, one record at a time: a long run's records are many
    for c in rec.control.of_step(index):
        if (c.get("frequency_hz") or 0) > 0:
            sine = True
            if why := causes(c, b):
                bad.append((c["t"], c["t"] + block_s, why))
    if not sine:
        return None
    held = {cause: sum(_overlap(t0, t1, spans) for t0, t1, why in bad if cause in why)
            for cause in CAUSES}
    return held, bad


def annotate(res, rec, data) -> None:
    """Mark the step result ``res`` (of ``data``, from ``rec``): its windows, its results and
    its ``validity`` summary. Steps without sine control records are left as they are."""
    b = bounds_of(rec)
    spans = [s.t_span for s in data.segments if s.columns]
    found = None if b is None or not data.segments else flagged(rec, b, data.index, spans)
    if found is None:
        return
    held, bad = found
    recorded = sum(t1 - t0 for t0, t1 in spans)
    summary = {"valid": not any(v > 0 for v in held.values()), "recorded_s": recorded,
               **{_key(c): held[c] for c in CAUSES}}
    if not summary["valid"]:
        summary["reason"] = "; ".join(f"{c} for {held[c]:.2f} s" for c in CAUSES if held[c])
        summary["reason"] += f" of {recorded:.2f} s recorded"
    res.extra["validity"] = summary
    half = half_window(res.windows)
    for w in res.windows:
        _mark(w, w["time_s"] - half, w["time_s"] + half, bad)
    for item in res.results:
        if "t_start_s" in item:
            _mark(item, item["t_start_s"], item["t_end_s"], bad)


def text(summary: dict) -> str:
    """What a person reads first of a step whose record is not valid."""
    return f"RECORD NOT VALID: {summary['reason']}"


def validity_suffix(res) -> str:
    """What a figure's title adds for a step whose record is not valid (else nothing)."""
    summary = res.extra.get("validity")
    return "" if not summary or summary["valid"] else f"\n{text(summary)}"


def _key(cause: str) -> str:
    return {DRIVE: "drive_at_limit_s", TOLERANCE: "out_of_tolerance_s",
            DISTORTION: "distorted_s"}[cause]


def _overlap(t0: float, t1: float, spans) -> float:
    return sum(max(0.0, min(t1, b) - max(t0, a)) for a, b in spans)


def half_window(windows: list[dict]) -> float:
    """Half a window's length: windows overlap by half, so it is their spacing."""
    if len(windows) < 2:
        return 0.0
    gaps = sorted(b["time_s"] - a["time_s"] for a, b in zip(windows, windows[1:], strict=False)
                  if b["time_s"] > a["time_s"])
    return gaps[len(gaps) // 2] if gaps else 0.0


def _mark(row: dict, t0: float, t1: float, bad) -> None:
    why = sorted({c for a, b, cs in bad if a < t1 and b > t0 for c in cs},
                 key=CAUSES.index)
    row["valid"] = not why
    if why:
        row["invalid"] = ", ".join(why)
