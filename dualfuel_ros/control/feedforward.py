"""Model-based feedforward SOI, Eqn 71.

SOI = CA50_ref - (c1 EGR + c2) N (phi_NG^c3 + phi_DI^c4) exp(c5 P_SOI^c6 / T_SOI)
      - c11 (1 + EGR + x_r_mean)^c8 (phi_NG^c9 + phi_DI^c10),

with P_SOI = P_IVC (V_IVC/V_SOI)^k_c and T_SOI = T_IVC (V_IVC/V_SOI)^(k_c-1) evaluated at the
previous cycle's SOI (the paper's way to avoid iterating on V_SOI), and the mean residual
fraction x_r_mean in place of the unmeasurable X_r.
"""

from __future__ import annotations

from dualfuel_ros.control.actuator import SoiActuator
from dualfuel_ros.engine.geometry import TABLE1, EngineGeometry
from dualfuel_ros.model import combustion as cm
from dualfuel_ros.model.coefficients import ModelCoefficients
from dualfuel_ros.validation import check_range


def feedforward_soi(ca50_ref, n, phi_ng, phi_di, egr, p_ivc, t_ivc, soi_prev,
                    coeffs: ModelCoefficients, geometry: EngineGeometry = TABLE1):
    """The SOI of Eqn 71, CAD aTDC (unlimited, unquantised). Vectorised over operating points.

    ``soi_prev`` is the SOI of the previous cycle, at which V_SOI is evaluated.
    """
    ca50_ref = check_range("ca50_ref", ca50_ref, -60.0, 90.0, unit="CAD aTDC")
    soc_minus_soi = cm.soc_simplified(soi_prev, p_ivc, t_ivc, n, egr, phi_ng, phi_di, coeffs,
                                      geometry) - soi_prev
    burn = cm.combustion_duration_term(egr, coeffs.x_r_mean, phi_ng, phi_di, coeffs)
    return ca50_ref - soc_minus_soi - burn


class FeedforwardController:
    """Eqn 71 with actuator limits and quantisation; remembers its own previous SOI for V_SOI."""

    def __init__(self, coeffs: ModelCoefficients, actuator: SoiActuator | None = None,
                 soi_initial: float = -10.0, geometry: EngineGeometry = TABLE1):
        self.coeffs = coeffs
        self.actuator = actuator or SoiActuator()
        self.geometry = geometry
        self.soi_prev = float(check_range("soi_initial", soi_initial, geometry.theta_ivc,
                                          geometry.theta_evo, lo_open=True, hi_open=True))

    def command(self, ca50_ref, n, phi_ng, phi_di, egr, p_ivc, t_ivc) -> tuple[float, bool]:
        """SOI for a cycle, limited and quantised. Returns (soi, saturated)."""
        soi = float(feedforward_soi(ca50_ref, n, phi_ng, phi_di, egr, p_ivc, t_ivc, self.soi_prev,
                                    self.coeffs, self.geometry))
        cmd, saturated = self.actuator.apply(soi)
        self.soi_prev = cmd
        return cmd, saturated
