"""What ``rig analyze`` makes of a random step: Welch estimates of every channel over its test
segment, the control PSD against the reference with its alarm and abort lines, and the rms
values (:mod:`analysis.psd`)."""

from __future__ import annotations

import math

import numpy as np

from drivers.base import STANDARD_GRAVITY
from rig.planning.steps.base import StepData, StepResult

#: The most rows of the per-line table printed (every line is in the JSON).
TABLE_ROWS = 24
CHANNELS = (("base acceleration", "acceleration", "g^2/Hz", STANDARD_GRAVITY ** -2),
            ("beam velocity", "velocity", "(mm/s)^2/Hz", 1e6),
            ("beam displacement", "displacement", "mm^2/Hz", 1e6))


def _further(name: str, seg) -> tuple[str, str, str, float]:
    """A further channel's entry: (name, its data's key, PSD unit, scale from SI^2/Hz)."""
    from rig.files.channels import SHOWN

    _, unit = seg.channel_info[name]
    label, scale = SHOWN.get(unit, (unit, 1.0))
    return name, name, f"{label}^2/Hz", scale ** 2


def random_results(data: StepData, settle_s: float) -> StepResult:
    from analysis.psd import Profile, frame_length, welch

    res = StepResult(data.index, data.kind, data.summary)
    tests = [s for s in data.segments if s.kind == "random"]
    if not tests:
        res.note = "no recorded random segment"
        return res
    seg = tests[-1]
    fields = seg.program
    prof = Profile(tuple(fields["frequencies"]), tuple(fields["levels"]))
    nfft = frame_length(data.rate, fields["resolution"])
    skip = min(int(round(settle_s * data.rate)), max(seg.acceleration.size - 2 * nfft, 0))
    channels = list(CHANNELS) + [_further(name, seg) for name in seg.further()]
    rows = np.vstack([(getattr(seg, attr) if attr in ("acceleration", "velocity",
                                                      "displacement") else seg.channels[attr])
                      [skip:] for _, attr, _, _ in channels])
    est = welch(rows, data.rate, nfft)
    f = est.frequencies_hz
    lo, hi = prof.band
    band = (f >= lo) & (f <= hi)
    ref = prof(f) * 10 ** (fields.get("level_db", 0.0) / 10)
    control = est.psd[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        dev = 10 * np.log10(control[band] / ref[band])
    alarm, abort = fields["alarm_db"], fields["abort_db"]
    df = est.resolution_hz
    ref_rms = math.sqrt(float(np.sum(ref[band])) * df)
    ctl_rms = math.sqrt(float(np.sum(control[band])) * df)
    within = float(np.mean(np.abs(dev) <= alarm)) if dev.size else math.nan
    lo_ci, hi_ci = est.interval_db(0.9)
    g = STANDARD_GRAVITY
    res.results.append({
        "channel": "control (base acceleration)", "reference_rms_g": ref_rms / g,
        "profile_rms_g": prof.rms() * 10 ** (fields.get("level_db", 0.0) / 20) / g,
        "measured_rms_g": ctl_rms / g, "rms_error_db": 20 * math.log10(ctl_rms / ref_rms),
        "lines": int(band.sum()), "within_alarm_lines": within,
        "worst_db": float(dev[np.argmax(np.abs(dev))]) if dev.size else math.nan,
        "mean_abs_db": float(np.mean(np.abs(dev))) if dev.size else math.nan})
    for i, (name, _, unit, scale) in enumerate(channels[1:], start=1):
        rms = math.sqrt(float(np.sum(est.psd[i][band])) * df)
        res.results.append({"channel": name, "rms_in_band": rms * math.sqrt(scale),
                            "unit": unit.split("^")[0].strip("()")})
    res.extra["estimate"] = {
        "method": "Welch, Hann windows overlapping by half", "resolution_hz": df,
        "window_samples": nfft, "segments": est.segments, "dof": est.dof,
        "interval_90_db": [lo_ci, hi_ci], "analysed_s": rows.shape[1] / data.rate,
        "settle_left_out_s": skip / data.rate}
    res.extra["psd"] = {
        "frequency_hz": f[band].tolist(), "reference_g2_hz": (ref[band] / g ** 2).tolist(),
        "alarm_db": alarm, "abort_db": abort, "deviation_db": dev.tolist(),
        "channels": {name: {"unit": unit, "psd": (est.psd[i][band] * scale).tolist()}
                     for i, (name, _, unit, scale) in enumerate(channels)}}
    step = max(1, math.ceil(band.sum() / TABLE_ROWS))
    res.extra["table"] = {
        "columns": ["f Hz", "ref g^2/Hz", "control g^2/Hz", "dev dB"],
        "rows": [[float(f[band][k]), float(ref[band][k] / g ** 2),
                  float(control[band][k] / g ** 2), float(dev[k])]
                 for k in range(0, int(band.sum()), step)]}
    res.note = (f"PSD by Welch: {df:.3g} Hz resolution, {est.segments} segments, "
                f"{est.dof:.0f} degrees of freedom (90% of lines within {lo_ci:+.2f}/"
                f"{hi_ci:+.2f} dB of the truth)")
    return res
