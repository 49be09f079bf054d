"""What ``rig analyze`` makes of a ``swept_sine`` step: per sweep, the tracking-filter
response against frequency (:func:`analysis.swept.swept_response`), a table at
:data:`~rig.planning.steps.swept_sine.TABLE_PER_OCTAVE` points per octave, the linear mode fitted
to the
resonance, and the figure with the theory's exact frequency response behind."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from drivers.base import STANDARD_GRAVITY
from rig.planning.steps.base import StepData, StepResult

#: The tracking filter's bandwidth when ``rig analyze`` is not told one, Hz.
DEFAULT_BANDWIDTH_HZ = 1.0
PER_OCTAVE = 6


def sweep_responses(data: StepData, *, latency: float | None = None) -> list:
    """The :class:`analysis.swept.SweptResponse` of each recorded sweep of the step."""
    from analysis.swept import swept_response

    bw = float(data.options.get("bandwidth_hz", DEFAULT_BANDWIDTH_HZ))
    out = []
    for seg in data.segments:
        if seg.sweep is None or seg.drive is None:
            continue
        law = seg.sweep
        holds = getattr(seg, "holds", ())
        if holds:  # the operator held it: the law stood still for each hold
            from analysis.held_sweep import HeldSweep

            law = HeldSweep(law, tuple(((h - seg.drive_index) / data.rate, n / data.rate)
                                       for h, n in holds))
        out.append(swept_response(
            law, seg.drive_index, seg.first_index, seg.acceleration, seg.velocity,
            seg.displacement, seg.drive, data.rate,
            latency=data.latency if latency is None else latency, bandwidth_hz=bw,
            frame=data.frame, ac_coupling_hz=data.ac_coupling_hz))
    return out


def _rows(r) -> list[dict]:
    f = r.frequency_hz
    lo, hi = f.min(), f.max()
    grid = lo * 2.0 ** (np.arange(0, math.log2(hi / lo) * PER_OCTAVE + 1e-9) / PER_OCTAVE)
    rows = []
    for g in grid:
        k = int(np.argmin(np.abs(f - g)))
        a, v, d, u = r.acceleration[k], r.velocity[k], r.displacement[k], r.drive[k]
        tr = r.transmissibility[k]
        rows.append({
            "direction": r.direction, "frequency_hz": float(f[k]),
            "base_acceleration_g": float(abs(a) / STANDARD_GRAVITY),
            "drive_v": float(abs(u)),
            "gain_g_per_v": float(abs(a / u) / STANDARD_GRAVITY) if abs(u) > 0 else math.nan,
            "gain_phase_deg": float(np.degrees(np.angle(a / u))) if abs(u) > 0 else math.nan,
            "velocity_amplitude_mm_s": float(abs(v) * 1e3),
            "velocity_phase_deg": float(np.degrees(np.angle(v / a))),
            "displacement_amplitude_mm": float(abs(d) * 1e3),
            "displacement_phase_deg": float(np.degrees(np.angle(d / a))),
            "transmissibility_db": float(20 * np.log10(abs(tr))),
        })
    return rows


def analyze_sweeps(data: StepData) -> StepResult:
    from analysis.swept import fit_sdof

    res = StepResult(data.index, data.kind, data.summary, data.frequency_hz)
    responses = sweep_responses(data)
    fits = []
    for r in responses:
        res.results += _rows(r)
        fit = fit_sdof(r.frequency_hz, r.mobility)
        if fit is not None:
            fits.append((r.direction, fit))
    res.extra["modes"] = [{"direction": d, "natural_frequency_hz": m.natural_frequency_hz,
                           "eta": m.eta, "points": m.points, "rms_error": m.rms_error}
                          for d, m in fits]
    if len(fits) == 2:
        res.extra["mode_mean"] = {
            "natural_frequency_hz": float(np.mean([m.natural_frequency_hz for _, m in fits])),
            "eta": float(np.mean([m.eta for _, m in fits])),
            "note": "the mean of the up and down sweeps: their opposite lags cancel"}
    if not responses:
        res.note = "no sweep was recorded"
    res.series = {"responses": responses, "fits": fits}
    return res


def sweep_figure(result: StepResult, data: StepData):
    from analysis.exact import frequency_diagram
    from analysis.step_figures import specimen_title
    from analysis.swept_plot import swept_figure

    s = result.series
    if not s or not s["responses"]:
        return None
    responses = s["responses"]
    motor = data.motor()
    acc = float(np.median(np.concatenate([np.abs(r.acceleration) for r in responses])))
    f = np.concatenate([r.frequency_hz for r in responses])
    lo, hi = float(f.min()), float(f.max())
    profile = _profile(data)
    try:
        if profile is None:
            theory = frequency_diagram(motor, motor.modal_force(acc), lo, hi)
            what = f"{lo:.3g}-{hi:.3g} Hz at {acc / STANDARD_GRAVITY:.3g} g"
        else:  # the exact response at each piece of constant acceleration, over that piece
            parts = [frequency_diagram(motor, motor.modal_force(p.value), max(p.f_lo, lo),
                                       min(p.f_hi, hi)) for p in profile.pieces
                     if p.quantity == "acceleration" and min(p.f_hi, hi) > max(p.f_lo, lo)]
            theory = replace(parts[0], branches=[b for d in parts for b in d.branches]) \
                if parts else None
            what = (f"profile {profile.describe()}; theory over its constant-acceleration "
                    "pieces")
    except Exception:  # noqa: BLE001 - the figure goes on without the overlay
        theory = None
    return swept_figure(responses, s["fits"], theory, title=specimen_title(
        motor, what, "swept sine"), response_limit=data.response_limit,
        notched=_notched(data.control))


def _profile(data: StepData):
    """The step's sine profile (:class:`rig.control.sine_profile.SineProfile`), if it has one."""
    from rig.control.sine_profile import SineProfile

    for seg in data.segments:
        fields = seg.program.get("profile") if isinstance(seg.program, dict) else None
        if fields:
            return SineProfile.from_fields(fields)
    return None


def _notched(control: list[dict]) -> list[tuple[float, float]]:
    """The frequency ranges (Hz) over which the response limiter lowered the level."""
    out, start, last = [], None, None
    for c in control:
        f, on = c.get("frequency_hz") or 0.0, (c.get("notch_db") or 0.0) > 0.01
        if on and start is None:
            start = f
        elif not on and start is not None:
            out.append((min(start, last), max(start, last)))
            start = None
        last = f
    if start is not None:
        out.append((min(start, last), max(start, last)))
    return out
