"""Sensor models: first-order lag, bias and Gaussian noise, driven by a seeded generator."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SensorSpec:
    """Error model of one sensor; the defaults are a perfect sensor.

    Parameters
    ----------
    noise : float
        Standard deviation of white noise, signal units, >= 0.
    bias : float
        Constant offset, signal units.
    lag : float
        First-order time constant, s, >= 0 (0: none).

    Raises
    ------
    ValueError
        If a value is not finite or ``noise``/``lag`` is negative.
    """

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
    """One measured signal: y = lagged(x) + bias + noise.

    Parameters
    ----------
    spec : SensorSpec
        The error model.
    rng : numpy.random.Generator
        Source of the noise (the plant's seeded generator).
    initial : float
        Initial state of the lag.

    Examples
    --------
    >>> import numpy as np
    >>> s = Sensor(SensorSpec(lag=0.1), np.random.default_rng(0), 0.0)
    >>> round(s.read(1.0, 0.1), 4)  # one time constant: 1 - exp(-1)
    0.6321
    """

    def __init__(self, spec: SensorSpec, rng: np.random.Generator, initial: float):
        self.spec = spec
        self.rng = rng
        self._state = float(initial)

    def read(self, true_value: float, dt: float) -> float:
        """Advance the lag by ``dt`` towards ``true_value`` and return the reading.

        Parameters
        ----------
        true_value : float
            The measured quantity; a non-finite value (nothing to measure) is returned as it is.
        dt : float
            Time since the previous reading, s.

        Returns
        -------
        float
            lagged value + bias + noise.
        """
        if not math.isfinite(true_value):
            return true_value  # nothing to measure (e.g. CA50 of a motored cycle)
        if self.spec.lag > 0.0:
            a = 1.0 - math.exp(-dt / self.spec.lag)
            self._state += a * (true_value - self._state)
        else:
            self._state = true_value
        noise = self.rng.normal(0.0, self.spec.noise) if self.spec.noise > 0 else 0.0
        return self._state + self.spec.bias + noise


FAULT_TYPES = ("nan", "inf", "stuck", "bias", "soi_loss")
"""nan: the sensor reports NaN (dropout, NaN burst); inf: it reports +inf; stuck: it keeps the
value it had when the fault began; bias: it adds ``value``; soi_loss: SOI commands do not reach
the injector (the previous SOI is held)."""


@dataclass(frozen=True)
class Fault:
    """A fault active from ``start`` to ``end`` (s of simulated time, end exclusive).

    Parameters
    ----------
    type : str
        One of :data:`FAULT_TYPES`.
    start, end : float
        Window, s, finite, ``start < end``.
    sensor : str
        Affected sensor (required except for "soi_loss").
    value : float
        Offset of a "bias" fault, signal units.

    Raises
    ------
    ValueError
        If the type is unknown, the window is invalid or the sensor is missing.
    """

    type: str
    start: float
    end: float
    sensor: str = ""
    value: float = 0.0

    def __post_init__(self):
        if self.type not in FAULT_TYPES:
            raise ValueError(f"fault type {self.type!r} must be one of {', '.join(FAULT_TYPES)}")
        if not (math.isfinite(self.start) and math.isfinite(self.end) and self.start < self.end):
            raise ValueError(f"fault window start={self.start} end={self.end}: "
                             "need start < end, both finite")
        if self.type != "soi_loss" and not self.sensor:
            raise ValueError(f"a {self.type} fault needs a sensor")
        if not math.isfinite(self.value):
            raise ValueError(f"fault value={self.value!r} must be finite")

    def active(self, t: float) -> bool:
        """Whether the fault is active at a time.

        Parameters
        ----------
        t : float
            Simulated time, s.

        Returns
        -------
        bool
        """
        return self.start - 1e-9 <= t < self.end - 1e-9


class FaultySensor(Sensor):
    """A :class:`Sensor` with faults applied to its reading at the cycle's time.

    Parameters
    ----------
    spec, rng, initial
        As for :class:`Sensor`.
    faults : sequence of Fault, optional
        Faults of this sensor.
    """

    def __init__(self, spec: SensorSpec, rng: np.random.Generator, initial: float, faults=()):
        super().__init__(spec, rng, initial)
        self.faults = tuple(faults)
        self._stuck: dict[int, float] = {}
        self._last = initial

    def read_at(self, true_value: float, dt: float, t: float) -> float:
        """Read as :meth:`Sensor.read`, then apply the faults active at time ``t``.

        Parameters
        ----------
        true_value : float
            The measured quantity.
        dt : float
            Time since the previous reading, s.
        t : float
            Simulated time of the reading, s.

        Returns
        -------
        float
            The reading (NaN or inf under such a fault).
        """
        value = self.read(true_value, dt)
        for i, f in enumerate(self.faults):
            if not f.active(t):
                self._stuck.pop(i, None)
                continue
            if f.type == "nan":
                value = math.nan
            elif f.type == "inf":
                value = math.inf
            elif f.type == "bias":
                value = value + f.value
            elif f.type == "stuck":
                value = self._stuck.setdefault(i, self._last)
        if math.isfinite(value) and not any(f.active(t) and f.type == "stuck"
                                            for f in self.faults):
            self._last = value
        return value
