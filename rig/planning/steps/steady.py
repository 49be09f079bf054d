"""The steady-state analysis shared by the step types that hold a frequency and a level."""

from __future__ import annotations

import numpy as np

from rig.planning.steps.base import RecordedSegment, StepData, StepResult

#: The time-series plot of a steady step shows its last this many seconds.
PLOT_LAST_S = 0.5
#: A recorded segment longer than this (s) is analysed a piece at a time
#: (:mod:`analysis.steady_pieces`): a soak's record is never held whole. Its series for the
#: figures is then its last ``analysis.steady_pieces.KEEP_S`` seconds.
PIECES_OVER_S = 60.0


def steady_item(data: StepData, seg: RecordedSegment) -> tuple[dict, dict]:
    """The steady response of one recorded segment, and its series for the plot."""
    from analysis.steady import base_acceleration_amplitude, relative_motion, steady_response

    if seg.columns > PIECES_OVER_S * data.rate:
        return _steady_item_of_pieces(data, seg)
    f, rate, first = seg.frequency_hz, data.rate, seg.first_index
    v, d = relative_motion(seg.acceleration, seg.velocity, seg.displacement, rate, f,
                           frame=data.frame, first_index=first,
                           ac_coupling_hz=data.ac_coupling_hz)
    sr = steady_response(v, d, rate, f, displacement_reference=data.rest_displacement,
                         first_index=first)
    a1 = base_acceleration_amplitude(seg.acceleration, rate, f, first_index=first,
                                     ac_coupling_hz=data.ac_coupling_hz)
    item = {"frequency_hz": f, "t_start_s": float(seg.t[0]), "t_end_s": float(seg.t[-1]),
            "excitation_mN": data.participation * a1 * 1e3,
            **{k: x for k, x in sr.as_report().items() if k != "frequency_hz"},
            "phase_deg": _phase_deg(data, seg, v)}
    item.update(further_channels(data, seg))
    if not sr.periodic:
        item["note"] = "not periodic at the drive frequency"
    return item, {"t": seg.t, "velocity": v, "displacement": d}


def _steady_item_of_pieces(data: StepData, seg: RecordedSegment) -> tuple[dict, dict]:
    """:func:`steady_item` of a long segment, read a piece at a time."""
    from analysis.steady import phase_deg
    from analysis.steady_pieces import steady_of_pieces

    f = seg.frequency_hz
    names = seg.further()
    got = steady_of_pieces(seg.pieces, seg.columns, data.rate, f, frame=data.frame,
                           first_index=seg.first_index, ac_coupling_hz=data.ac_coupling_hz,
                           displacement_reference=data.rest_displacement, further=tuple(names))
    sr, (t0, t1) = got.response, (seg.pieces(0, 1)["t"], seg.pieces(seg.columns - 1,
                                                                     seg.columns)["t"])
    item = {"frequency_hz": f, "t_start_s": float(t0[0]), "t_end_s": float(t1[-1]),
            "excitation_mN": data.participation * got.base_amplitude * 1e3,
            **{k: x for k, x in sr.as_report().items() if k != "frequency_hz"},
            "phase_deg": phase_deg(got.velocity_phasor, got.acceleration_phasor, f,
                                   data.ac_coupling_hz)}
    item.update(further_items(seg, got.further, got.acceleration_phasor))
    if not sr.periodic:
        item["note"] = "not periodic at the drive frequency"
    return item, got.tail


def further_channels(data: StepData, seg: RecordedSegment) -> dict:
    """Each further channel's fundamental at the drive frequency (amplitude in people's
    units, phase to the base acceleration's, degrees)."""
    from analysis.harmonics import fit_harmonics

    f, first = seg.frequency_hz, seg.first_index
    names = seg.further()
    if not names:
        return {}
    pa = fit_harmonics(seg.acceleration, data.rate, f, n_harmonics=1,
                       first_index=first).phasors[0]
    return further_items(seg, {name: fit_harmonics(seg.channels[name], data.rate, f,
                                                   n_harmonics=1, first_index=first).phasors[0]
                               for name in names}, pa)


def further_items(seg: RecordedSegment, phasors: dict, pa: complex) -> dict:
    """The item's fields of the further channels' fundamental ``phasors`` (SI, by name): the
    amplitude in people's units, and the phase to the base acceleration's ``pa``, degrees."""
    import numpy as np

    from rig.files.channels import SHOWN

    out = {}
    for name, p in phasors.items():
        _, unit = seg.channel_info[name]
        label, scale = SHOWN.get(unit, (unit, 1.0))
        out[f"{name}_amplitude_{label}"] = float(abs(p) * scale)
        out[f"{name}_phase_deg"] = float(np.degrees(np.angle(p / pa))) if abs(pa) > 0 else \
            float("nan")
    return out


def _phase_deg(data: StepData, seg: RecordedSegment, v) -> float:
    """Phase of the beam's velocity fundamental to the base acceleration's, degrees (the
    accelerometer's AC coupling taken out)."""
    from analysis.harmonics import fit_harmonics
    from analysis.steady import phase_deg

    f, first = seg.frequency_hz, seg.first_index
    pv = fit_harmonics(v, data.rate, f, n_harmonics=1, first_index=first).phasors[0]
    pa = fit_harmonics(seg.acceleration, data.rate, f, n_harmonics=1,
                       first_index=first).phasors[0]
    return phase_deg(pv, pa, f, data.ac_coupling_hz)


def steady_results(data: StepData) -> StepResult:
    """A steady item per recorded control segment of the step."""
    res = StepResult(data.index, data.kind, data.summary, data.frequency_hz)
    for seg in data.segments:
        if seg.kind == "control":
            item, res.series = steady_item(data, seg)
            res.results.append(item)
    from rig.planning.steps.orbit_labels import label_steady

    label_steady(res, data)
    return res


def dwell_plot(result: StepResult, data: StepData):
    """The last half second with the phase portrait, and the predicted orbits over it."""
    import numpy as np

    from analysis.prediction import predict_levels
    from analysis.step_figures import dwell_figure, specimen_title
    from rig.planning.steps.validity import validity_suffix

    s = result.series
    if s is None or "displacement" not in s or not result.results:
        return None
    t = s["t"]
    keep = slice(max(0, t.size - int(PLOT_LAST_S * data.rate)), t.size)
    item = result.results[-1]
    f, force = item["frequency_hz"], item["excitation_mN"] * 1e-3
    motor = data.motor()
    if result.theory is not None:  # the exact stable orbits at the measured level
        orbits = [(f"exact {o.velocity_amplitude * 1e3:.1f} mm/s"
                   + ("" if o.symmetric else f", offset {o.offset * 1e3:+.2f} mm"),
                   *exact_orbit(motor, o)) for o in result.theory.orbits_at(force) if o.stable]
    else:  # no diagram: the one-term solutions, said so
        w = 2 * np.pi * f
        th = np.linspace(0, 2 * np.pi, 200)
        orbits = [(f"one-term theory {p.velocity_amplitude * 1e3:.1f} mm/s"
                   + ("" if p.symmetric else f", offset {p.offset * 1e3:+.2f} mm"),
                   p.offset + p.velocity_amplitude / w * np.cos(th), -p.velocity_amplitude *
                   np.sin(th)) for p in predict_levels(motor, f, np.array([force]), exact=False)
                  if p.stable]
    return dwell_figure(t[keep], s["displacement"][keep], s["velocity"][keep], orbits,
                        title=specimen_title(motor, f"{f:g} Hz, {force * 1e3:.3g} mN",
                                             "dwell, last 0.5 s, with the predicted orbits"
                                             + _on_orbit(item)) + validity_suffix(result))


def _on_orbit(item: dict) -> str:
    """The dwell's label for its figure's title."""
    lab = item.get("orbit")
    if lab is None:
        return "" if item.get("periodic", True) else \
            "; measured: NOT PERIODIC at the drive frequency"
    if lab["orbit"] is None and "attractors" in lab:
        return ("; measured: not periodic, as the integrations at this level predict"
                if lab["on_orbit"] else "; measured: not periodic, ON NO PREDICTED ATTRACTOR")
    if lab["orbit"] is None:
        return "; measured: ON NO PREDICTED ORBIT"
    o = lab["orbit"]
    head = "on the exact" if lab["on_orbit"] else "ON NO PREDICTED ORBIT, nearest"
    return (f"; measured: {head} {o['velocity_amplitude_mm_s']:.1f} mm/s {o['family']} orbit "
            f"(distance {lab['distance']:.2f})")


def frequency_response_plot(result: StepResult, data: StepData):
    """Amplitude and phase against frequency, over the largest stable one-term solution at the
    level measured at each frequency."""
    import numpy as np

    from analysis.prediction import predict_levels
    from analysis.step_figures import frequency_response_figure, specimen_title

    items = [r for r in result.results if r.get("periodic", True)]
    if not items:
        return None
    freqs = np.array([r["frequency_hz"] for r in items])
    forces = np.array([r["excitation_mN"] for r in items]) * 1e-3
    order = np.argsort(freqs)
    motor = data.motor()
    grid = np.linspace(freqs.min() * 0.8, freqs.max() * 1.2, 80)
    # at the level measured at each frequency (a profile's changes with it; else one level)
    at = np.interp(grid, freqs[order], forces[order])
    stable = [[p.velocity_amplitude for p in predict_levels(motor, g, np.array([f]),
                                                            exact=False) if p.stable]
              for g, f in zip(grid, at, strict=True)]
    lo, hi = float(forces.min()), float(forces.max())
    level = f"{np.mean(forces) * 1e3:.3g} mN" if hi <= 1.01 * lo else \
        f"the profile's {lo * 1e3:.3g}-{hi * 1e3:.3g} mN"
    # where two stable responses coexist (a jump), both bounds are drawn
    theory = [(max(a, default=np.nan), min(a, default=np.nan)) for a in stable]
    return frequency_response_figure(
        freqs, [r["velocity_amplitude_mm_s"] * 1e-3 for r in items],
        [r["phase_deg"] for r in items], theory_hz=grid,
        theory_velocity=np.array(theory),
        off_orbit=[not r.get("orbit", {}).get("on_orbit", True) for r in items],
        title=specimen_title(motor, f"{freqs.min():g}-{freqs.max():g} Hz at {level}",
                             "stepped sine"))


def exact_orbit(motor, orbit, samples: int = 256):
    """(displacement m, velocity m/s) over one period of an exact orbit (analysis.exact), the
    beam relative to its supports, from its start at drive phase 0."""
    from analysis.periodic_map import PeriodMap
    from analysis.theory import Model

    k = orbit.period
    pmap = PeriodMap(Model.of(motor), "level", motor.omega_from_hz(orbit.frequency_hz), k)
    g, gp = pmap.sample(motor.nondim_state(*orbit.start), motor.z_from_force(orbit.excitation),
                        samples * k)
    return motor.displacement(np.append(g, g[0])), motor.velocity(np.append(gp, gp[0]))
