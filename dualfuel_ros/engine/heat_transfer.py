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
"""Mean combustion-chamber wall temperature, K: 400-500 K for liner, head and piston of a heavy-duty
diesel at part load (Heywood Ch. 12)."""


def woschni_coefficient(p_bar, t_k, bore, mean_piston_speed, p_motored_bar, v_d_over_v_r_t_r_over_p_r,
                        combustion):
    """Woschni heat-transfer coefficient, W/(m^2 K).

    ``v_d_over_v_r_t_r_over_p_r`` is V_d T_r / (p_r V_r) in K/kPa with r the IVC state;
    ``combustion`` is a boolean mask (True after SOC) selecting C2.
    """
    p_bar = np.asarray(p_bar, dtype=float)
    w = WOSCHNI_C1 * mean_piston_speed
    if np.any(combustion):
        rise = np.maximum(100.0 * (p_bar - np.asarray(p_motored_bar)), 0.0)
        w = w + np.where(combustion, WOSCHNI_C2_COMBUSTION, 0.0) * v_d_over_v_r_t_r_over_p_r * rise
    # p^0.8 w^0.8 T^-0.55 as one power and one exponential (the hot spot of the plant)
    return WOSCHNI_COEFF * bore ** -0.2 * (100.0 * p_bar * w) ** 0.8 * np.exp(-0.55 * np.log(t_k))
