"""Wall heat transfer: Woschni's correlation (Woschni, SAE 670931; Heywood Eqn 12.19).

h = 3.26 B^-0.2 p^0.8 T^-0.55 w^0.8   [W/(m^2 K)], B in m, p in kPa, T in K, w in m/s,
w = C1 S_p + C2 (V_d T_r / (p_r V_r)) (p - p_mot)
with C1 = 2.28 and C2 = 0 during compression, C2 = 3.24e-3 m/(s K) during combustion and expansion
(the swirl term is dropped: the engine has no swirl data in Table 1).
"""

from __future__ import annotations

import numpy as np

WOSCHNI_COEFF = 3.26
WOSCHNI_C1 = 2.28
WOSCHNI_C2_COMBUSTION = 3.24e-3
T_WALL = 450.0
"""Mean combustion-chamber wall temperature, K: 400-500 K for liner, head and piston of a
heavy-duty diesel at part load (Heywood Ch. 12)."""


def woschni_coefficient(p_bar, t_k, bore, mean_piston_speed, p_motored_bar,
                        v_d_over_v_r_t_r_over_p_r, combustion):
    """Woschni heat-transfer coefficient (see the module docstring for the equation).

    Parameters
    ----------
    p_bar : float or array_like
        Cylinder pressure, bar.
    t_k : float or array_like
        Gas temperature, K, > 0.
    bore : float
        Cylinder bore B, m.
    mean_piston_speed : float or array_like
        Mean piston speed S_p, m/s.
    p_motored_bar : float or array_like
        Motored (unfired) pressure at the same crank angle, bar.
    v_d_over_v_r_t_r_over_p_r : float or array_like
        V_d T_r / (p_r V_r), K/kPa, with r the IVC state.
    combustion : bool or array_like of bool
        Mask, True after SOC, selecting C2 = 3.24e-3 m/(s K) (else C2 = 0).

    Returns
    -------
    numpy.ndarray
        h, W/(m^2 K).

    References
    ----------
    .. [1] G. Woschni, "A universally applicable equation for the instantaneous heat transfer
       coefficient in the internal combustion engine", SAE Technical Paper 670931, 1967.
    .. [2] J. B. Heywood, Internal Combustion Engine Fundamentals, McGraw-Hill, 1988, Eqn 12.19.

    Examples
    --------
    Compression at 50 bar, 900 K, S_p 6.64 m/s (1200 rpm), B 0.126 m:

    >>> round(float(woschni_coefficient(50.0, 900.0, 0.126, 6.64, 50.0, 1.0, False)), 1)
    936.6
    """
    p_bar = np.asarray(p_bar, dtype=float)
    w = WOSCHNI_C1 * mean_piston_speed
    if np.any(combustion):
        rise = np.maximum(100.0 * (p_bar - np.asarray(p_motored_bar)), 0.0)
        w = w + np.where(combustion, WOSCHNI_C2_COMBUSTION, 0.0) * v_d_over_v_r_t_r_over_p_r * rise
    # p^0.8 w^0.8 T^-0.55 as one power and one exponential (the hot spot of the plant)
    return WOSCHNI_COEFF * bore ** -0.2 * (100.0 * p_bar * w) ** 0.8 * np.exp(-0.55 * np.log(t_k))
