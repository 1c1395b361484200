"""Sensor models: first-order lag, bias, Gaussian noise and quantisation, seeded.

:data:`DEFAULT_SENSORS` are the error models a case gets for a sensor it says nothing about
(realistic production sensors); :data:`IDEAL` is a perfect sensor (what the paper's
reproduction cases pin with ``plant.sensors: ideal``).
"""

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
    resolution : float
        Quantisation step of the reading (the ECU's A/D converter and scaling), signal units,
        >= 0 (0: none); the reading is rounded to the nearest multiple.

    Raises
    ------
    ValueError
        If a value is not finite or ``noise``/``lag``/``resolution`` is negative.
    """

    noise: float = 0.0
    bias: float = 0.0
    lag: float = 0.0
    resolution: float = 0.0

    def __post_init__(self):
        for name in ("noise", "bias", "lag", "resolution"):
            v = getattr(self, name)
            if not math.isfinite(v):
                raise ValueError(f"sensor {name}={v!r} must be finite")
        if self.noise < 0 or self.lag < 0 or self.resolution < 0:
            raise ValueError(f"sensor noise={self.noise}, lag={self.lag} and "
                             f"resolution={self.resolution} must be >= 0")

    @property
    def ideal(self) -> bool:
        """Whether the sensor is perfect (no noise, bias, lag or quantisation)."""
        return not (self.noise or self.bias or self.lag or self.resolution)


IDEAL = SensorSpec()
"""A perfect sensor: the reading is the true value."""

_O2_WIDEBAND = SensorSpec(noise=0.001, lag=0.1, resolution=0.0001)

DEFAULT_SENSORS = {
    "p_ivc": SensorSpec(noise=0.02, resolution=0.0025),
    "t_ivc": SensorSpec(noise=2.0, resolution=0.1),
    "o2_ambient": _O2_WIDEBAND,
    "o2_intake": _O2_WIDEBAND,
    "o2_exhaust": _O2_WIDEBAND,
    "ca50": IDEAL,
}
"""Sensor name -> the error model a case gets when it says nothing about that sensor.

- ``p_ivc`` (bar): the IVC pressure is read from a piezoresistive manifold-absolute-pressure
  sensor. A 20-250 kPa part such as NXP's MPX4250A is specified to 1.5 % of its span over
  0-85 degC (about 0.035 bar worst case); taken as white noise of SD 0.02 bar per reading. A
  10-bit A/D converter on its 18.8 mV/kPa output (5 V / 1024 = 4.9 mV) resolves 0.26 kPa:
  resolution 0.0025 bar. Its response (about 1 ms) is far below a cycle: no lag.
- ``t_ivc`` (K): not measured in a production engine but estimated from the manifold
  temperature sensor (an NTC thermistor, about +-1-2 K) and a model of the charge's heating
  by the walls and the residual gas; SD 2 K per cycle, resolution 0.1 K (a usual ECU scaling).
  No lag: the estimate is computed each cycle (the thermistor's own seconds-long lag is left
  to a case's ``lag``).
- ``o2_ambient``, ``o2_intake``, ``o2_exhaust`` (O2 mass fraction): wideband (dual-cell,
  limiting-current) lambda sensors such as Bosch's LSU 4.9, read through its interface IC: SD
  0.001 (0.1 % O2 by mass, a few hundredths of lambda at these lean mixtures), a first-order
  response of 0.1 s (the sensor's t63 behind its protection tube is of the order of 100 ms),
  resolution 0.0001.
- ``ca50`` (CAD): ideal; the in-cylinder CA50 sensor's errors are a case's choice, and the
  combustion-analyzer path (``ca50_source: analyzer``) has its own sensor chain
  (``plant.sensors.cylinder_pressure``).
"""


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
            lagged value + bias + noise, rounded to the resolution.
        """
        if not math.isfinite(true_value):
            return true_value  # nothing to measure (e.g. CA50 of a motored cycle)
        if self.spec.lag > 0.0:
            a = 1.0 - math.exp(-dt / self.spec.lag)
            self._state += a * (true_value - self._state)
        else:
            self._state = true_value
        noise = self.rng.normal(0.0, self.spec.noise) if self.spec.noise > 0 else 0.0
        value = self._state + self.spec.bias + noise
        if self.spec.resolution > 0.0:
            value = round(value / self.spec.resolution) * self.spec.resolution
        return value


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
        self._plain = spec.ideal and not self.faults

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
        if self._plain:  # a perfect sensor without faults: what read() gives, without its steps
            if not math.isfinite(true_value):
                return true_value
            self._state = true_value
            # read()'s true_value + bias + 0.0 with the bias an ideal sensor has (0.0 or -0.0)
            self._last = value = true_value + 0.0
            return value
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
