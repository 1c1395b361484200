"""Air path dynamics: EGR loop transport delay, intake-manifold mixing lag, O2 fractions.

The EGR valve's gas reaches the intake manifold after a transport delay through the EGR loop
(cooler and pipes) and mixes into the manifold volume, which the cylinder draws from: a first-order
lag. The recirculated gas carries the exhaust O2 of the cycles that produced it, so after an EGR
change the intake O2 lags the exhaust O2 — the reason the feedforward controller errs during EGR
transients (paper, Case 4).
"""

from __future__ import annotations

import math
from collections import deque

from dualfuel_ros.engine.thermo import X_O2_AIR

EGR_TRANSPORT_DELAY = 0.10
"""EGR loop transport delay, s: a few metres of cooler and pipe at 20-40 m/s."""

MANIFOLD_TIME_CONSTANT = 0.15
"""Intake-manifold mixing (filling) time constant, s: a manifold of a few litres exchanged by a
12.4 L engine at 1200-1500 rpm is flushed in roughly 0.1-0.2 s."""


class DelayLine:
    """Value of a signal ``delay`` seconds ago, from samples pushed at increasing times.

    Zero-order hold between samples; the initial value before the first sample. A value may be
    any object (:class:`EgrPath` delays its EGR command and exhaust O2 as one pair: the same
    delay and sample times).

    Parameters
    ----------
    delay : float
        Transport delay, s, >= 0.
    initial : float or object
        Value before the first sample.

    Examples
    --------
    >>> line = DelayLine(0.1, 0.0)
    >>> line.push(0.0, 1.0)
    >>> line.value_at(0.05), line.value_at(0.1)
    (0.0, 1.0)
    """

    def __init__(self, delay: float, initial: float):
        self.delay = float(delay)
        self._samples: deque[tuple[float, object]] = deque()
        self._initial = float(initial) if isinstance(initial, (int, float)) else initial

    def push(self, t: float, value: float) -> None:
        """Record a sample.

        Parameters
        ----------
        t : float
            Time of the sample, s, not before the previous one.
        value : float or object
            The signal's value.
        """
        self._samples.append((t, float(value) if isinstance(value, (int, float)) else value))

    def value_at(self, t: float) -> float:
        """Return the signal's value at time ``t - delay``.

        Parameters
        ----------
        t : float
            Time, s; must not decrease between calls.

        Returns
        -------
        float
        """
        target = t - self.delay
        value = self._initial
        while self._samples and self._samples[0][0] <= target:
            value = self._initial = self._samples.popleft()[1]
        return value


class EgrPath:
    """EGR command -> transport delay -> manifold lag; tracks EGR fraction and manifold O2.

    State: ``egr`` (mass fraction of EGR in the manifold's air + EGR) and ``x_o2_intake`` (its O2
    mass fraction). ``x_o2_egr`` is the O2 of the recirculated gas entering now (the exhaust O2 of
    one transport delay ago).

    Parameters
    ----------
    egr_cmd : float
        Initial EGR command (and state), mass fraction.
    x_o2_exhaust : float
        Initial exhaust O2 mass fraction.
    delay : float, optional
        EGR transport delay, s (default :data:`EGR_TRANSPORT_DELAY`).
    time_constant : float, optional
        Manifold mixing time constant, s (default :data:`MANIFOLD_TIME_CONSTANT`; 0: none).
    """

    def __init__(self, egr_cmd: float, x_o2_exhaust: float, delay: float = EGR_TRANSPORT_DELAY,
                 time_constant: float = MANIFOLD_TIME_CONSTANT):
        self.time_constant = float(time_constant)
        # the EGR command and the exhaust O2 it carries travel the loop together
        self._line = DelayLine(delay, (float(egr_cmd), float(x_o2_exhaust)))
        self.egr = float(egr_cmd)
        self.x_o2_egr = float(x_o2_exhaust)
        self.x_o2_intake = (1.0 - self.egr) * X_O2_AIR + self.egr * self.x_o2_egr
        self._mixing = (None, 1.0)  # (dt, the mixing share over dt): kept while dt stays

    def advance(self, t: float, dt: float, egr_cmd: float, x_o2_exhaust: float) -> None:
        """Move the manifold state from time t - dt to t.

        Parameters
        ----------
        t : float
            New time, s.
        dt : float
            Step, s (one engine cycle), > 0.
        egr_cmd : float
            The valve's EGR command as of t - dt, mass fraction.
        x_o2_exhaust : float
            O2 mass fraction of the exhaust leaving the cylinder as of t - dt.
        """
        # DelayLine.push, then DelayLine.value_at(t), without their calls
        line = self._line
        samples = line._samples
        samples.append((t - dt, (float(egr_cmd), float(x_o2_exhaust))))
        target = t - line.delay
        value = line._initial
        while samples and samples[0][0] <= target:
            value = line._initial = samples.popleft()[1]
        egr_in, self.x_o2_egr = value
        x_in = (1.0 - egr_in) * X_O2_AIR + egr_in * self.x_o2_egr
        dt_was, a = self._mixing
        if dt != dt_was:  # the time constant is fixed
            a = 1.0 - math.exp(-dt / self.time_constant) if self.time_constant > 0 else 1.0
            self._mixing = (dt, a)
        self.egr += a * (egr_in - self.egr)
        self.x_o2_intake += a * (x_in - self.x_o2_intake)

    @property
    def x_o2_of_egr_in_manifold(self) -> float:
        """O2 mass fraction of the recirculated part of the manifold gas (what cylinders get)."""
        if self.egr <= 1e-9:
            return self.x_o2_egr
        return (self.x_o2_intake - (1.0 - self.egr) * X_O2_AIR) / self.egr
