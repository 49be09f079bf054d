"""The offline analysis the phase-locked step types share: one row per recorded point (a
``resonance_dwell``'s dwell, each ``point k`` of a ``backbone`` or a ``phase_sweep``).

A point the run cut before the loop's first ``/control`` record there is a row that says so
(``invalid``), with no numbers. Per point, from the samples: the mean drive frequency the log's
``/control`` records give over the point, and at it the least-squares fundamentals of the base
acceleration (its AC coupling undone) and of the beam's motion relative to its supports; the
excitation as modal force, the velocity and displacement amplitudes (fundamental) and the
displacement's phase against the modal force, measured again offline (not the loop's own
figure). From the ``/control`` records: the phase error's rms over the point, as the loop saw
it, and the settle that went before it (seconds and drive periods, from the level or phase
step to the point's start).

Theory (eq 4.10, exact): each point's own orbit at its measured level and phase
(:mod:`analysis.phase_orbit`: the frequency and amplitude the model gives there, and whether a
fixed frequency could hold it), and for a phase sweep the exact frequency response at its
level (:func:`analysis.exact.frequency_diagram`) for the figure.
"""

from __future__ import annotations

import math

import numpy as np

from drivers.base import STANDARD_GRAVITY
from rig.planning.steps.base import StepData, StepResult


def _control_of(data: StepData, label: str) -> list[dict]:
    return [c for c in data.control if c.get("segment") == label and
            (c.get("frequency_hz") or 0) > 0]


def _point(data: StepData, seg) -> dict:
    from analysis.harmonics import fit_harmonics
    from analysis.steady import ac_coupling_response, relative_motion
    from rig.control.phase_lock import displacement_phase

    recs = _control_of(data, seg.label)
    freqs = np.array([c["frequency_hz"] for c in recs])
    f = float(np.mean(freqs))
    rate, first = data.rate, seg.first_index
    v, d = relative_motion(seg.acceleration, seg.velocity, seg.displacement, rate, f,
                           frame=data.frame, first_index=first,
                           ac_coupling_hz=data.ac_coupling_hz)
    a = fit_harmonics(seg.acceleration, rate, f, n_harmonics=3, first_index=first).phasors[0] \
        / complex(ac_coupling_response(f, data.ac_coupling_hz))
    vel = fit_harmonics(v, rate, f, n_harmonics=3, first_index=first).phasors[0]
    disp = fit_harmonics(d, rate, f, n_harmonics=3, first_index=first).phasors[0]
    errs = [c["phase_deg"] - c["phase_target_deg"] for c in recs
            if c.get("phase_deg") is not None and c.get("phase_target_deg") is not None]
    errs = [(e + 180.0) % 360.0 - 180.0 for e in errs]
    target = next((c["phase_target_deg"] for c in recs if c.get("phase_target_deg") is not None),
                  math.degrees(seg.program.get("phase", math.nan)))
    row = {
        "point": seg.label, "phase_target_deg": target, "frequency_hz": f,
        "frequency_spread_hz": float(np.std(freqs)),
        "excitation_mN": data.participation * abs(a) * 1e3,
        "base_acceleration_g": abs(a) / STANDARD_GRAVITY,
        "velocity_mm_s": abs(vel) * 1e3, "displacement_mm": abs(disp) * 1e3,
        "phase_deg": math.degrees(displacement_phase(a, vel)),
        "phase_error_rms_deg": float(np.sqrt(np.mean(np.square(errs)))) if errs else math.nan,
        "locked": all(c.get("locked") for c in recs),
        "t_start_s": float(seg.t[0]), "t_end_s": float(seg.t[-1]),
    }
    settle = _control_of(data, seg.label.replace("point", "settle")) \
        if seg.label.startswith("point") else _control_of(data, "lock")
    if settle:
        block = (settle[1]["t"] - settle[0]["t"]) if len(settle) > 1 else 0.0
        span = settle[-1]["t"] - settle[0]["t"] + block
        row["settle_s"] = float(span)
        row["settle_periods"] = float(span * f)
    row["_phasors"] = (a, vel, disp)
    return row


def _with_theory(data: StepData, row: dict) -> None:
    from analysis.phase_orbit import phase_orbit

    motor = data.motor()
    if motor is None:
        return
    a, _, disp = row.pop("_phasors")
    force = data.participation * abs(a)
    # the displacement phasor relative to the force's phase (F = -P A)
    x = disp / (-a / abs(a)) if abs(a) > 0 else disp
    orb = phase_orbit(motor, force, math.radians(row["phase_deg"]), row["frequency_hz"], x)
    if not orb.converged:
        row["exact"] = "not found"
        return
    row["exact_frequency_hz"] = orb.frequency_hz
    row["exact_velocity_mm_s"] = orb.velocity_amplitude * 1e3
    row["frequency_error_pct"] = 100 * (row["frequency_hz"] / orb.frequency_hz - 1)
    row["velocity_error_pct"] = 100 * (row["velocity_mm_s"] / (orb.velocity_amplitude * 1e3) - 1)
    row["stable_at_fixed_frequency"] = orb.stable


def lock_results(data: StepData, *, series: bool = False, theory: str = "phase") -> StepResult:
    """The step's rows (module docstring); ``series``: the frequency and phase against time
    (a resonance dwell's figure); ``theory``: ``"phase"`` (each point's exact orbit) or
    ``"frequency"`` (that, and the exact frequency response at the level)."""
    res = StepResult(data.index, data.kind, data.summary, data.frequency_hz)
    rows = []
    for seg in data.segments:
        if not _control_of(data, seg.label):  # cut before the loop measured: no numbers
            rows.append({"point": seg.label, "locked": False, "valid": False,
                         "invalid": "cut: the run ended before the loop measured here"})
            continue
        try:
            row = _point(data, seg)
        except ValueError as exc:
            res.note = f"a point could not be analysed: {exc}"
            continue
        try:
            _with_theory(data, row)
        except (ValueError, np.linalg.LinAlgError, FloatingPointError):
            row["exact"] = "not found"
        row.pop("_phasors", None)
        rows.append(row)
    res.results = rows
    if series:
        recs = [c for c in data.control if c.get("phase_target_deg") is not None]
        res.series = {"t": np.array([c["t"] for c in recs]),
                      "frequency_hz": np.array([c["frequency_hz"] for c in recs]),
                      "phase_deg": np.array([np.nan if c.get("phase_deg") is None
                                             else c["phase_deg"] for c in recs]),
                      "target_deg": np.array([c["phase_target_deg"] for c in recs]),
                      "measured_g": np.array([c["measured_g"] for c in recs])}
    measured = [r for r in rows if "frequency_hz" in r]
    if theory == "frequency" and measured and data.motor() is not None:
        force = float(np.mean([r["excitation_mN"] for r in measured])) * 1e-3
        fs = [r["frequency_hz"] for r in measured]
        from analysis.exact import frequency_diagram

        res.theory = frequency_diagram(data.motor(), force, min(fs) / 1.05, max(fs) * 1.05)
    res.extra["table"] = _table(rows)
    res.extra["amplitude"] = ("fundamental-harmonic amplitudes, beam relative to its supports; "
                              "phase: the displacement's against the modal force")
    return res


#: The text table's columns: (heading, key, scale).
COLUMNS = (("point", "point", None), ("target deg", "phase_target_deg", 1),
           ("f Hz", "frequency_hz", 1), ("F_m mN", "excitation_mN", 1),
           ("v mm/s", "velocity_mm_s", 1), ("phase deg", "phase_deg", 1),
           ("err rms deg", "phase_error_rms_deg", 1), ("settle per.", "settle_periods", 1),
           ("exact f Hz", "exact_frequency_hz", 1), ("df %", "frequency_error_pct", 1),
           ("dv %", "velocity_error_pct", 1), ("fixed-f", "stable_at_fixed_frequency", None))


def _table(rows: list[dict]) -> dict:
    out = []
    for r in rows:
        line = []
        for _, key, scale in COLUMNS:
            v = r.get(key)
            if key == "stable_at_fixed_frequency":
                line.append("-" if v is None else ("stable" if v else "UNSTABLE"))
            elif scale is None:
                line.append(str(v).replace("point ", "") if v is not None else "-")
            else:
                line.append(float(v) if v is not None and math.isfinite(v) else "-")
        out.append(line)
    return {"columns": [c[0] for c in COLUMNS], "rows": out, "of_results": True, "width": 12,
            "notes": ["v: fundamental velocity amplitude, beam relative to its supports; phase: "
                      "the displacement's against the modal force", "exact: eq 4.10's orbit at "
                      "the point's measured level and phase; fixed-f: whether a fixed "
                      "frequency could hold it"]}
