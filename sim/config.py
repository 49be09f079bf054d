"""Everything the simulated rig is made of, in one typed object (defaults: the paper's rig)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from sim.adc import AdcParams
from sim.faults import Fault
from sim.motor import MotorParams
from sim.sensors import AccelerometerParams, VibrometerParams
from sim.shaker import ShakerParams


@dataclass(frozen=True)
class SimConfig:
    """The simulated rig.

    Attributes
    ----------
    initial_displacement, initial_velocity : float or None
        Beam-centre state relative to the supports at the start (m, m/s). ``None`` displacement
        means at rest in a static equilibrium: the flat beam if monostable, the well chosen
        by ``initial_well`` (+1 or -1) if bistable.
    substeps : int
        RK4 steps per sample interval. One step per sample keeps the velocity within 3.5e-5
        (relative) of the converged solution over a 16 Hz level sweep at 4266.67 S/s, and
        within 8e-5 over a violent cross-well transient (tests/sim/test_plant.py); raise it
        for stiffer specimens or lower sample rates.
    seed : int
        Seed of the sensor noise.
    pace : float
        0: as fast as possible (virtual clock only). x > 0: the virtual clock is held to
        x times wall-clock time, for rehearsals.
    buffer_seconds : float
        Input buffer of the acquisition in paced mode; falling further behind overflows it.
    reported_latency_samples : int or None
        The AO-to-AI delay the backend reports (what the rig file says), when the simulated
        rig's true one (``adc.latency_samples``) differs: a latency still to be calibrated.
    """

    motor: MotorParams = field(default_factory=MotorParams)
    shaker: ShakerParams = field(default_factory=ShakerParams)
    accelerometer: AccelerometerParams = field(default_factory=AccelerometerParams)
    vibrometer: VibrometerParams = field(default_factory=VibrometerParams)
    adc: AdcParams = field(default_factory=AdcParams)
    faults: tuple[Fault, ...] = ()
    initial_displacement: float | None = None
    initial_velocity: float = 0.0
    initial_well: int = 1
    substeps: int = 1
    seed: int = 0
    pace: float = 0.0
    buffer_seconds: float = 10.0
    reported_latency_samples: int | None = None
    #: broadband noise (rms, SI) of the channels computed from the model, by channel name
    channel_noise: Mapping[str, float] = field(default_factory=dict)
    #: a model channel's gain on its model value, by name (1 unless given)
    channel_gain: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.initial_well not in (1, -1):
            raise ValueError(f"SimConfig.initial_well must be +1 or -1, got {self.initial_well!r}")
        if self.substeps < 1:
            raise ValueError(f"SimConfig.substeps must be >= 1, got {self.substeps!r}")
        if self.pace < 0:
            raise ValueError(f"SimConfig.pace must be >= 0, got {self.pace!r}")

    @property
    def rest_displacement(self) -> float:
        """Beam-centre displacement (m) at the start."""
        if self.initial_displacement is not None:
            return self.initial_displacement
        g = self.motor.static_offsets[0] if self.motor.is_bistable else 0.0
        return self.initial_well * g * self.motor.length
