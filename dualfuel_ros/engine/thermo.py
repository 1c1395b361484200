"""Gas and fuel properties of the virtual engine.

Every constant states its source or the reason for its value. Units SI unless a name says
otherwise (``_bar``, ``_ms``).
"""

from __future__ import annotations

import numpy as np

R_UNIVERSAL = 8.314462618
"""Universal gas constant, J/(mol K) (CODATA 2018)."""

X_O2_AIR = 0.2314
"""O2 mass fraction of dry ambient air (Heywood, Internal Combustion Engine Fundamentals, 2nd ed.,
Table 3.1: 23.14 %)."""

R_AIR = 287.05
"""Specific gas constant of dry air, J/(kg K) (8.3145 / 0.028965)."""

R_CH4 = 518.3
"""Specific gas constant of methane, J/(kg K) (8.3145 / 0.016043). Natural gas is taken as
methane."""

R_BURNED = 289.0
"""Specific gas constant of lean diesel/methane combustion products, J/(kg K): products of
CH4 and C12H23 with air have a molar mass of about 28.8 g/mol (Heywood, Fig. 4-3)."""

LHV_DIESEL = 42.7e6
"""Lower heating value of diesel, J/kg (Heywood, Appendix D: 42.5-43 MJ/kg)."""

LHV_NG = 50.0e6
"""Lower heating value of methane, J/kg (Heywood, Appendix D: 50.0 MJ/kg)."""

AFR_ST_DIESEL = 14.5
"""Stoichiometric air/fuel mass ratio of diesel (Heywood, Appendix D: 14.5 for light diesel)."""

AFR_ST_NG = 17.2
"""Stoichiometric air/fuel mass ratio of methane (Heywood, Appendix D: 17.2)."""

O2_PER_DIESEL = AFR_ST_DIESEL * X_O2_AIR
"""kg O2 consumed per kg diesel burned: AFR_st x_O2,air."""

O2_PER_NG = AFR_ST_NG * X_O2_AIR
"""kg O2 consumed per kg methane burned: AFR_st x_O2,air (= 3.98, CH4 + 2 O2)."""


def gamma_of_temperature(t):
    """Ratio of specific heats of the cylinder charge as a function of temperature.

    gamma(T) = 1.40 - 8.0e-5 (T - 300 K), bounded to [1.24, 1.40]: linear between dry air at
    300 K (1.40) and lean burned gas at 2000 K (about 1.26, JANAF-based property tables in
    Heywood, Fig. 4-10/4-11).

    Parameters
    ----------
    t : float or array_like
        Temperature, K, valid 250-3000 K.

    Returns
    -------
    numpy.ndarray
        gamma, dimensionless, in [1.24, 1.40].

    References
    ----------
    .. [1] J. B. Heywood, Internal Combustion Engine Fundamentals, McGraw-Hill, 1988, Ch. 4.

    Examples
    --------
    >>> gamma_of_temperature([300.0, 2000.0])
    array([1.4  , 1.264])
    """
    return np.clip(1.40 - 8.0e-5 * (np.asarray(t, dtype=float) - 300.0), 1.24, 1.40)


def charge_gas_constant(mass_frac_ng, mass_frac_burned):
    """Mass-weighted specific gas constant of air + methane + burned gas (EGR and residuals).

    R = (1 - y_NG - y_b) R_air + y_NG R_CH4 + y_b R_b.

    Parameters
    ----------
    mass_frac_ng : float or array_like
        Methane mass fraction of the charge, in [0, 1].
    mass_frac_burned : float or array_like
        Burned-gas (EGR + residual) mass fraction, in [0, 1 - mass_frac_ng].

    Returns
    -------
    numpy.ndarray
        R, J/(kg K).
    """
    ng = np.asarray(mass_frac_ng, dtype=float)
    burned = np.asarray(mass_frac_burned, dtype=float)
    return (1.0 - ng - burned) * R_AIR + ng * R_CH4 + burned * R_BURNED
