"""How the engine runs: block size, queue, ramp-down, control and safety settings and the prior
gain, built from the rig and protocol files by ``rig.session.assemble.engine_settings`` (or
directly, as
``rig simulate`` does)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from rig.control.limiting import ResponseLimitSettings
from rig.control.safety import SafetyLimits
from rig.control.sine import ControlSettings

#: Ramp to 0 V at the end of a step and before a change of frequency, s.
STEP_RAMP_S = 0.5


@dataclass(frozen=True)
class EngineSettings:
    """How the engine runs, from the rig and protocol files
    (``rig.session.assemble.engine_settings``).

    ``prior_gain`` is |drive-to-acceleration gain| (m/s^2 per V) at a frequency before any
    measurement: the rig file's shaker model.
    """

    block_size: int
    queue_blocks: int
    ramp_down_s: float
    control: ControlSettings
    safety: SafetyLimits
    prior_gain: Callable[[float], float]
    step_ramp_s: float = STEP_RAMP_S
    response_limit: ResponseLimitSettings | None = None
    #: the control channels by name and their strategy (rig.control.control_channels);
    #: none: the base accelerometer alone
    control_channels: tuple[str, ...] = ()
    control_strategy: str = "average"
    #: limit channels (rig.control.limiting.Limiters), beside response_limit
    limit_channels: tuple[ResponseLimitSettings, ...] = ()
