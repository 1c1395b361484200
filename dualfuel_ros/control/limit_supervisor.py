"""The limit supervisor: how early CA50 may be placed, from the measured limit quantities.

One law shared by every controller (``control.steps.ControllerStep`` applies it to the
reference before any control law sees it, so plug-ins get it too): a lower bound b on CA50
(CAD aTDC; later = safer) moved like production knock control, fast retard and slow advance.
Each fired cycle the previous cycle's measured peak pressure, pressure-rise rate and ringing
intensity are compared with the limits; r = max_i(x_i / L_i):

- r > 1 (a limit exceeded): b = max(b, CA50 target of that cycle) + RETARD_STEP
  + RETARD_GAIN ln r, the target being the bounded reference the controllers aimed at;
- ADVANCE_MARGIN <= r <= 1: b held (the engine sits just inside its limits);
- r < ADVANCE_MARGIN: b -= ADVANCE_RATE (or b = b_p, the predictive bound below, if that is
  earlier), and the bound is released once it is RELEASE_DISTANCE earlier than the reference.

Predictive bound (issue 21 item 4's model): before each cycle the limit quantities are
predicted at a candidate CA50 theta from the previous cycle's measured CA50 theta_m and
quantities x_i, by a local exponential model x_i(theta) = x_i exp(s_i (theta_m - theta)), s_i
the fraction per CAD by which quantity i rises when CA50 advances (:data:`SENSITIVITY`). The
earliest CA50 predicted inside PREDICT_MARGIN of every limit is

    b_p = theta_m + max_i ln(x_i / (PREDICT_MARGIN L_i)) / s_i

so a reference that steps earlier is stopped where the limit would be reached, before a cycle
exceeds it (the reactive law alone lets the first cycles at the new reference through). The
controllers track max(reference, b, b_p); the bound published as ``control/ca50_limit`` is
max(b, b_p) (NaN while there is neither). A cycle without a measurement (motored, lost) leaves
both as they are. Pure Python, no ROS.
"""

from __future__ import annotations

import math

from dualfuel_ros.engine.limits import LIMIT_NAMES, check_limits

RETARD_STEP = 0.5
"""CAD added to the bound on every exceeding cycle (knock control's retard step is 1-3 CAD of
spark; CA50 moves about one for one with SOI here)."""

RETARD_GAIN = 20.0
"""CAD per unit ln(x / L): about the CA50 retard that removes the excess at Table A's points
(peak pressure falls 2-4 %/CAD of CA50 retard near CA50 8; ringing 8-12 %/CAD)."""

ADVANCE_RATE = 0.1
"""CAD per cycle the bound advances while every quantity is below ADVANCE_MARGIN of its limit
(knock control's slow advance: a few tenths of a degree per second)."""

ADVANCE_MARGIN = 0.97
"""Fraction of each limit below which the bound may advance."""

RELEASE_DISTANCE = 2.0
"""CAD: a bound this much earlier than the reference no longer matters and is released."""

SENSITIVITY = {"p_max": 0.041, "dp_max": 0.129, "ringing_intensity": 0.227}
"""Fraction per CAD by which each limit quantity rises when CA50 advances (the predictive
bound's model, d ln x / d(-CA50)): the largest local values at Table A's nine distinct points
over CA50 2-14 CAD aTDC (``studies.limits.sensitivities(table_a_sweep())``; smallest / median
/ largest p_max 2.4 / 3.3 / 4.1 %/CAD, dp_max 2.1 / 6.5 / 12.9, ringing intensity 0.7 / 10.0 /
22.7). The largest value predicts the steepest rise, so an advancing CA50 approaches a limit
from below (about 80 % of the remaining gap per cycle for the peak pressure)."""

PREDICT_MARGIN = 0.99
"""Fraction of each limit the predictive bound aims at: the engine settles about 1 % inside a
limit, so a reference that would put it within 1 % of one is held up to about 0.25 CAD later
(ln(1/0.99) / SENSITIVITY["p_max"])."""


class LimitSupervisor:
    """Fast-retard, slow-advance bound on CA50 from the measured limit quantities.

    Parameters
    ----------
    limits : dict, optional
        ``p_max`` (bar), ``dp_max`` (bar/CAD), ``ringing_intensity`` (MW/m^2); missing keys
        take the engine's defaults (``engine.limits.DEFAULT_LIMITS``).

    Raises
    ------
    ValueError
        For an unknown key or a value outside its range (one line).

    Examples
    --------
    >>> s = LimitSupervisor({"p_max": 200.0})
    >>> s.reference(2.0)                      # no measurement yet: no bound
    2.0
    >>> s.update({"p_max": 240.0, "dp_max": 10.0, "ringing_intensity": 3.0})
    >>> round(s.reference(2.0), 2)            # retarded by 0.5 + 20 ln(1.2)
    6.15

    With the measured CA50 too, the predictive bound: 180 bar at CA50 12 allows CA50
    12 - ln(198 / 180) / 0.041 = 9.68 under a 200-bar limit.

    >>> s = LimitSupervisor({"p_max": 200.0})
    >>> s.update({"p_max": 180.0, "dp_max": 5.0, "ringing_intensity": 1.0}, ca50=12.0)
    >>> round(s.reference(2.0), 2)
    9.68
    """

    def __init__(self, limits: dict | None = None):
        self.limits = check_limits(limits)
        self.bound = -math.inf
        self.predicted = -math.inf
        self._target = math.nan
        self.exceeded = {name: 0 for name in LIMIT_NAMES}
        self.cycles = 0

    def update(self, measured: dict, ca50: float | None = None) -> None:
        """Take the previous cycle's measured quantities and CA50 (None/NaN: no measurement).

        Without ``ca50`` the predictive bound keeps its last value.
        """
        ratios = {n: float(measured[n]) / self.limits[n] for n in LIMIT_NAMES
                  if measured.get(n) is not None and math.isfinite(float(measured[n]))
                  and float(measured[n]) > 0.0}
        if ratios and ca50 is not None and math.isfinite(float(ca50)):
            self.predicted = float(ca50) + max(
                math.log(v / PREDICT_MARGIN) / SENSITIVITY[n] for n, v in ratios.items())
        if not ratios or not math.isfinite(self._target):
            return
        self.cycles += 1
        r = max(ratios.values())
        for n, v in ratios.items():
            self.exceeded[n] += v > 1.0
        if r > 1.0:
            self.bound = max(self.bound, self._target) + RETARD_STEP + RETARD_GAIN * math.log(r)
        elif r < ADVANCE_MARGIN and math.isfinite(self.bound):
            self.bound -= ADVANCE_RATE
            if math.isfinite(self.predicted):   # no slower than to the predictive bound
                self.bound = min(self.bound, self.predicted)

    def reference(self, ca50_ref: float) -> float:
        """Return the reference to track this cycle: max(ca50_ref, bound); remembers it."""
        if math.isfinite(self.bound) and self.bound < ca50_ref - RELEASE_DISTANCE:
            self.bound = -math.inf
        target = max(ca50_ref, self._bound()) if math.isfinite(ca50_ref) else ca50_ref
        self._target = target
        return target

    def _bound(self) -> float:
        return max(self.bound, self.predicted)

    @property
    def limit(self) -> float:
        """The bound max(b, b_p), CAD aTDC; NaN when there is none (``control/ca50_limit``)."""
        b = self._bound()
        return b if math.isfinite(b) else math.nan

    @property
    def active(self) -> bool:
        """True while the bound retards the reference."""
        return math.isfinite(self._bound()) and self._target == self._bound()
