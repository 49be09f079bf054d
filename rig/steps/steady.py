"""The steady-state analysis shared by the step types that hold a frequency and a level."""

from __future__ import annotations

from pathlib import Path

from rig.steps.base import RecordedSegment, StepData, StepResult

#: The time-series plot of a steady step shows its last this many seconds.
PLOT_LAST_S = 0.5


def steady_item(data: StepData, seg: RecordedSegment) -> tuple[dict, dict]:
    """The steady response of one recorded segment, and its series for the plot."""
    from analysis.steady import base_acceleration_amplitude, relative_motion, steady_response

    f, rate, first = seg.frequency_hz, data.rate, seg.first_index
    v, d = relative_motion(seg.acceleration, seg.velocity, seg.displacement, rate, f,
                           frame=data.frame, first_index=first,
                           ac_coupling_hz=data.ac_coupling_hz)
    sr = steady_response(v, d, rate, f, displacement_reference=data.rest_displacement,
                         first_index=first)
    a1 = base_acceleration_amplitude(seg.acceleration, rate, f, first_index=first,
                                     ac_coupling_hz=data.ac_coupling_hz)
    item = {"frequency_hz": f, "excitation_mN": data.participation * a1 * 1e3,
            **{k: x for k, x in sr.as_report().items() if k != "frequency_hz"}}
    if not sr.periodic:
        item["note"] = "not periodic at the drive frequency"
    return item, {"t": seg.t, "velocity": v, "displacement": d}


def steady_results(data: StepData) -> StepResult:
    """A steady item per recorded control segment of the step."""
    res = StepResult(data.index, data.kind, data.summary, data.frequency_hz)
    for seg in data.segments:
        if seg.kind == "control":
            item, res.series = steady_item(data, seg)
            res.results.append(item)
    return res


def plot_last_steady(result: StepResult, folder: Path, rate: float) -> list[Path]:
    from analysis.plots import save, time_series_figure

    s = result.series
    if s is None or "displacement" not in s:
        return []
    t = s["t"]
    keep = slice(max(0, t.size - int(PLOT_LAST_S * rate)), t.size)
    fig = time_series_figure(t[keep], s["displacement"][keep], s["velocity"][keep],
                             title=result.summary)
    return [save(fig, folder / f"step{result.index + 1:02d}-{result.kind}.png")]
