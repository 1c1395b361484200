"""Supervision of the adaptive controller's CA50 feedback.

Bumpless handover to the feedforward SOI when the feedback is lost, and back when it returns.
Pure Python, no ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass
class FeedbackSupervisor:
    """Counts cycles without a valid CA50 and hands the injector over to the feedforward law.

    After ``loss_cycles`` of them the injector gets the feedforward SOI plus an offset that
    starts at (last adaptive SOI - feedforward SOI) and decays by ``decay`` per cycle, so the
    handover has no bump; when CA50 returns the adaptive law is re-aligned to the SOI being
    applied (see AdaptiveController.align) and takes over, again without a bump.

    Parameters
    ----------
    loss_cycles : int
        Consecutive cycles without CA50 before the fallback, >= 1.
    decay : float
        Factor applied to the offset each fallback cycle, in [0, 1).

    Raises
    ------
    ValueError
        If a parameter is outside its range.
    """

    loss_cycles: int = 3
    decay: float = 0.8

    def __post_init__(self):
        if self.loss_cycles < 1:
            raise ValueError(f"loss_cycles={self.loss_cycles} must be >= 1")
        if not 0.0 <= self.decay < 1.0:
            raise ValueError(f"decay={self.decay} must be in [0, 1)")
        self.missing = 0
        self.fallback = False
        self.offset = 0.0

    def feedback(self, valid: bool) -> str:
        """Report whether this cycle's CA50 was valid.

        Parameters
        ----------
        valid : bool
            Whether the cycle had a usable CA50.

        Returns
        -------
        str
            "lost" when the fallback starts, "returned" when it ends, else "".
        """
        if valid:
            self.missing = 0
            if self.fallback:
                self.fallback = False
                return "returned"
            return ""
        self.missing += 1
        if not self.fallback and self.missing >= self.loss_cycles:
            self.fallback = True
            self.offset = math.nan  # set from the first fallback command
            return "lost"
        return ""

    def command(self, u_adaptive: float, u_feedforward: float | None) -> float:
        """Choose the SOI for the injector this cycle.

        Parameters
        ----------
        u_adaptive : float
            SOI of the adaptive law, CAD aTDC.
        u_feedforward : float or None
            SOI of the feedforward law, CAD aTDC (None or NaN: not available).

        Returns
        -------
        float
            ``u_adaptive`` normally; in fallback ``u_feedforward`` plus the decaying offset.
        """
        if not self.fallback or u_feedforward is None or not math.isfinite(u_feedforward):
            return u_adaptive
        if math.isnan(self.offset):
            self.offset = u_adaptive - u_feedforward
        else:
            self.offset *= self.decay
        return u_feedforward + self.offset
