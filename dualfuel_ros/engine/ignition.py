"""Ignition of the dual-fuel charge: ignition delays and the Livengood-Wu integral.

Eqn 7's two phases, evaluated on the engine's actual p(theta), T(theta) trace rather than a
polytropic one (Livengood and Wu 1955; pilot delay after Assanis et al. 2003).

Phase 1, IVC to SOI: only the premixed natural gas/air/EGR charge reacts (slowly).
Phase 2, SOI to SOC: the diesel pilot in that charge ignites.

SOC is where  integral_IVC^SOI dt / tau_ng  +  integral_SOI^SOC dt / tau_df  = 1.
"""

from __future__ import annotations

import numpy as np

from dualfuel_ros.engine.curves import crossing_angle, interp_rows
from dualfuel_ros.engine.thermo import X_O2_AIR

ASSANIS_A_MS = 2.4
"""Pre-exponential factor of the Assanis et al. correlation, ms (Assanis, Filipi, Fiveland and
Syrimis, "A predictive ignition delay correlation under steady-state and transient operation of a
direct injection diesel engine", J. Eng. Gas Turbines Power 125 (2003) 450-457):
tau = 2.4 phi^-0.2 p^-1.02 exp(2100 / T), p in bar, tau in ms; derived for use in exactly this
Livengood-Wu integral form."""

ASSANIS_PHI_EXP = -0.2
ASSANIS_P_EXP = -1.02
ASSANIS_T_ACT = 2100.0
"""Activation temperature E_a / R_u of the Assanis correlation, K."""

O2_EXPONENT = -0.7
"""Ignition delay grows as the charge's O2 fraction falls: tau ~ (x_O2/x_O2,air)^-0.7. Spray
studies with simulated EGR find exponents near -1 (Pickett, Siebers and Idicheria, SAE
2005-01-3843); in the engine part of the dilution effect already comes through the lower
compression temperature, and -0.7 keeps SOC - SOI inside the paper's 1-10 CAD at the corners of
Table 2 (with -1 the slowest corner reaches 10.9 CAD)."""

NG_INHIBITION = 1.5
"""Lengthening of the pilot delay by methane, per unit phi_NG: tau x (1 + 1.5 phi_NG), i.e.
x1.3 at phi_NG 0.2 and x2 at 0.7. Methane scavenges the radicals of the pilot's low-temperature
chemistry, lowers the charge's gamma and displaces O2 (Liu and Karim, SAE 952435, report pilot
delays that grow markedly with gas admission). The value is a modelling choice that puts SOC -
SOI in the 1-10 CAD the paper reports over Table 2; Assanis' diesel correlation alone gives
0.5-3 CAD there."""

NG_A_MS = 4.1e-7
"""Pre-exponential factor of the methane (phase 1) autoignition delay, ms, chosen so that
tau_ng = 50 ms at 1000 K and 80 bar (lean methane ignites in tens of ms near 1000 K in rapid
compression machines); with NG_T_ACT it keeps phase 1 a percent-level contribution to the
integral, as the paper argues for Eqn 7."""

NG_T_ACT = 23000.0
"""Activation temperature of methane autoignition, K (E about 190 kJ/mol, typical of global CH4
ignition correlations; far above the pilot's 2100 K, which is why Eqn 7's first term is small)."""


def pilot_ignition_delay_ms(p_bar, t_k, phi_di, phi_ng, x_o2):
    """Ignition delay of the diesel pilot in the natural-gas charge.

    tau_df = 2.4 phi_DI^-0.2 p^-1.02 exp(2100/T) (x_O2 / x_O2,air)^-0.7 (1 + 1.5 phi_NG):

    the Assanis et al. (2003) correlation times the O2 (:data:`O2_EXPONENT`) and methane
    (:data:`NG_INHIBITION`) factors. Vectorised; broadcasts its inputs; no range checks (the
    plant calls it on its own traces).

    Parameters
    ----------
    p_bar : float or array_like
        Cylinder pressure, bar, > 0.
    t_k : float or array_like
        Gas temperature, K, > 0.
    phi_di : float or array_like
        Diesel equivalence ratio, > 0.
    phi_ng : float or array_like
        Natural-gas equivalence ratio, >= 0.
    x_o2 : float or array_like
        O2 mass fraction of the charge, in (0, 0.2314].

    Returns
    -------
    numpy.ndarray
        tau_df, ms.

    References
    ----------
    .. [1] D. N. Assanis, Z. S. Filipi, S. B. Fiveland and M. Syrimis, "A predictive ignition delay
       correlation under steady-state and transient operation of a direct injection diesel
       engine", J. Eng. Gas Turbines Power 125 (2003) 450-457.

    Examples
    --------
    >>> round(float(pilot_ignition_delay_ms(60.0, 900.0, 0.4, 0.4, 0.8 * 0.2314)), 4)
    0.8539
    """
    p = np.asarray(p_bar, dtype=float)
    t = np.asarray(t_k, dtype=float)
    return (ASSANIS_A_MS * np.asarray(phi_di, dtype=float) ** ASSANIS_PHI_EXP * p ** ASSANIS_P_EXP
            * np.exp(ASSANIS_T_ACT / t) * (np.asarray(x_o2, dtype=float) / X_O2_AIR) ** O2_EXPONENT
            * (1.0 + NG_INHIBITION * np.asarray(phi_ng, dtype=float)))


def ng_ignition_delay_ms(p_bar, t_k, x_o2):
    """Autoignition delay of the premixed methane charge alone (phase 1 of Eqn 7).

    tau_ng = 4.1e-7 p^-1 exp(23000/T) (x_O2 / x_O2,air)^-1 (:data:`NG_A_MS`,
    :data:`NG_T_ACT`), with 23000/T capped at 700 so that cold gas gives a huge finite delay.

    Parameters
    ----------
    p_bar : float or array_like
        Cylinder pressure, bar, > 0.
    t_k : float or array_like
        Gas temperature, K, > 0.
    x_o2 : float or array_like
        O2 mass fraction of the charge, > 0.

    Returns
    -------
    numpy.ndarray
        tau_ng, ms.

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqn 7.

    Examples
    --------
    >>> round(float(ng_ignition_delay_ms(80.0, 1000.0, 0.2314)), 1)
    49.9
    """
    p = np.asarray(p_bar, dtype=float)
    t = np.asarray(t_k, dtype=float)
    return (NG_A_MS / p * np.exp(np.minimum(NG_T_ACT / t, 700.0))
            * (np.asarray(x_o2) / X_O2_AIR) ** -1.0)


def livengood_wu_soc(theta, p_bar, t_k, soi, speed_rpm, phi_di, phi_ng, x_o2, delay_scale=1.0):
    """Start of combustion from the two-phase Livengood-Wu integral on a crank-angle grid.

    Parameters
    ----------
    theta : (K,) crank-angle grid, CAD aTDC, increasing, starting at IVC.
    p_bar, t_k : (M, K) the cycle's unfired pressure (bar) and temperature (K) traces.
    soi : (M,) start of injection, CAD aTDC.
    speed_rpm, phi_di, phi_ng, x_o2 : (M,) operating point.
    delay_scale : (M,) or scalar multiplier on the pilot delay (cycle-to-cycle variability).

    Returns
    -------
    soc : (M,) CAD aTDC, NaN where the integral does not reach 1 on the grid (no ignition).
    ng_share : (M,) the phase-1 integral at SOI (the part of Eqn 7 the model neglects).

    Notes
    -----
    integral_IVC^SOI dt / tau_ng + integral_SOI^SOC dt / tau_df = 1 (Eqns 1 and 7 in time,
    dt = dtheta / (6 N)), midpoint p and T on each grid step.

    References
    ----------
    .. [1] J. C. Livengood and P. C. Wu, "Correlation of autoignition phenomena in internal
       combustion engines and rapid compression machines", Fifth Symposium (International) on
       Combustion, 1955.
    .. [2] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqns 1 and 7.
    """
    dt_ms = np.diff(theta)[None, :] / (6.0 * np.asarray(speed_rpm, dtype=float)[:, None]) * 1e3
    pm = 0.5 * (p_bar[:, 1:] + p_bar[:, :-1])
    tm = 0.5 * (t_k[:, 1:] + t_k[:, :-1])
    soi = np.asarray(soi, dtype=float)[:, None]
    rate_ng = 1.0 / ng_ignition_delay_ms(pm, tm, np.asarray(x_o2)[:, None])
    tau_df = pilot_ignition_delay_ms(pm, tm, np.asarray(phi_di)[:, None],
                                     np.asarray(phi_ng)[:, None], np.asarray(x_o2)[:, None])
    tau_df = tau_df * np.asarray(delay_scale)[..., None]
    # interval weights: the part of each interval before and after SOI
    lo, hi = theta[:-1][None, :], theta[1:][None, :]
    after = np.clip((hi - np.maximum(lo, soi)) / (hi - lo), 0.0, 1.0)
    increments = dt_ms * ((1.0 - after) * rate_ng + after / tau_df)
    cum = np.concatenate([np.zeros((increments.shape[0], 1)), np.cumsum(increments, axis=1)],
                         axis=1)
    return crossing_angle(theta, cum, 1.0), interp_rows(soi[:, 0], theta, cum)

