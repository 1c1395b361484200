"""Plausibility checks on controller inputs.

A value that is not finite or lies outside its physical range is rejected and the last good value
is held (a defined fallback, never NaN).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

PLAUSIBLE = {
    # signal: (lo, hi) physically possible values
    "speed": (300.0, 4000.0),
    "phi_ng": (0.0, 2.0),
    "phi_di": (0.0, 2.0),
    "p_ivc": (0.3, 20.0),
    "t_ivc": (200.0, 800.0),
    "egr": (0.0, 0.95),
    "ca50_ref": (-30.0, 60.0),
    "ca50": (-60.0, 90.0),
    "o2": (0.0, 0.2314 * 1.05),
}


@dataclass
class GuardResult:
    """Outcome of :meth:`InputGuard.check`.

    Attributes
    ----------
    value : float
        The accepted value, or the last good one (NaN if there was none).
    ok : bool
        Whether the checked value was accepted.
    reason : str
        Why it was rejected ("" when accepted).
    """

    value: float
    ok: bool
    reason: str = ""


class InputGuard:
    """Holds the last good value of each signal.

    Parameters
    ----------
    initial : dict of str to float, optional
        Values held until a signal's first plausible reading.

    Examples
    --------
    >>> guard = InputGuard({"speed": 1200.0})
    >>> guard.check("speed", float("nan"))
    GuardResult(value=1200.0, ok=False, reason='speed=nan outside [300, 4000]: holding 1200')
    """

    def __init__(self, initial: dict[str, float] | None = None):
        self.last = dict(initial or {})
        self.rejected = {}

    def check(self, signal: str, value, kind: str | None = None) -> GuardResult:
        """Accept ``value`` if finite and inside the range of :data:`PLAUSIBLE`, else hold.

        Parameters
        ----------
        signal : str
            Name under which the last good value is kept.
        value : object
            The reading; anything ``float()`` cannot convert is rejected.
        kind : str, optional
            Key of :data:`PLAUSIBLE` giving the range (default: ``signal``).

        Returns
        -------
        GuardResult
        """
        lo, hi = PLAUSIBLE[kind or signal]
        try:
            v = float(value)
        except (TypeError, ValueError):
            v = math.nan
        if math.isfinite(v) and lo <= v <= hi:
            self.last[signal] = v
            return GuardResult(v, True)
        self.rejected[signal] = self.rejected.get(signal, 0) + 1
        held = self.last.get(signal, math.nan)
        return GuardResult(held, False,
                           f"{signal}={v!r} outside [{lo:g}, {hi:g}]: holding {held:.4g}")
