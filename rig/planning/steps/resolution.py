"""What the instruments resolve, so that a number below it is shown as such, not as data.

An amplitude fitted over ``N`` samples of a channel whose noise is ``sigma`` (rms) has a
standard error of ``sigma * sqrt(2 / N)``; a mean, ``sigma / sqrt(N)``. A value is *resolved*
when it is above three times that (noise alone reaches it 1.1% of the time for an amplitude,
whose noise is Rayleigh-distributed, and 0.3% for a mean), and above half the channel's least
step, which no averaging beats without noise. ``sigma`` is the channel's noise as the log's rig
record states it (the accelerometer's ``noise``, the vibrometer's ``velocity_noise``), and at
least the quantisation noise of its least step (``LSB / sqrt(12)``; the log's channel records
give the step). A phase is as good as the amplitude it belongs to: its uncertainty is ``floor /
amplitude`` radians; a phase within that of zero is shown as zero within it, and the phase of an
amplitude that is not resolved is not shown at all.

:func:`annotate` adds ``below_resolution`` (key -> the floor, in the key's units) to every
result and window of a step; ``rig analyze`` (text and JSON) and ``rig report`` show those
values as ``< floor``. Windows of a level sweep count their own length, a stepped or dwell
result its record, and a swept-sine row its tracking filter's bandwidth (``N = rate / (2 B)``).
"""

from __future__ import annotations

import math

from drivers.base import STANDARD_GRAVITY, Role
from rig.planning.steps.validity import half_window

#: Amplitude keys: the role they are measured on, and the factor to the key's units from SI.
AMPLITUDES = {
    "velocity_amplitude_mm_s": (Role.BEAM_VELOCITY, 1e3),
    "velocity_half_pp_mm_s": (Role.BEAM_VELOCITY, 1e3),
    "displacement_amplitude_mm": (Role.BEAM_DISPLACEMENT, 1e3),
    "base_acceleration_g": (Role.BASE_ACCELERATION, 1 / STANDARD_GRAVITY),
}
#: Mean keys: as above, for a mean over the window.
MEANS = {"offset_mm": (Role.BEAM_DISPLACEMENT, 1e3)}
#: Phase keys, and the amplitude key whose resolution bounds each.
PHASES = {"phase_deg": "velocity_amplitude_mm_s",
          "velocity_phase_deg": "velocity_amplitude_mm_s",
          "displacement_phase_deg": "displacement_amplitude_mm"}
KEY = "below_resolution"
#: Standard errors a resolved value is above.
SIGMAS = 3.0


def noise_by_role(rec) -> dict[Role, tuple[float, float]]:
    """Each role's ``(noise rms, least step)`` (SI): the rig record's stated noise, at least the
    quantisation's."""
    config = rec.rig_config
    stated = {c["name"]: float(c["noise"]) for c in config.get("channels", ())
              if isinstance(c, dict) and c.get("noise") and "name" in c}
    vib = config.get("vibrometer") or {}
    out: dict[Role, tuple[float, float]] = {}
    for name, meta in rec.channel_meta.items():
        role = Role(meta.role) if meta.role in Role._value2member_map_ else None
        if role is None:
            continue
        sigma = stated.get(name, 0.0)
        if role is Role.BEAM_VELOCITY and vib.get("velocity_noise"):
            sigma = max(sigma, float(vib["velocity_noise"]))
        lsb = float(meta.resolution or 0.0)
        out[role] = (max(sigma, lsb / math.sqrt(12.0)), lsb)
    return out


def floors(item: dict, noise: dict, samples: float) -> dict[str, float]:
    """The keys of ``item`` below their resolution, with that resolution (the key's units; None
    for a phase whose amplitude is not resolved)."""
    if samples <= 0:
        return {}
    below: dict[str, float] = {}
    amp_floor: dict[str, float] = {}
    for key, (role, scale) in (*AMPLITUDES.items(), *MEANS.items()):
        value = item.get(key)
        if not isinstance(value, float) or role not in noise or not math.isfinite(value):
            continue
        sigma, lsb = noise[role]
        se = sigma * (math.sqrt(2.0 / samples) if key in AMPLITUDES else 1.0 / math.sqrt(samples))
        floor = max(SIGMAS * se, 0.5 * lsb) * scale
        amp_floor[key] = floor
        if abs(value) < floor:
            below[key] = floor
    for key, amp_key in PHASES.items():
        value, amp = item.get(key), item.get(amp_key)
        if not isinstance(value, float) or amp_key not in amp_floor or not math.isfinite(value):
            continue
        if amp_key in below or not amp:
            below[key] = None  # no phase without an amplitude
            continue
        floor = math.degrees(amp_floor[amp_key] / abs(amp))
        if abs(value) < floor:
            below[key] = floor
    return below


def annotate(res, rec, data) -> None:
    """Mark the results and windows of ``res`` (from ``data`` of ``rec``) below resolution."""
    noise = noise_by_role(rec)
    if not noise:
        return
    rate = data.rate
    half = half_window(res.windows)
    for w in res.windows:
        _put(w, floors(w, noise, 2 * half * rate))
    bandwidth = float(data.options.get("bandwidth_hz", 1.0))
    for item in res.results:
        if "t_start_s" in item:
            n = (item["t_end_s"] - item["t_start_s"]) * rate
        elif "gain_phase_deg" in item:  # a swept-sine row: its tracking filter
            n = rate / (2.0 * bandwidth)
        else:
            continue
        _put(item, floors(item, noise, n))


def shown(key: str, value, item: dict) -> str:
    """``value`` of ``key`` as printed: ``< floor`` when below resolution."""
    below = item.get(KEY, {})
    if key not in below:
        return f"{value:.4g}" if isinstance(value, float) else str(value)
    floor = below[key]
    if floor is None:
        return "not resolved"
    return f"< {floor:.2g}" if key not in PHASES else f"0 +- {floor:.2g}"


def _put(item: dict, below: dict) -> None:
    if below:
        item[KEY] = below
