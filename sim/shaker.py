"""The APS 400 shaker and its power amplifier, as the simulated rig's plant.

The armature (with the fixture and the rigid part of the specimen) is a mass on the shaker's
suspension, pushed by the coil force of a current-mode amplifier::

    M_t x_tt + c_s x_t + k_s x + P g_hat_tt = F_coil(t),    F_coil = G_F * y_amp(t)

where y_amp is the amplifier's output, a first-order low-pass of its (clipped) input voltage,
and ``P g_hat_tt`` is the reaction of the beam's flexible mode on the armature (the
off-diagonal term of the joint mass matrix; ``P`` is ``MotorParams.participation``). So the
drive-to-acceleration gain depends on frequency and on what the specimen is doing, and the
controller has a real plant to regulate. (The controller's first guess of that gain is the
rig package's own model, ``rig.control.shaker_model``: the hardware path never asks the simulator.)

With ``ideal=True`` the base follows the command exactly (a = accel_per_volt * y_amp), the
specimen does not push back, and a weak centring spring (well below the drive frequencies)
keeps the base's displacement bounded. This is the "stiff shaker" of the model-checking tests.

Values marked *unverified* are engineering guesses, not datasheet values: keep the rig file's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from drivers.base import STANDARD_GRAVITY


@dataclass(frozen=True)
class ShakerParams:
    """Shaker and amplifier parameters, SI units.

    Attributes
    ----------
    armature_mass : float
        Moving mass of the armature, kg (*unverified*, APS 400 class).
    fixture_mass : float
        Beam fixture (bearings, micrometer, springs) on the armature, kg (*unverified*).
    suspension_frequency_hz : float
        Resonance of the armature on its flexures with the nominal load, Hz (*unverified*).
    suspension_damping_ratio : float
        Damping ratio of that resonance, including back-EMF damping (*unverified*).
    force_per_volt : float
        Coil force per volt of amplifier input, N/V (*unverified*).
    amplifier_bandwidth_hz : float
        First-order bandwidth of the amplifier, Hz (*unverified*).
    input_limit_v : float
        The amplifier's input clips beyond +- this, V (*unverified*).
    stroke_limit : float
        Armature travel limit, m (+-, from the 150 mm peak-to-peak class stroke; *unverified*).
    ideal : bool
        Base follows the command exactly; see the module docstring.
    ideal_accel_per_volt : float
        In ideal mode, base acceleration per volt, m/s^2/V.
    """

    armature_mass: float = 0.9
    fixture_mass: float = 1.5
    suspension_frequency_hz: float = 2.0
    suspension_damping_ratio: float = 0.3
    force_per_volt: float = 50.0
    amplifier_bandwidth_hz: float = 1000.0
    input_limit_v: float = 3.0
    stroke_limit: float = 0.075
    ideal: bool = False
    ideal_accel_per_volt: float = STANDARD_GRAVITY

    def __post_init__(self) -> None:
        for name in (
            "armature_mass", "suspension_frequency_hz", "force_per_volt",
            "amplifier_bandwidth_hz", "input_limit_v", "stroke_limit", "ideal_accel_per_volt",
        ):
            if not getattr(self, name) > 0:
                raise ValueError(f"ShakerParams.{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("fixture_mass", "suspension_damping_ratio"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"ShakerParams.{name} must be >= 0, got {getattr(self, name)!r}")

    def moving_mass(self, specimen_rigid_mass: float) -> float:
        """Everything that translates with the armature, kg."""
        return self.armature_mass + self.fixture_mass + specimen_rigid_mass

    def suspension(self, specimen_rigid_mass: float) -> tuple[float, float]:
        """Suspension stiffness (N/m) and damping (N s/m) for the loaded armature."""
        m = self.moving_mass(specimen_rigid_mass)
        w = 2.0 * math.pi * self.suspension_frequency_hz
        return m * w * w, 2.0 * self.suspension_damping_ratio * m * w

    @property
    def amplifier_time_constant(self) -> float:
        return 1.0 / (2.0 * math.pi * self.amplifier_bandwidth_hz)
