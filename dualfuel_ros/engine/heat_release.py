"""Heat release of the dual-fuel charge: a double Wiebe function (premixed + diffusion/flame).

After Miyamoto et al. (SAE 850107) and Watson, Pilley and Marzouk (SAE 800029); see Heywood,
Internal Combustion Engine Fundamentals (1988), Ch. 10.

x_b(theta) = beta_p W(theta; SOC, dth_p, m_p) + (1 - beta_p) W(theta; SOC, dth_d, m_d),
W = 1 - exp(-a ((theta - SOC)/dth)^(m+1)), a = 6.908 (99.9 % burned at the end of each phase).

The premixed share beta_p grows with ignition delay (Watson's correlation, scaled by the diesel
energy share); the diffusion/flame-propagation phase slows with dilution (less O2), with speed
(in CAD) and with a smaller pilot, and speeds up with a richer natural-gas charge.
"""

from __future__ import annotations

import numpy as np

from dualfuel_ros.engine.thermo import X_O2_AIR

WIEBE_A = 6.908
"""ln(1000): each Wiebe phase is 99.9 % complete at SOC + its duration."""

WATSON_A, WATSON_B, WATSON_C = 0.926, 0.37, 0.26
"""Watson, Pilley and Marzouk (SAE 800029): premixed fraction beta = 1 - a phi^b / tau_id^c,
tau_id in ms, phi the (pilot) equivalence ratio."""

PREMIXED_DURATION = 8.0
"""Duration of the premixed phase at 1200 rpm, CAD (premixed spikes of 5-10 CAD, Heywood
Ch. 10)."""

PREMIXED_SHAPE = 2.0
"""Wiebe exponent m of the premixed phase (fast, peaked)."""

DIFFUSION_DURATION = 24.0
"""Duration of the diffusion/flame phase at the reference condition (1200 rpm, charge O2 as air,
phi_DI = 0.35, phi_NG = 0.45), CAD. Chosen so CA50 follows SOC by 5-9 CAD at Table 2's conditions,
the spacing implied by the paper's Table 3 burn-duration term."""

DIFFUSION_SHAPE = 1.0
"""Wiebe exponent m of the diffusion/flame phase (Miyamoto et al., SAE 850107: 0.6-1.5)."""

SPEED_EXPONENT = 0.5
"""Burn duration in CAD grows as N^0.5: turbulence scales with speed, chemistry and mixing time
do not fully (Heywood Ch. 10; between 0, perfect turbulent scaling, and 1, fixed time)."""

O2_EXPONENT = 1.0
"""Mixing-controlled burning rate proportional to the O2 concentration of the charge."""

PILOT_EXPONENT = -0.4
"""A larger pilot gives more ignition sites for the gas: duration ~ phi_DI^-0.4."""

NG_EXPONENT = -0.2
"""A richer premixed gas charge burns faster (laminar flame speed of lean methane rises with phi):
duration ~ phi_NG^-0.2 for the gas-flame phase."""


def premixed_fraction(ignition_delay_ms, phi_di, diesel_energy_share):
    """Premixed share beta_p of the heat release.

    beta_p = (1 - 0.926 phi_DI^0.37 / tau_id^0.26) times the diesel energy share, bounded to
    [0.02, 0.9] (Watson's premixed fraction, Watson, Pilley and Marzouk 1980).

    Parameters
    ----------
    ignition_delay_ms : float or array_like
        Pilot ignition delay tau_id, ms (floored at 1e-3).
    phi_di : float or array_like
        Diesel equivalence ratio, >= 0.
    diesel_energy_share : float or array_like
        Diesel's share of the fuel energy, in [0, 1].

    Returns
    -------
    numpy.ndarray
        beta_p, in [0.02, 0.9].

    References
    ----------
    .. [1] N. Watson, A. D. Pilley and M. Marzouk, "A combustion correlation for diesel engine
       simulation", SAE Technical Paper 800029, 1980.

    Examples
    --------
    >>> round(float(premixed_fraction(1.0, 0.4, 0.3)), 4)
    0.1021
    """
    tau = np.maximum(np.asarray(ignition_delay_ms, dtype=float), 1e-3)
    beta = 1.0 - WATSON_A * np.asarray(phi_di, dtype=float) ** WATSON_B / tau ** WATSON_C
    return np.clip(np.clip(beta, 0.0, 1.0) * np.asarray(diesel_energy_share, dtype=float),
                   0.02, 0.9)


def burn_durations(speed_rpm, x_o2, phi_di, phi_ng):
    """Durations of the premixed and the diffusion/flame phase.

    dth_p = 8 (N/1200)^0.5 and dth_d = 24 (N/1200)^0.5 (x_O2/x_O2,air)^-1 (phi_DI/0.35)^-0.4
    (phi_NG/0.45)^-0.2 CAD (the module constants state the reasons).

    Parameters
    ----------
    speed_rpm : float or array_like
        Engine speed, rpm, > 0.
    x_o2 : float or array_like
        O2 mass fraction of the charge, > 0.
    phi_di, phi_ng : float or array_like
        Diesel and natural-gas equivalence ratios, > 0.

    Returns
    -------
    dth_p, dth_d : numpy.ndarray
        Phase durations, CAD.

    Examples
    --------
    >>> [float(d) for d in burn_durations(1200.0, 0.2314, 0.35, 0.45)]
    [8.0, 24.0]
    """
    speed = (np.asarray(speed_rpm, dtype=float) / 1200.0) ** SPEED_EXPONENT
    dth_p = PREMIXED_DURATION * speed
    dth_d = (DIFFUSION_DURATION * speed
             * (np.asarray(x_o2, dtype=float) / X_O2_AIR) ** -O2_EXPONENT
             * (np.asarray(phi_di, dtype=float) / 0.35) ** PILOT_EXPONENT
             * (np.asarray(phi_ng, dtype=float) / 0.45) ** NG_EXPONENT)
    return dth_p, dth_d


def double_wiebe(theta, soc, beta_p, dth_p, dth_d):
    """Burned mass fraction x_b of a double Wiebe function on a crank-angle grid.

    x_b = beta_p W(theta; SOC, dth_p, 2) + (1 - beta_p) W(theta; SOC, dth_d, 1), see the module
    docstring; 0 before SOC.

    Parameters
    ----------
    theta : numpy.ndarray
        (K,) crank-angle grid, CAD aTDC.
    soc : numpy.ndarray
        (M,) start of combustion, CAD aTDC; NaN (no ignition) gives x_b = 0.
    beta_p : numpy.ndarray
        (M,) premixed share, in [0, 1].
    dth_p, dth_d : numpy.ndarray
        (M,) phase durations, CAD, > 0.

    Returns
    -------
    numpy.ndarray
        (M, K) x_b, in [0, 1].

    References
    ----------
    .. [1] J. B. Heywood, Internal Combustion Engine Fundamentals, McGraw-Hill, 1988, Ch. 9-10.
    """
    soc = np.asarray(soc, dtype=float)[:, None]
    z = np.where(np.isfinite(soc),
                 np.clip(theta[None, :] - np.nan_to_num(soc, nan=1e9), 0.0, None), 0.0)
    wp = 1.0 - np.exp(-WIEBE_A * (z / np.asarray(dth_p)[:, None]) ** (PREMIXED_SHAPE + 1.0))
    wd = 1.0 - np.exp(-WIEBE_A * (z / np.asarray(dth_d)[:, None]) ** (DIFFUSION_SHAPE + 1.0))
    beta = np.asarray(beta_p)[:, None]
    return beta * wp + (1.0 - beta) * wd
