"""The ``profile`` key of the sine steps that sweep or step in frequency (``swept_sine``,
``stepped_sine``): the base motion's amplitude against frequency, pieces each at a constant
peak displacement, velocity or acceleration, in rising frequency; a piece ends at the
crossover with the next one (computed) or at its ``until``
(:mod:`rig.control.sine_profile`)::

    profile:
      - {displacement: 0.2 mm}       # from the sweep's lowest frequency to the crossover
      - {acceleration: 0.05 g, alarm_band: 0.5 dB, abort_band: 2 dB}   # its own bands
"""

from __future__ import annotations

from pydantic import model_validator

from rig.control.sine_profile import SineProfile
from rig.files.schema import Frequency, Model, Q


class ProfileEntry(Model):
    displacement: Q("length", unit="mm", gt=0) | None = None
    velocity: Q("velocity", unit="mm/s", gt=0) | None = None
    acceleration: Q("acceleration", unit="g", gt=0) | None = None
    until: Frequency | None = None
    alarm_band: Q("decibel", ge=0.1, le=6) | None = None  # the protocol's unless given
    abort_band: Q("decibel", ge=0.5, le=12) | None = None

    @model_validator(mode="after")
    def _one(self):
        given = [q for q in ("displacement", "velocity", "acceleration")
                 if getattr(self, q) is not None]
        if len(given) != 1:
            raise ValueError("each piece holds one of displacement, velocity or acceleration")
        if self.alarm_band is not None and self.abort_band is not None and \
                self.abort_band <= self.alarm_band:
            raise ValueError("abort_band must be wider than alarm_band")
        return self

    @property
    def quantity(self) -> tuple[str, float]:
        q = next(q for q in ("displacement", "velocity", "acceleration")
                 if getattr(self, q) is not None)
        return q, getattr(self, q)


def profile_of(entries: list[ProfileEntry], f_lo: float, f_hi: float) -> SineProfile:
    """The profile across ``f_lo .. f_hi`` (ValueError naming the piece if it cannot be)."""
    return SineProfile.of([(*e.quantity, e.until, e.alarm_band, e.abort_band)
                           for e in entries], f_lo, f_hi)


class ProfileLevels:
    """A sine step whose level is one ``excitation`` or a ``profile`` across the frequencies
    :meth:`profile_range` gives (the step's model defines both fields)."""

    def profile_range(self) -> tuple[float, float]:
        raise NotImplementedError

    def check_level(self) -> None:
        """Exactly one of excitation and profile; a profile that cannot be says which piece."""
        if (self.excitation is None) == (self.profile is None):
            raise ValueError("give the level as excitation or as a profile (exactly one)")
        self.sine_profile()

    def sine_profile(self) -> SineProfile | None:
        """The profile (None for one excitation)."""
        return None if self.profile is None else profile_of(self.profile,
                                                            *self.profile_range())

    def level_at(self, ctx, f: float) -> float:
        """The base acceleration amplitude (m/s^2) asked at ``f``."""
        p = self.sine_profile()
        return ctx.acceleration(self.excitation) if p is None else p.acceleration(f)

    def forces_at(self, ctx, freqs) -> tuple[float, float]:
        """Least and greatest modal force (N) the levels at ``freqs`` ask for."""
        accs = [self.level_at(ctx, f) for f in freqs]
        return ctx.motor.modal_force(min(accs)), ctx.motor.modal_force(max(accs))

    def profile_summary(self) -> str:
        p = self.sine_profile()
        cross = ", ".join(f"{f:.4g}" for f in p.crossovers)
        return f"profile {p.describe()}" + (f" (crossover {cross} Hz)" if cross else "")
