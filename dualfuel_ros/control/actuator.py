"""Injector actuator: SOI limits and the 0.1-CAD command resolution of the paper's simulations."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class SoiActuator:
    """Saturation to [soi_min, soi_max] CAD aTDC, then quantisation to ``resolution`` CAD.

    The defaults bracket the SOI that reaches CA50 = 8 CAD aTDC at every Table A point
    (-25 ... +5 CAD aTDC) and use the paper's 0.1-CAD SOI precision (section "Simulation and
    Analysis").

    Parameters
    ----------
    soi_min, soi_max : float
        SOI limits, CAD aTDC, finite, ``soi_min < soi_max``.
    resolution : float
        Command resolution, CAD, >= 0 (0: no quantisation).

    Raises
    ------
    ValueError
        If a value is not finite, the limits are not ordered or ``resolution`` is negative.

    Examples
    --------
    >>> SoiActuator().apply(-12.34)
    (-12.3, False)
    >>> SoiActuator().apply(-40.0)
    (-25.0, True)
    """

    soi_min: float = -25.0
    soi_max: float = 5.0
    resolution: float = 0.1

    def __post_init__(self):
        for name in ("soi_min", "soi_max", "resolution"):
            v = getattr(self, name)
            if not math.isfinite(v):
                raise ValueError(f"{name}={v!r} must be finite")
        if not self.soi_min < self.soi_max:
            raise ValueError(f"soi_min={self.soi_min} must be below soi_max={self.soi_max}")
        if self.resolution < 0.0:
            raise ValueError(
                f"resolution={self.resolution} CAD must be >= 0 (0 = no quantisation)")

    def saturate(self, soi: float) -> float:
        """Clip a SOI to [soi_min, soi_max].

        Parameters
        ----------
        soi : float
            SOI, CAD aTDC.

        Returns
        -------
        float
        """
        return min(max(soi, self.soi_min), self.soi_max)

    def quantise(self, soi: float) -> float:
        """Round a SOI to the nearest multiple of ``resolution``.

        Parameters
        ----------
        soi : float
            SOI, CAD aTDC.

        Returns
        -------
        float
        """
        if self.resolution == 0.0:
            return soi
        steps = round(soi / self.resolution)
        return round(steps * self.resolution, 10)

    def apply(self, soi: float) -> tuple[float, bool]:
        """Limit and quantise a requested SOI.

        Parameters
        ----------
        soi : float
            Requested SOI, CAD aTDC.

        Returns
        -------
        command : float
            The quantised SOI inside the limits, CAD aTDC.
        saturated : bool
            Whether the request was outside the limits.

        Raises
        ------
        ValueError
            If ``soi`` is not finite.
        """
        if not math.isfinite(soi):
            raise ValueError(f"requested soi={soi!r} is not finite")
        if type(self) is not SoiActuator:   # a subclass's own saturate/quantise
            sat = self.saturate(soi)
            cmd = self.saturate(self.quantise(sat))
            return cmd, sat != soi
        # saturate, quantise, saturate inline (every controller's every cycle): the same steps
        lo, hi, res = self.soi_min, self.soi_max, self.resolution
        sat = min(max(soi, lo), hi)
        cmd = sat if res == 0.0 else round(round(sat / res) * res, 10)
        return min(max(cmd, lo), hi), sat != soi
