"""Reanalysis of a run log, step by step: sweep curves, dwell and stepped-sine steady states,
ring-down identification, with the theory of the logged specimen for comparison.

The log says where each segment's drive began (``segment`` events, drive sample index); the
inputs of that stretch are ``latency`` samples later. Everything here is computed from the raw
samples again, with the same ``analysis`` functions the live log uses.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from analysis.identify import ring_down
from analysis.recording import Recording
from analysis.steady import base_acceleration_amplitude, relative_motion, steady_response
from analysis.sweep import SweepCurve, sweep_curve
from rig.config import RigConfig
from rig.plan import Envelope
from rig.schema import validate
from rig.yamlfile import load
from sim.motor import MotorParams


@dataclass
class StepResult:
    index: int
    kind: str
    summary: str
    frequency_hz: float = 0.0
    windows: list[dict] = field(default_factory=list)
    results: list[dict] = field(default_factory=list)
    jumps: list[dict] = field(default_factory=list)
    aperiodic: list[dict] = field(default_factory=list)
    curve: SweepCurve | None = None
    series: dict | None = None
    note: str = ""

    def as_dict(self) -> dict:
        d = {"index": self.index, "kind": self.kind, "summary": self.summary,
             "frequency_hz": self.frequency_hz}
        if self.kind == "level_sweep":
            d["windows"] = self.windows
            d["jumps"] = self.jumps
            d["aperiodic"] = self.aperiodic
            d["amplitude"] = "fundamental-harmonic velocity amplitude, beam relative to supports"
        if self.results:
            d["results"] = self.results
        if self.note:
            d["note"] = self.note
        return d


def motor_of(rec: Recording) -> MotorParams:
    """The specimen of the run, rebuilt from the rig file attached to the log and the logged
    spring and compression."""
    names = [n for n in rec.attachments if n.startswith("rig/")]
    if not names:
        raise ValueError(f"{rec.path}: the log has no rig file attached")
    text = rec.attachments[names[0]].decode("utf-8")
    doc = load(f"{rec.path}#{names[0]}", text)
    rig = validate(RigConfig, doc)
    sp = rec.metadata["specimen"]
    return rig.motor(spring_stiffness=float(sp["spring_stiffness_n_per_m"]),
                     compression=float(sp["compression_m"]))


def segments(rec: Recording) -> list[dict]:
    return [e for e in rec.events if e.get("kind") == "segment"]


def analyze(rec: Recording) -> list[StepResult]:
    run = rec.metadata["run"]
    latency = int(run.get("ai_latency_samples", 0))
    frame = str(run.get("vibrometer_frame", "lab"))
    ac = float(run.get("ac_coupling_hz", 0.5))
    rest = float(run.get("rest_displacement_m", 0.0))
    participation = float(run["participation_kg"])
    plan = rec.metadata["plan"]["steps"]
    segs = segments(rec)
    out: list[StepResult] = []
    rate = rec.sample_rate_hz
    for step in plan:
        res = StepResult(step["index"], step["kind"], step["summary"], step["frequency_hz"])
        mine = [s for s in segs if s.get("step") == step["index"]]
        if not mine and step["kind"] != "prompt":
            res.note = "not reached: the run ended before this step"
        for s in mine:
            if not s.get("record") or s.get("segment_kind") == "check":
                continue
            lo = int(s["drive_index"]) + latency
            hi = lo + int(s["samples"])
            span = rec.span(lo, hi)
            if span.stop - span.start < 16:
                res.note = "the run ended before this segment was recorded"
                continue
            cut = span.stop - span.start < hi - lo
            acc = rec.channel("acceleration")[span]
            vel = rec.channel("velocity")[span]
            disp = rec.channel("displacement")[span]
            first = int(rec.index[span.start])
            f = float(s["frequency_hz"])
            env = Envelope(*s["envelope"])
            if step["kind"] == "level_sweep":
                t = (rec.index[span] - latency - int(s["drive_index"])) / rate
                curve = sweep_curve(acc, vel, disp, rate, f, participation, frame=frame,
                                    ac_coupling_hz=ac, first_index=first,
                                    displacement_reference=rest, target=env(t))
                res.curve = curve
                res.windows = curve.windows()
                res.aperiodic = [{"direction": s.direction,
                                  "excitation_from_mN": s.excitation_from * 1e3,
                                  "excitation_to_mN": s.excitation_to * 1e3,
                                  "windows": s.windows} for s in curve.aperiodic]
                res.jumps = [{"direction": j.direction, "time_s": j.time_s,
                              "excitation_mN": j.excitation * 1e3,
                              "velocity_before_mm_s": j.velocity_before * 1e3,
                              "velocity_after_mm_s": j.velocity_after * 1e3}
                             for j in curve.jumps]
                if cut:
                    res.note = "the sweep was cut short by the end of the run"
            elif s.get("segment_kind") == "free":
                if s.get("label") != "free decay":
                    continue
                v, _ = relative_motion(acc, vel, disp, rate, max(f, 1.0), frame="table")
                try:
                    rd = ring_down(v, rate)
                    motor = motor_of(rec)
                    res.results.append({
                        "eta": rd.eta(motor.omega0), "eta_log_decrement":
                        rd.eta(motor.omega0, fit=False), "zeta": rd.zeta_fit,
                        "frequency_hz": rd.frequency_hz, "peaks": rd.peaks,
                    })
                except ValueError as exc:
                    res.note = f"ring-down not identified: {exc}"
                res.series = {"t": (rec.index[span] / rate), "velocity": v}
            else:
                v, d = relative_motion(acc, vel, disp, rate, f, frame=frame, first_index=first,
                                       ac_coupling_hz=ac)
                sr = steady_response(v, d, rate, f, displacement_reference=rest,
                                     first_index=first)
                a1 = base_acceleration_amplitude(acc, rate, f, first_index=first,
                                                 ac_coupling_hz=ac)
                item = {"frequency_hz": f, "excitation_mN": participation * a1 * 1e3,
                        **{k: v for k, v in sr.as_report().items() if k != "frequency_hz"}}
                if not sr.periodic:
                    item["note"] = "not periodic at the drive frequency"
                res.results.append(item)
                res.series = {"t": rec.index[span] / rate, "velocity": v, "displacement": d}
        out.append(res)
    return out


def plot(rec: Recording, results: list[StepResult], folder: str | Path,
         *, theory: bool = True) -> list[Path]:
    """Write one figure per analysed step into ``folder``."""
    from analysis.plots import response_figure, save, time_series_figure
    from analysis.prediction import predict_curve

    folder = Path(folder)
    written = []
    motor = motor_of(rec) if theory else None
    for r in results:
        name = f"step{r.index + 1:02d}-{r.kind}"
        if r.curve is not None and len(r.curve):
            branches = None
            if motor is not None:
                fmax = float(np.max(r.curve.excitation)) * 1.05
                branches = predict_curve(motor, r.frequency_hz, fmax, points=300)
            title = f"{r.summary}: measured (up/down) and theory"
            written.append(save(response_figure(branches, r.curve, title=title),
                                folder / f"{name}.png"))
        elif r.series is not None and "displacement" in r.series:
            t = r.series["t"]
            keep = slice(max(0, t.size - int(0.5 * rec.sample_rate_hz)), t.size)
            written.append(save(time_series_figure(t[keep], r.series["displacement"][keep],
                                                   r.series["velocity"][keep], title=r.summary),
                                folder / f"{name}.png"))
    return written
