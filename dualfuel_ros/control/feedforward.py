"""Model-based feedforward SOI, Eqn 71 of Sui, Pulpeiro González and Hall.

SOI = CA50_ref - (c1 EGR + c2) N (phi_NG^c3 + phi_DI^c4) exp(c5 P_SOI^c6 / T_SOI)
      - c11 (1 + EGR + x_r_mean)^c8 (phi_NG^c9 + phi_DI^c10),

with P_SOI = P_IVC (V_IVC/V_SOI)^k_c and T_SOI = T_IVC (V_IVC/V_SOI)^(k_c-1) evaluated at the
previous cycle's SOI (the paper's way to avoid iterating on V_SOI), and the mean residual
fraction x_r_mean in place of the unmeasurable X_r.
"""

from __future__ import annotations

import numpy as np

from dualfuel_ros.control.actuator import SoiActuator
from dualfuel_ros.engine.geometry import TABLE1, EngineGeometry
from dualfuel_ros.model import combustion as cm
from dualfuel_ros.model.coefficients import ModelCoefficients
from dualfuel_ros.validation import check_range


def feedforward_soi(ca50_ref, n, phi_ng, phi_di, egr, p_ivc, t_ivc, soi_prev,
                    coeffs: ModelCoefficients, geometry: EngineGeometry = TABLE1):
    """Feedforward SOI of the model-based open-loop law, Eqn 71.

    SOI = CA50_ref - (c1 EGR + c2) N (phi_NG^c3 + phi_DI^c4) exp(c5 P_SOI^c6 / T_SOI)
    - c11 (1 + EGR + x_r_mean)^c8 (phi_NG^c9 + phi_DI^c10), with P_SOI, T_SOI by Eqns 19-20
    at V_SOI of the previous cycle's SOI. Vectorised over operating points.

    Parameters
    ----------
    ca50_ref : float or array_like
        Reference CA50, CAD aTDC, in [-60, 90].
    n : float or array_like
        Engine speed, rpm, in [300, 4000].
    phi_ng, phi_di : float or array_like
        Natural-gas and diesel equivalence ratios (Eqns 5-6), each in (0, 2].
    egr : float or array_like
        EGR mass fraction (e.g. by Eqn 69), in [0, 1).
    p_ivc : float or array_like
        Pressure at IVC, bar (absolute), in (0, 20].
    t_ivc : float or array_like
        Temperature at IVC, K, in [200, 800].
    soi_prev : float or array_like
        SOI of the previous cycle, CAD aTDC, strictly between IVC and EVO: V_SOI is taken there.
    coeffs : ModelCoefficients
        Coefficient set, including ``x_r_mean`` (the paper's mean X_r, 0.0329).
    geometry : EngineGeometry, optional
        Slider-crank geometry (default: Table 1).

    Returns
    -------
    numpy.ndarray or numpy.float64
        SOI, CAD aTDC, unlimited and unquantised (see :class:`SoiActuator`).

    Raises
    ------
    ValueError
        If an input is not finite or outside its range.

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqns 68-71.

    Examples
    --------
    Case 1 of Table A (CA50_ref 8 CAD aTDC, 1200 rpm, phi 0.4/0.4, EGR 0.25) at P_IVC 3 bar,
    T_IVC 380 K, previous SOI -10 CAD aTDC:

    >>> from dualfuel_ros.model.coefficients import PAPER_TABLE3
    >>> round(float(feedforward_soi(8.0, 1200.0, 0.4, 0.4, 0.25, 3.0, 380.0, -10.0,
    ...                             PAPER_TABLE3)), 3)
    -1.387
    """
    ca50_ref = check_range("ca50_ref", ca50_ref, -60.0, 90.0, unit="CAD aTDC")
    soc_minus_soi = cm.soc_simplified(soi_prev, p_ivc, t_ivc, n, egr, phi_ng, phi_di, coeffs,
                                      geometry) - soi_prev
    burn = cm.combustion_duration_term(egr, coeffs.x_r_mean, phi_ng, phi_di, coeffs)
    return ca50_ref - soc_minus_soi - burn


_SCALARS = (float, int, np.float64)


def _scalar_feedforward_soi(ca50_ref, n, phi_ng, phi_di, egr, p_ivc, t_ivc, soi_prev,
                            coeffs: ModelCoefficients, geometry: EngineGeometry):
    """Eqn 71 for scalar inputs inside their ranges, or None (then :func:`feedforward_soi`).

    The same numpy operations on the same types, in the same order, as
    :func:`feedforward_soi` through ``model.combustion`` (Eqns 9-10, 17, 19-21), so the same
    bits (test/test_feedforward_scalar.py), without its fifteen range checks and ten calls: the
    controller runs it every cycle on the SOI path. An input that is not a plain number, NaN
    or outside its range gives None, and the general function raises its error.
    """
    if not (type(ca50_ref) in _SCALARS and type(n) in _SCALARS and type(phi_ng) in _SCALARS
            and type(phi_di) in _SCALARS and type(egr) in _SCALARS and type(p_ivc) in _SCALARS
            and type(t_ivc) in _SCALARS and type(soi_prev) in _SCALARS):
        return None
    c = coeffs
    soi = float(soi_prev)
    if not (-60.0 <= ca50_ref <= 90.0 and 300.0 <= n <= 4000.0 and 0.0 < phi_ng <= 2.0
            and 0.0 < phi_di <= 2.0 and 0.0 <= egr < 1.0 and 0.0 < p_ivc <= 20.0
            and 200.0 <= t_ivc <= 800.0 and geometry.theta_ivc < soi < geometry.theta_evo
            and 0.0 <= c.x_r_mean < 1.0):
        return None
    f64 = np.float64
    phi_ng, phi_di, egr = f64(phi_ng), f64(phi_di), f64(egr)
    ratio = cm._scalar_volume_ratio(soi, geometry)                  # V_IVC / V_SOI
    ps = f64(p_ivc) * ratio ** c.k_c                                 # Eqn 19
    ts = f64(t_ivc) * ratio ** (c.k_c - 1.0)                         # Eqn 20
    kim = (c.c1 * egr + c.c2) * f64(n) * (phi_ng ** c.c3 + phi_di ** c.c4)   # Eqn 17
    # the power on a 0-d array (numpy's array power, as feedforward_soi's); the division on
    # the scalars (IEEE division: the same quotient as the 0-d arrays' ufunc)
    expo = c.c5 * np.asarray(ps, dtype=float) ** c.c6 / ts
    soc = f64(soi) + kim * np.exp(expo)                              # Eqn 21
    x_d = egr + f64(c.x_r_mean)                                      # Eqn 10
    if not x_d < 2.0:
        return None
    burn = c.c11 * (1.0 + f64(x_d)) ** c.c8 * (phi_ng ** c.c9 + phi_di ** c.c10)  # Eqns 9, 15
    return f64(ca50_ref) - (soc - soi_prev) - burn


class FeedforwardController:
    """Feedforward law (Eqn 71) with actuator limits and quantisation.

    Remembers its own previous SOI, at which V_SOI is evaluated.

    Parameters
    ----------
    coeffs : ModelCoefficients
        Coefficient set.
    actuator : SoiActuator, optional
        SOI limits and resolution (default: ``SoiActuator()``).
    soi_initial : float, optional
        SOI assumed for the cycle before the first, CAD aTDC (default -10).
    geometry : EngineGeometry, optional
        Slider-crank geometry (default: Table 1).

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqn 71.
    """

    def __init__(self, coeffs: ModelCoefficients, actuator: SoiActuator | None = None,
                 soi_initial: float = -10.0, geometry: EngineGeometry = TABLE1):
        self.coeffs = coeffs
        self.actuator = actuator or SoiActuator()
        self.geometry = geometry
        self.soi_prev = float(check_range("soi_initial", soi_initial, geometry.theta_ivc,
                                          geometry.theta_evo, lo_open=True, hi_open=True))

    def command(self, ca50_ref, n, phi_ng, phi_di, egr, p_ivc, t_ivc) -> tuple[float, bool]:
        """SOI for a cycle by Eqn 71, limited and quantised.

        Parameters
        ----------
        ca50_ref, n, phi_ng, phi_di, egr, p_ivc, t_ivc : float
            As in :func:`feedforward_soi`.

        Returns
        -------
        soi : float
            The command, CAD aTDC (also the next cycle's ``soi_prev``).
        saturated : bool
            Whether Eqn 71 asked for an SOI outside the actuator limits.
        """
        soi = _scalar_feedforward_soi(ca50_ref, n, phi_ng, phi_di, egr, p_ivc, t_ivc,
                                      self.soi_prev, self.coeffs, self.geometry)
        if soi is None:   # not plain numbers in range: the general function (and its errors)
            soi = feedforward_soi(ca50_ref, n, phi_ng, phi_di, egr, p_ivc, t_ivc, self.soi_prev,
                                  self.coeffs, self.geometry)
        soi = float(soi)
        cmd, saturated = self.actuator.apply(soi)
        self.soi_prev = cmd
        return cmd, saturated
