"""The data-acquisition hardware as the simulator sees it: sample-rate coercion, range, bits.

Two module types cover the DAQ hardware this controller is built for:

- ``delta_sigma`` (NI 9234-like): rates are ``master_clock_hz / n`` with ``n = 1..max_divisor``;
  the requested rate is rounded up to the nearest available one, so 4096 S/s becomes
  51200 / 12 = 4266.67 S/s. The digital filter delays the inputs by about 40 samples.
- ``multiplexed`` (X-series-like): any rate up to the maximum is honoured exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


class RateError(ValueError):
    """No rate of the module satisfies the request."""


@dataclass(frozen=True)
class AdcParams:
    """One input module.

    Attributes
    ----------
    module : str
        ``"delta_sigma"`` or ``"multiplexed"``.
    input_range_v : float
        +- input range, V.
    bits : int
        Resolution.
    master_clock_hz, max_divisor : float, int
        Delta-sigma only: available rates are master_clock_hz / n.
    max_rate_hz : float
        Multiplexed only: the highest aggregate rate per channel.
    latency_samples : int
        Delay of the inputs relative to the output, samples (filter group delay plus
        AO-to-AI skew). To be calibrated on hardware, never assumed there.
    latency_fraction : float
        A further fraction of a sample of AO-to-AI skew (0 <= x < 1), applied to the drive by
        linear interpolation between its samples.
    """

    module: str = "delta_sigma"
    input_range_v: float = 5.0
    bits: int = 24
    master_clock_hz: float = 51200.0
    max_divisor: int = 31
    max_rate_hz: float = 250e3
    latency_samples: int = 40
    latency_fraction: float = 0.0

    def __post_init__(self) -> None:
        if self.module not in ("delta_sigma", "multiplexed"):
            raise ValueError(
                f"AdcParams.module must be 'delta_sigma' or 'multiplexed', got {self.module!r}"
            )
        if not self.input_range_v > 0:
            raise ValueError(f"AdcParams.input_range_v must be > 0, got {self.input_range_v!r}")
        if not 8 <= self.bits <= 32:
            raise ValueError(f"AdcParams.bits must be 8..32, got {self.bits!r}")
        if self.latency_samples < 0:
            raise ValueError(f"AdcParams.latency_samples must be >= 0, got {self.latency_samples}")
        if not 0.0 <= self.latency_fraction < 1.0:
            raise ValueError(f"AdcParams.latency_fraction must be in [0, 1), got "
                             f"{self.latency_fraction}")

    @classmethod
    def ni9234(cls) -> AdcParams:
        return cls()

    @classmethod
    def x_series(cls) -> AdcParams:
        return cls(module="multiplexed", input_range_v=10.0, bits=16, latency_samples=1)

    @property
    def lsb_v(self) -> float:
        return 2.0 * self.input_range_v / 2**self.bits

    def coerce_rate(self, requested_hz: float) -> float:
        """The rate the module really runs at when ``requested_hz`` is asked for."""
        if not requested_hz > 0:
            raise RateError(f"sample rate must be > 0, got {requested_hz!r}")
        if self.module == "multiplexed":
            if requested_hz > self.max_rate_hz:
                raise RateError(
                    f"sample rate {requested_hz:g} S/s above the module's {self.max_rate_hz:g} S/s"
                )
            return float(requested_hz)
        n = math.floor(self.master_clock_hz / requested_hz * (1 + 1e-12))
        if n < 1:
            raise RateError(
                f"sample rate {requested_hz:g} S/s above the module's {self.master_clock_hz:g} S/s"
            )
        if n > self.max_divisor:
            lowest = self.master_clock_hz / self.max_divisor
            raise RateError(f"sample rate {requested_hz:g} S/s below the module's {lowest:g} S/s")
        return self.master_clock_hz / n
