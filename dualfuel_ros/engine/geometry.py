"""Slider-crank geometry of the engine of Table 1.

Crank angle ``theta`` is in CAD aTDC of the firing TDC; volumes in m^3; lengths in m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np



@dataclass(frozen=True)
class EngineGeometry:
    """Table 1 of the paper: 12.4 L six-cylinder, bore 126 mm, stroke 166 mm, rod 251 mm, CR 17.

    Valve timings are in CAD aTDC of the firing TDC (Table 1).
    """

    bore: float = 0.126
    stroke: float = 0.166
    rod: float = 0.251
    compression_ratio: float = 17.0
    n_cylinders: int = 6
    theta_ivc: float = -148.5
    theta_evo: float = 137.0
    theta_ivo: float = -363.5
    theta_evc: float = 389.0

    @property
    def crank_radius(self) -> float:
        return 0.5 * self.stroke

    @property
    def piston_area(self) -> float:
        return 0.25 * np.pi * self.bore ** 2

    @property
    def displacement(self) -> float:
        """Swept volume of one cylinder, m^3 (2.070e-3 for Table 1; x6 = 12.4 L)."""
        return self.piston_area * self.stroke

    @property
    def clearance_volume(self) -> float:
        """Cylinder volume at TDC, V_0 in the paper's nomenclature, m^3."""
        return self.displacement / (self.compression_ratio - 1.0)

    def piston_position(self, theta):
        """Distance of the piston below TDC, m, for crank angle ``theta`` (CAD aTDC)."""
        th = np.deg2rad(np.asarray(theta, dtype=float))
        a, l = self.crank_radius, self.rod
        return a * (1.0 - np.cos(th)) + l - np.sqrt(l ** 2 - (a * np.sin(th)) ** 2)

    def volume(self, theta):
        """Slider-crank cylinder volume V(theta), m^3.

        V = V_0 + A_p [a (1 - cos th) + l - sqrt(l^2 - a^2 sin^2 th)], vectorised over ``theta``.
        """
        return self.clearance_volume + self.piston_area * self.piston_position(theta)

    def dvolume_dtheta(self, theta):
        """dV/dtheta in m^3 per CAD."""
        th = np.deg2rad(np.asarray(theta, dtype=float))
        a, l = self.crank_radius, self.rod
        s = np.sin(th)
        dx = a * s + (a ** 2 * s * np.cos(th)) / np.sqrt(l ** 2 - (a * s) ** 2)
        return self.piston_area * dx * np.pi / 180.0

    def wall_area(self, theta):
        """Heat-transfer area: cylinder head + piston crown (2 A_p) + exposed liner, m^2."""
        clearance_height = self.clearance_volume / self.piston_area
        liner = np.pi * self.bore * (clearance_height + self.piston_position(theta))
        return 2.0 * self.piston_area + liner

    def mean_piston_speed(self, speed_rpm):
        """Mean piston speed S_p = 2 S N / 60, m/s."""
        return 2.0 * self.stroke * np.asarray(speed_rpm, dtype=float) / 60.0


TABLE1 = EngineGeometry()
"""The engine of the paper's Table 1."""


def cycle_period(speed_rpm):
    """Duration of one four-stroke engine cycle (720 CAD), s: 120 / N."""
    return 120.0 / np.asarray(speed_rpm, dtype=float)

