"""The rig file's model of the shaker: the controller's prior drive-to-acceleration gain.

Before anything is measured the controller needs a first guess of the gain G(f) from drive
volts to base acceleration (m/s^2 per V): for the loop check's open-loop drive, for the first
block of every new frequency and for the planner's expected peak drive. It comes from the rig
file's shaker section and the specimen's rigid mass, with the specimen taken as rigid::

    G(f) = F_V / (1 + j w tau_amp) * (-w^2) / (k_s - M w^2 + j c_s w)

with M the moving mass (armature, fixture and the specimen's rigid mass), k_s and c_s the
suspension that puts the loaded armature's resonance at ``suspension_frequency`` with damping
ratio ``suspension_damping``, F_V the coil force per volt and tau_amp the amplifier's
first-order time constant. An ``ideal`` shaker (one with its own acceleration feedback, or the
simulator's stiff shaker) has ``G = accel_per_volt / (1 + j w tau_amp)``.

The real gain differs by the specimen's reaction: closed-loop control measures it.

After ``rig calibrate shaker`` the rig file holds the transfer function measured with the
specimen mounted (``shaker.response``): then the prior is that table, interpolated in log
frequency (log magnitude and phase), and outside it the model above scaled to meet the table's
nearest end.
"""

from __future__ import annotations

import cmath
import functools
import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ShakerModel:
    """Shaker and amplifier as the rig file describes them (SI units).

    Attributes
    ----------
    moving_mass : armature + fixture + the specimen's rigid mass, kg
    suspension_frequency_hz, suspension_damping_ratio : the loaded armature's resonance
    force_per_volt : coil force per volt of amplifier input, N/V
    amplifier_bandwidth_hz : first-order bandwidth of the amplifier, Hz
    ideal_accel_per_volt : if not None, the base follows the drive at this many m/s^2 per V
    """

    moving_mass: float
    suspension_frequency_hz: float
    suspension_damping_ratio: float
    force_per_volt: float
    amplifier_bandwidth_hz: float
    ideal_accel_per_volt: float | None = None
    #: (frequencies Hz, |G| m/s^2 per V, phase deg), rising: the measured transfer function
    measured: tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]] | None = None

    def gain(self, frequency_hz: float) -> complex:
        """Drive-to-base-acceleration gain, m/s^2 per V (the measured table where there is
        one, else the model with a rigid specimen)."""
        if self.measured is None:
            return self.model_gain(frequency_hz)
        f, mag, ph = self.measured
        lo, hi = f[0], f[-1]
        if frequency_hz < lo or frequency_hz > hi:  # the model, scaled to the table's end
            end = 0 if frequency_hz < lo else -1
            at = self.model_gain(f[end])
            table = mag[end] * cmath.exp(1j * math.radians(ph[end]))
            return self.model_gain(frequency_hz) * (table / at if abs(at) > 0 else 1.0)
        x, log_mag, phase = self._table
        m = float(np.exp(np.interp(math.log(frequency_hz), x, log_mag)))
        p = float(np.interp(math.log(frequency_hz), x, phase))
        return m * cmath.exp(1j * p)

    @functools.cached_property
    def _table(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The measured table as interpolated (log frequency, log magnitude, unwrapped phase in
        rad), made once: the controller asks for the gain every block."""
        f, mag, ph = self.measured
        return np.log(np.asarray(f)), np.log(np.asarray(mag)), np.unwrap(np.radians(ph))

    def model_gain(self, frequency_hz: float) -> complex:
        """The model's gain, m/s^2 per V, with a rigid specimen (no measured table)."""
        w = 2.0 * math.pi * frequency_hz
        amp = 1.0 / complex(1.0, w / (2.0 * math.pi * self.amplifier_bandwidth_hz))
        if self.ideal_accel_per_volt is not None:
            return self.ideal_accel_per_volt * amp
        ws = 2.0 * math.pi * self.suspension_frequency_hz
        m = self.moving_mass
        k, c = m * ws * ws, 2.0 * self.suspension_damping_ratio * m * ws
        return self.force_per_volt * amp * (-w * w) / complex(k - m * w * w, c * w)

    def gain_magnitude(self, frequency_hz: float) -> float:
        """|G(f)|, m/s^2 per V: what the controller starts from."""
        return abs(self.gain(frequency_hz))
