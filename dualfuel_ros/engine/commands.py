"""What the plant does with the commands it receives each cycle (no ROS).

The plant node and the loop without DDS share this: a SOI command that is not a finite number
is rejected and the cylinder's previous SOI held; an operating-point demand outside the plant's
limits is rejected and the previous demand held; a SOI that does not arrive in time is replaced
by the held one.
"""

from __future__ import annotations

import math

from dualfuel_ros.engine.plant import Demand


class PlantCommands:
    """The held SOI of each cylinder and the checks of incoming SOI commands and demands.

    Parameters
    ----------
    initial_soi : dict
        Cylinder number (1 ... N) -> SOI (CAD aTDC) held until its first command arrives.
    """

    def __init__(self, initial_soi: dict):
        self.held_soi = {int(c): float(v) for c, v in initial_soi.items()}
        self.bad_soi = 0

    def soi(self, c: int, value: float) -> tuple[float, str]:
        """(SOI to use, problem or ""): a non-finite command is replaced by the held SOI."""
        if math.isfinite(value):
            return value, ""
        self.bad_soi += 1
        held = self.held_soi[c]
        return held, f"SOI command {value!r} rejected: holding {held:.1f} CAD"

    def applied(self, c: int, soi: float) -> None:
        """Record the SOI cylinder ``c`` used: it is held when the next command is missing."""
        self.held_soi[c] = soi

    @staticmethod
    def demand(values: dict, previous: Demand, k: int) -> tuple[Demand, str]:
        """(demand of cycle ``k``, problem or ""): an invalid demand holds ``previous``."""
        try:
            return Demand(**values), ""
        except ValueError as exc:
            return previous, f"demand of cycle {k} rejected ({exc}); holding the previous one"
