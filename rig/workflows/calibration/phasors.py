"""The phasors of each recorded steady segment of a calibration's log, on the run's clock."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SegmentPhasors:
    """One recorded segment at one frequency: complex amplitudes on the run's clock (the
    inputs' on the input index, the drive's on the drive index)."""

    frequency_hz: float
    acceleration: complex  # m/s^2, the accelerometer's AC coupling taken out
    velocity: complex  # m/s, as the vibrometer reads it (its frame)
    drive: complex  # V
    residual_rms: float  # of the acceleration, m/s^2: what its fundamental does not explain


def segment_phasors(rec) -> list[SegmentPhasors]:
    """Every recorded, driven or free segment of the log."""
    from analysis.harmonics import fit_harmonics
    from analysis.steady import ac_coupling_response
    from rig.offline.analyze import step_data

    out = []
    for data, _ in step_data(rec):
        for seg in data.segments:
            f, rate, first = seg.frequency_hz, data.rate, seg.first_index
            n = seg.acceleration.size
            cycles = int(n * f / rate)
            if cycles < 2:
                continue
            m = round(cycles * rate / f)  # whole cycles: the offset and harmonics reject
            fa = fit_harmonics(seg.acceleration[:m], rate, f, n_harmonics=3, first_index=first)
            fv = fit_harmonics(seg.velocity[:m], rate, f, n_harmonics=3, first_index=first)
            d_first = first - data.latency
            drive = rec.samples.drive_at(d_first + np.arange(m))
            u = fit_harmonics(drive, rate, f, n_harmonics=1, first_index=d_first).phasors[0] \
                if np.any(drive) else 0j
            a = fa.phasors[0] / ac_coupling_response(f, data.ac_coupling_hz)
            out.append(SegmentPhasors(f, complex(a), complex(fv.phasors[0]), complex(u),
                                      fa.residual_rms))
    return out
