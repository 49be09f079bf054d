"""The specimen's identified mode in the rig file (``modes:``), as ``rig calibrate mode`` writes
it: one entry per specimen setting (spring and compression), the last identification of each.
The phase-locked steps design their loop's gains from it (:mod:`rig.planning.steps.phase_plan`);
where the protocol's specimen has none, they use the model's."""

from __future__ import annotations

import math

from rig.files.schema import Model, Q

#: Two settings are the same specimen when their motors agree this closely (relative).
SAME = 1e-6


class Mode(Model):
    """The first mode of the specimen ``spring_stiffness`` with ``preload_ratio``: its natural
    frequency and damping ratio, from a ring-down."""

    spring_stiffness: Q("stiffness", unit="kN/m", gt=0)
    preload_ratio: Q("dimensionless", ge=0, le=3) = 0.0
    natural_frequency: Q("frequency", unit="Hz", gt=0)
    damping_ratio: Q("dimensionless", gt=0, lt=1)
    measured: str = ""  # when, ISO 8601 UTC

    @property
    def decay_time_s(self) -> float:
        """``1 / (zeta omega_n)``: the time the mode's amplitude takes to fall by e."""
        return 1.0 / (self.damping_ratio * 2 * math.pi * self.natural_frequency)

    def matches(self, rig, motor) -> bool:
        """Whether this is the mode of ``motor`` (a specimen of ``rig``)."""
        mine = rig.motor(spring_stiffness=self.spring_stiffness, preload_ratio=self.preload_ratio)
        return all(abs(x - y) <= SAME * max(abs(x), abs(y), 1e-12) for x, y in (
            (mine.kappa, motor.kappa), (mine.linear_coefficient, motor.linear_coefficient)))


def mode_of(rig, motor) -> Mode | None:
    """The rig file's identified mode of ``motor``, if it has one."""
    return next((m for m in reversed(rig.modes) if m.matches(rig, motor)), None)
