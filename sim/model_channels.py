"""Channels the simulated rig computes from its model beyond the three sensors of the paper's
rig: a force gauge on the shaker's armature (role ``armature_force``, N: the force driving the
armature, :data:`sim.plant.OUT_FORCE`) and a second accelerometer on the fixture (role
``fixture_acceleration``, m/s^2: the base acceleration, times the channel's
``simulator_gain``: a fixture that rocks reads more at one point than at another).

Each is read like a sensor: the model's value times the channel's sensitivity (volts per
unit) plus its broadband noise, quantised by the ADC (its range and bits, overrange flagged),
and delivered after the ADC's whole-sample latency, like the other inputs (the fraction of a
sample is not applied). Their noise comes from a generator of its own (the seed plus one), so
adding such a channel changes no draw of the other sensors.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from drivers.base import FLAG_OVERRANGE, ChannelInfo, ChannelRequest
from sim.plant import OUT_BASE_A, OUT_FORCE

#: The roles the simulated rig can compute: (unit, row of the plant's output).
MODEL_ROLES = {"armature_force": ("N", OUT_FORCE), "fixture_acceleration": ("m/s^2", OUT_BASE_A)}


class ModelChannels:
    """The model-computed channels of one run, in the order the request lists them."""

    def __init__(self, requests: tuple[ChannelRequest, ...], noise: Mapping[str, float],
                 lsb_v: float, full_scale_v: float, latency: int, seed: int,
                 gains: Mapping[str, float] | None = None) -> None:
        self.requests = requests
        self.rows = np.array([MODEL_ROLES[str(c.role)][1] for c in requests], np.int64)
        self.sensitivity = np.array([c.sensitivity for c in requests])
        self.gain = np.array([(gains or {}).get(c.name, 1.0) for c in requests])
        self.noise_v = np.array([noise.get(c.name, 0.0) for c in requests]) * self.sensitivity
        self.lsb_v = lsb_v
        self.max_code = np.floor(full_scale_v / lsb_v)
        self._ring = np.zeros((len(requests), latency))
        self._rng = np.random.default_rng(seed + 1)

    @classmethod
    def of(cls, requests, noise, adc, latency: int, seed: int,
           gains: Mapping[str, float] | None = None) -> ModelChannels | None:
        mine = tuple(c for c in requests if str(c.role) in MODEL_ROLES)
        if not mine:
            return None
        return cls(mine, noise, adc.lsb_v, adc.input_range_v, latency, seed, gains)

    def info(self) -> dict[str, ChannelInfo]:
        """Each channel as the backend delivers it, by name."""
        return {c.name: ChannelInfo(c.name, MODEL_ROLES[str(c.role)][0],
                                    self.max_code * self.lsb_v / c.sensitivity,
                                    self.lsb_v / c.sensitivity, c.role, 0.0)
                for c in self.requests}

    def read(self, phys: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
        """The channels' ``n`` samples from the plant's output rows (the block's), and their
        block flags."""
        volts = phys[self.rows, :n] * (self.gain * self.sensitivity)[:, None]
        if np.any(self.noise_v > 0):
            volts = volts + self._rng.standard_normal(volts.shape) * self.noise_v[:, None]
        codes = np.rint(volts / self.lsb_v)
        over = np.any(np.abs(codes) > self.max_code, axis=1)
        codes = np.clip(codes, -self.max_code, self.max_code)
        values = codes * self.lsb_v / self.sensitivity[:, None]
        lat = self._ring.shape[1]
        if lat:
            joined = np.concatenate([self._ring, values], axis=1)
            values, self._ring = joined[:, :n], joined[:, n:]
        flags = np.where(over, FLAG_OVERRANGE, 0).astype(np.uint8)
        return values, flags
