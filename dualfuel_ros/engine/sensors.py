"""Sensor models: first-order lag, bias and Gaussian noise, driven by a seeded generator."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SensorSpec:
    """noise: standard deviation of white noise (signal units); bias: constant offset; lag: first-
    order time constant, s (0 = none). The defaults are a perfect sensor."""

    noise: float = 0.0
    bias: float = 0.0
    lag: float = 0.0

    def __post_init__(self):
        for name in ("noise", "bias", "lag"):
            v = getattr(self, name)
            if not math.isfinite(v):
                raise ValueError(f"sensor {name}={v!r} must be finite")
        if self.noise < 0 or self.lag < 0:
            raise ValueError(f"sensor noise={self.noise} and lag={self.lag} must be >= 0")


class Sensor:
    """One measured signal: y = lagged(x) + bias + noise."""

    def __init__(self, spec: SensorSpec, rng: np.random.Generator, initial: float):
        self.spec = spec
        self.rng = rng
        self._state = float(initial)

    def read(self, true_value: float, dt: float) -> float:
        if not math.isfinite(true_value):
            return true_value  # nothing to measure (e.g. CA50 of a motored cycle)
        if self.spec.lag > 0.0:
            a = 1.0 - math.exp(-dt / self.spec.lag)
            self._state += a * (true_value - self._state)
        else:
            self._state = true_value
        noise = self.rng.normal(0.0, self.spec.noise) if self.spec.noise > 0 else 0.0
        return self._state + self.spec.bias + noise
